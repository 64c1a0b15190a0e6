"""Narrow phase: nodal contacts, gaps and frames of the candidate pairs.

Polyline-polyline pairs (soft-soft, soft-rigid polygon, polygon-polygon)
use a two-pass node-to-segment rule: each boundary node of A is matched to
the closest point of B's closed polyline, then the roles swap. A node is a
contact when its gap is below the alert distance:

* closest point inside a segment: the segment's outward normal;
* closest point at a vertex (a projection that falls off a segment end, as
  at a pentagon corner): the vertex-region normal ``(x_node - x_vertex) / |.|``;
* node inside B (penetrating): the closest segment's normal, negative gap.

Each node gives at most one contact per body pair (a node exactly at a
corner of B is matched to the vertex once, not to both adjacent segments).

Disk-disk gives one contact on the centre line (A = lower index),
disk-polyline one contact at every boundary node within the alert distance
of the circle (vertex m, ``(seg, xi) = (m, 0)``, normal from the node to
the centre: a soft particle wrapping a rigid disk is held at all its
nodes; A = the disk) and one at the polyline's closest point to the disk
centre where that point is a vertex, lies on a segment longer than
``SEGMENT_CONTACT_MIN_LENGTH`` (0.5) disk radii (a disk small against the
node spacing), or on a segment with a corner at an end (a vertex turning
by more than ``SEGMENT_CONTACT_CORNER``, 45 degrees: a rigid polygon's
exact face). On the other segments the end nodes hold the circle within
the sagitta l^2 / 8r, and the closest point of a wrapped patch, which
moves from segment to segment, would over-constrain it
(``narrow_phase_kernels``). Body-wall: one contact per
boundary node (or one per disk) within the wall segment's extent (A = the
body, B = the wall).

A penetration deeper than ``max_penetration_fraction`` times the smaller
body radius (``GeometrySnapshot.radius``; the bounding-circle radius of a
polyline) is not a contact but an overlap, reported in the ContactSet's
``overlap_*`` arrays; ``ContactSet.raise_if_overlapping`` turns it into a
``NumericalFailure`` naming the pair.
"""

from __future__ import annotations

import numpy as np

from deckrun.contact.broad_phase import CandidatePairs
from deckrun.contact.contact_set import ContactSet
from deckrun.contact.snapshot import DISK, POLYLINE, GeometrySnapshot

DEFAULT_MAX_PENETRATION_FRACTION = 0.5


def _overlaps(candidates: CandidatePairs, pair_depth, wall_depth):
    hit = pair_depth > 0.0
    whit = wall_depth > 0.0
    a = np.concatenate([candidates.pairs[hit, 0], candidates.body_wall[whit, 0]])
    b = np.concatenate([candidates.pairs[hit, 1], -1 - candidates.body_wall[whit, 1]])
    d = np.concatenate([pair_depth[hit], wall_depth[whit]])
    return a.astype(np.int64), b.astype(np.int64), d


def _upper_bound(snapshot: GeometrySnapshot, candidates: CandidatePairs) -> int:
    npts = np.diff(snapshot.boundary_offsets)
    i, j = candidates.pairs[:, 0], candidates.pairs[:, 1]
    both = (snapshot.kind[i] == POLYLINE) & (snapshot.kind[j] == POLYLINE)
    ub = int(np.where(both, npts[i] + npts[j], 1).sum())
    body = candidates.body_wall[:, 0]
    ub += int(np.where(snapshot.kind[body] == POLYLINE, npts[body], 1).sum())
    return ub


def narrow_phase(snapshot: GeometrySnapshot, candidates: CandidatePairs,
                 max_penetration_fraction: float = DEFAULT_MAX_PENETRATION_FRACTION,
                 capacity: int | None = None) -> ContactSet:
    """Nodal contacts of the broad phase's candidates (numba kernel).

    Parameters
    ----------
    snapshot : GeometrySnapshot
    candidates : CandidatePairs from ``broad_phase`` (or its reference)
    max_penetration_fraction : float
        deeper penetrations (times the smaller radius, m) are overlaps.
    capacity : int, optional
        initial size of the output buffers (grown when too small); by
        default a quarter of the worst case.

    Returns
    -------
    ContactSet, ordered by candidate pair (pass A->B before B->A, nodes in
    boundary order), then body-wall pairs.
    """
    from deckrun.contact import narrow_phase_kernels as kernels   # numba, loaded on first use

    upper = _upper_bound(snapshot, candidates)
    cap = max(1024, upper // 4) if capacity is None else max(1, int(capacity))
    cap = min(cap, max(upper, 1))
    pair_depth = np.zeros(candidates.pairs.shape[0])
    wall_depth = np.zeros(candidates.body_wall.shape[0])
    while True:
        int_out = np.empty((cap, 4), np.int64)
        float_out = np.empty((cap, 6))
        count = kernels.narrow_phase_kernel(
            snapshot.kind, snapshot.boundary_offsets, snapshot.boundary_xy, snapshot.centre,
            snapshot.radius, candidates.boxes, candidates.pairs, candidates.body_wall,
            snapshot.wall_a, snapshot.wall_b, snapshot.wall_normal, snapshot.alert,
            float(max_penetration_fraction), int_out, float_out, pair_depth, wall_depth)
        if count <= cap:
            break
        cap = count
    ints = int_out[:count]
    floats = float_out[:count]
    oa, ob, od = _overlaps(candidates, pair_depth, wall_depth)
    return ContactSet(
        body_a=ints[:, 0].copy(), body_b=ints[:, 1].copy(), node_a=ints[:, 2].copy(),
        seg_b=ints[:, 3].copy(), xi_b=floats[:, 0].copy(), point=floats[:, 1:3].copy(),
        normal=floats[:, 3:5].copy(), gap=floats[:, 5].copy(),
        overlap_body_a=oa, overlap_body_b=ob, overlap_depth=od)


# ---------------------------------------------------------------- reference

def closest_on_polyline_reference(points: np.ndarray, poly: np.ndarray):
    """numpy twin of ``narrow_phase_kernels.closest_on_polyline`` for many points.

    points : ndarray(shape=[m, 2]) m; poly : ndarray(shape=[nb, 2]) ccw, m.
    Returns ``k (m,) int64, t (m,), d2 (m,) m^2``.
    """
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    l2 = (e * e).sum(axis=1)
    rel = points[:, None, :] - a[None, :, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(l2 > 0.0, (rel * e).sum(axis=2) / l2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    diff = points[:, None, :] - (a[None, :, :] + t[:, :, None] * e[None, :, :])
    d2 = (diff * diff).sum(axis=2)
    k = np.argmin(d2, axis=1)
    rows = np.arange(points.shape[0])
    tk = t[rows, k]
    d2k = d2[rows, k]
    at_end = tk >= 1.0
    k = np.where(at_end, (k + 1) % poly.shape[0], k)
    tk = np.where(at_end, 0.0, tk)
    return k.astype(np.int64), tk, d2k


def _edge_normals(poly):
    e = np.roll(poly, -1, axis=0) - poly
    length = np.linalg.norm(e, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where(length[:, None] > 0.0, np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None], 0.0)
    return n


def contact_frame_reference(points, poly, k, t, d2, eps):
    """numpy twin of ``narrow_phase_kernels.contact_frame``: returns q (m,2), n (m,2), gap (m,)."""
    nb = poly.shape[0]
    a = poly[k]
    b = poly[(k + 1) % nb]
    q = a + t[:, None] * (b - a)
    en = _edge_normals(poly)
    n_seg = en[k]
    pseudo = en[(k - 1) % nb] + en[k]
    d = np.sqrt(d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        radial = (points - q) / d[:, None]
    flip = (radial * pseudo).sum(axis=1) < 0.0
    radial = np.where(flip[:, None], -radial, radial)
    m = np.linalg.norm(pseudo, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        on_vertex = np.where(m[:, None] > 0.0, pseudo / m[:, None], n_seg)
    vertex_n = np.where((d > eps)[:, None], radial, on_vertex)
    n = np.where((t > 0.0)[:, None], n_seg, vertex_n)
    gap = ((points - q) * n).sum(axis=1)
    return q, n, gap


def segment_contact_needed(poly, k, r) -> bool:
    """numpy twin of the kernels' ``_segment_contact_needed``: a disk of
    radius r (m) whose closest point lies inside segment k of the closed
    polyline ``poly (nb, 2)`` needs a contact there -- the segment is longer
    than SEGMENT_CONTACT_MIN_LENGTH r, or an end vertex turns by more than
    SEGMENT_CONTACT_CORNER."""
    from deckrun.contact.narrow_phase_kernels import (COS_SEGMENT_CONTACT_CORNER,
                                                      SEGMENT_CONTACT_MIN_LENGTH)
    nb = len(poly)
    if np.linalg.norm(poly[(k + 1) % nb] - poly[k]) > SEGMENT_CONTACT_MIN_LENGTH * r:
        return True
    normal = _edge_normals(poly)
    before = normal[(k - 1) % nb] @ normal[k]
    after = normal[k] @ normal[(k + 1) % nb]
    return bool(before < COS_SEGMENT_CONTACT_CORNER or after < COS_SEGMENT_CONTACT_CORNER)


def narrow_phase_reference(snapshot: GeometrySnapshot, candidates: CandidatePairs,
                           max_penetration_fraction: float = DEFAULT_MAX_PENETRATION_FRACTION
                           ) -> ContactSet:
    """Pure numpy narrow phase (no box pruning of nodes), same output order as the kernel."""
    from deckrun.contact.narrow_phase_kernels import ON_SURFACE_FRACTION as eps_frac

    alert = snapshot.alert
    rows = {name: [] for name in ("a", "b", "node", "seg", "xi", "point", "normal", "gap")}
    pair_depth = np.zeros(candidates.pairs.shape[0])
    wall_depth = np.zeros(candidates.body_wall.shape[0])

    def emit(a, b, node, seg, xi, point, normal, gap):
        m = np.shape(gap)[0]
        rows["a"].append(np.full(m, a, np.int64))
        rows["b"].append(np.full(m, b, np.int64))
        rows["node"].append(np.broadcast_to(np.asarray(node, np.int64), (m,)))
        rows["seg"].append(np.broadcast_to(np.asarray(seg, np.int64), (m,)))
        rows["xi"].append(np.broadcast_to(np.asarray(xi, float), (m,)))
        rows["point"].append(np.asarray(point, float).reshape(m, 2))
        rows["normal"].append(np.asarray(normal, float).reshape(m, 2))
        rows["gap"].append(np.asarray(gap, float))

    def one_pass(a, b, limit):
        pts = snapshot.boundary(a)
        poly = snapshot.boundary(b)
        k, t, d2 = closest_on_polyline_reference(pts, poly)
        _, n, gap = contact_frame_reference(pts, poly, k, t, d2, eps_frac * snapshot.radius[b])
        deep = gap < -limit
        keep = (gap < alert) & ~deep
        idx = np.flatnonzero(keep)
        emit(a, b, idx, k[idx], t[idx], pts[idx], n[idx], gap[idx])
        return float((-gap[deep]).max()) if np.any(deep) else 0.0

    for p, (i, j) in enumerate(candidates.pairs):
        limit = max_penetration_fraction * min(snapshot.radius[i], snapshot.radius[j])
        ki, kj = snapshot.kind[i], snapshot.kind[j]
        if ki == POLYLINE and kj == POLYLINE:
            pair_depth[p] = max(one_pass(i, j, limit), one_pass(j, i, limit))
        elif ki == DISK and kj == DISK:
            dvec = snapshot.centre[i] - snapshot.centre[j]
            d = np.linalg.norm(dvec)
            n = dvec / d if d > 0 else np.array([1.0, 0.0])
            gap = d - snapshot.radius[i] - snapshot.radius[j]
            if gap < -limit:
                pair_depth[p] = -gap
            elif gap < alert:
                emit(i, j, -1, -1, 0.0, snapshot.centre[i] - snapshot.radius[i] * n, n, [gap])
        else:
            disk, poly_body = (i, j) if ki == DISK else (j, i)
            c = snapshot.centre[disk][None, :]
            poly = snapshot.boundary(poly_body)
            k, t, d2 = closest_on_polyline_reference(c, poly)
            _, n, gc = contact_frame_reference(c, poly, k, t, d2, eps_frac * snapshot.radius[poly_body])
            gap = gc - snapshot.radius[disk]
            if gap[0] < -limit:
                pair_depth[p] = -gap[0]
            elif gap[0] < alert and (t[0] == 0.0 or segment_contact_needed(
                    poly, k[0], snapshot.radius[disk])):
                emit(disk, poly_body, -1, k, t, c - snapshot.radius[disk] * n, n, gap)
            # every other boundary node near the circle (kernels._nodes_against_circle)
            r = snapshot.radius[disk]
            others = np.ones(len(poly), bool)
            if t[0] == 0.0:
                others[k[0]] = False
            to_centre = c - poly
            dist = np.linalg.norm(to_centre, axis=1)
            node_gap = dist - r
            near = others & (node_gap < alert) & (dist > 0.0)
            deep = near & (node_gap < -limit)
            if deep.any():
                pair_depth[p] = max(pair_depth[p], float(-node_gap[deep].min()))
            for m in np.flatnonzero(near & ~deep):
                nm = (to_centre[m] / dist[m])[None, :]
                emit(disk, poly_body, -1, m, 0.0, c - r * nm, nm, node_gap[m:m + 1])

    for q, (i, w) in enumerate(candidates.body_wall):
        limit = max_penetration_fraction * snapshot.radius[i]
        a, b, n = snapshot.wall_a[w], snapshot.wall_b[w], snapshot.wall_normal[w]
        along = b - a
        l2 = along @ along
        if l2 == 0.0:
            continue
        if snapshot.kind[i] == DISK:
            pts = snapshot.centre[i][None, :]
            offset = snapshot.radius[i]
        else:
            pts = snapshot.boundary(i)
            offset = 0.0
        gap = (pts - a) @ n - offset
        xi = ((pts - a) @ along) / l2
        inside = (xi >= 0.0) & (xi <= 1.0) & (gap < alert)
        deep = inside & (gap < -limit)
        if np.any(deep):
            wall_depth[q] = float((-gap[deep]).max())
        idx = np.flatnonzero(inside & ~deep)
        node = -1 if snapshot.kind[i] == DISK else idx
        emit(i, -1 - w, node, -1, xi[idx], pts[idx] - offset * n, np.tile(n, (idx.size, 1)), gap[idx])

    if not rows["gap"]:
        empty = ContactSet.empty()
        oa, ob, od = _overlaps(candidates, pair_depth, wall_depth)
        return ContactSet(empty.body_a, empty.body_b, empty.node_a, empty.seg_b, empty.xi_b,
                          empty.point, empty.normal, empty.gap, oa, ob, od)
    cat = {name: np.concatenate(v) for name, v in rows.items()}
    oa, ob, od = _overlaps(candidates, pair_depth, wall_depth)
    return ContactSet(cat["a"], cat["b"], cat["node"], cat["seg"], cat["xi"],
                      cat["point"].reshape(-1, 2), cat["normal"].reshape(-1, 2), cat["gap"],
                      oa, ob, od)
