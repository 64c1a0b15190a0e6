"""Synthetic scenes for the contact and solver tests and benchmarks (not physics input).

Regular polygons with extra nodes along their sides stand in for the
boundary of a meshed soft particle (a 92-triangle pentagon has ~24-30
boundary nodes); a jittered lattice at near contact stands in for a dense
packing (:func:`lattice_scene`, a contact ``GeometrySnapshot``);
:func:`pentagon_lattice` places Engine particles on a lattice.
"""

from __future__ import annotations

import numpy as np

from deckrun.contact.snapshot import GeometrySnapshot, box_walls


def regular_polygon_boundary(centre, circumradius: float, angle: float = 0.0, n_sides: int = 5,
                             nodes_per_side: int = 5, wobble: float = 0.0, rng=None) -> np.ndarray:
    """ccw boundary points of a regular polygon, ndarray(shape=[n_sides * nodes_per_side, 2]) in m.

    Corner ``c`` is local point ``c * nodes_per_side``, at angle
    ``angle + 2 pi c / n_sides`` from the centre. ``wobble`` (m) moves the
    side nodes (not the corners) by a random normal offset of that size, like
    a slightly deformed soft body.
    """
    phi = angle + 2.0 * np.pi * np.arange(n_sides) / n_sides
    corners = np.asarray(centre, float) + circumradius * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    s = np.arange(nodes_per_side) / nodes_per_side
    nxt = np.roll(corners, -1, axis=0)
    pts = (corners[:, None, :] * (1.0 - s)[None, :, None] + nxt[:, None, :] * s[None, :, None])
    if wobble > 0.0 and nodes_per_side > 1:
        rng = np.random.default_rng() if rng is None else rng
        edge = nxt - corners
        normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1)[:, None]
        off = wobble * rng.uniform(-1.0, 1.0, size=(n_sides, nodes_per_side))
        off[:, 0] = 0.0
        pts = pts + off[:, :, None] * normal[:, None, :]
    return pts.reshape(-1, 2)


def lattice_scene(nbody: int, diameter: float = 1.0, spacing: float = 0.92, jitter: float = 0.02,
                  disk_fraction: float = 0.0, nodes_per_side: int = 5, n_sides: int = 5,
                  polydispersity: float = 0.0, wobble: float = 0.0, alert_fraction: float = 0.05,
                  walls: bool = True, seed: int = 0) -> GeometrySnapshot:
    """A dense jittered triangular lattice of polygons (and disks), in a box.

    Parameters
    ----------
    nbody : number of bodies
    diameter : circumdiameter d of a body (m)
    spacing : lattice spacing in units of d (about 0.9 puts pentagons at
        near contact: their inradius is 0.405 d)
    jitter : random displacement of each site, in units of d
    disk_fraction : fraction of rigid disks (kind 0) among the bodies
    polydispersity : diameters uniform in d * [1 - p, 1 + p]
    wobble : side-node offsets (units of d), see ``regular_polygon_boundary``
    alert_fraction : alert distance in units of d
    walls : add the four walls of the box around the lattice
    seed : random seed
    """
    rng = np.random.default_rng(seed)
    ncol = int(np.ceil(np.sqrt(nbody)))
    a = spacing * diameter
    k = np.arange(nbody)
    row, col = k // ncol, k % ncol
    centres = np.stack([(col + 0.5 * (row % 2)) * a, row * a * np.sqrt(3.0) / 2.0], axis=1)
    centres = centres + jitter * diameter * rng.uniform(-1.0, 1.0, size=(nbody, 2))
    sizes = diameter * rng.uniform(1.0 - polydispersity, 1.0 + polydispersity, size=nbody)
    is_disk = rng.uniform(size=nbody) < disk_fraction
    disks, polylines = [], []
    for i in range(nbody):
        if is_disk[i]:
            disks.append((centres[i], 0.5 * sizes[i]))
        else:
            polylines.append(regular_polygon_boundary(centres[i], 0.5 * sizes[i],
                                                      rng.uniform(0.0, 2.0 * np.pi), n_sides,
                                                      nodes_per_side, wobble * diameter, rng))
    wall_arrays = None
    if walls:
        lo = centres.min(axis=0) - 0.5 * diameter * (1.0 + polydispersity)
        hi = centres.max(axis=0) + 0.5 * diameter * (1.0 + polydispersity)
        wall_arrays = box_walls(lo[0], lo[1], hi[0], hi[1], overhang=diameter)
    snap = GeometrySnapshot.from_bodies(disks, polylines, wall_arrays, alert_fraction * diameter)
    return snap


def transformed(snapshot: GeometrySnapshot, angle: float, shift) -> GeometrySnapshot:
    """The same scene rotated by ``angle`` (rad) about the origin, then shifted by ``shift`` (m)."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    shift = np.asarray(shift, float)
    return GeometrySnapshot(snapshot.kind, snapshot.boundary_offsets,
                            snapshot.boundary_xy @ rot.T + shift, snapshot.centre @ rot.T + shift,
                            snapshot.radius, snapshot.wall_a @ rot.T + shift, snapshot.wall_b @ rot.T + shift,
                            snapshot.wall_normal @ rot.T, snapshot.alert)


def permuted(snapshot: GeometrySnapshot, order) -> GeometrySnapshot:
    """The same scene with bodies renumbered: new body ``k`` is old body ``order[k]``."""
    order = np.asarray(order, np.int64)
    npts = np.diff(snapshot.boundary_offsets)[order]
    offsets = np.concatenate([[0], np.cumsum(npts)]).astype(np.int64)
    xy = (np.concatenate([snapshot.boundary(i) for i in order]) if offsets[-1]
          else np.zeros((0, 2)))
    return GeometrySnapshot(snapshot.kind[order], offsets, xy, snapshot.centre[order],
                            snapshot.radius[order], snapshot.wall_a, snapshot.wall_b,
                            snapshot.wall_normal, snapshot.alert)


def pentagon_lattice(n, diameter=1.0, spacing=0.86, seed=0):
    """Centres (n, 2) and angles (n,) of pentagons on a square lattice with
    alternating orientation, nearest neighbours ``spacing * diameter`` apart
    (0.809 d is side-to-side contact for aligned, inverted neighbours).
    Returns (centres, angles, box (xmin, ymin, xmax, ymax))."""
    rng = np.random.default_rng(seed)
    m = int(np.ceil(np.sqrt(n)))
    a = spacing * diameter
    ij = np.array([(i, j) for j in range(m) for i in range(m)][:n], float)
    centres = ij * a + 0.5 * a
    angles = np.where((ij[:, 0] + ij[:, 1]) % 2 == 0, 0.0, np.pi / 5) + rng.uniform(-0.02, 0.02, n)
    box = (0.0, 0.0, m * a, np.ceil(n / m) * a)
    return centres, angles, box


__all__ = ["regular_polygon_boundary", "lattice_scene", "transformed", "permuted",
           "pentagon_lattice"]
