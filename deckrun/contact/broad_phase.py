"""Broad phase: which body pairs and body-wall pairs may be in contact.

Each body's tight axis-aligned box is grown by ``alert / 2`` on every side,
so two grown boxes overlap exactly when the boxes are less than ``alert``
apart along both axes -- a necessary condition for a gap below ``alert``.
The numba path sorts the bodies into a uniform cell grid (cell >= the
largest grown box) and checks the 3x3 neighbouring cells: O(N).
:func:`broad_phase_reference` does the same test on all N(N-1)/2 pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.contact.snapshot import GeometrySnapshot
from deckrun.errors import NumericalFailure


@dataclass(frozen=True)
class CandidatePairs:
    """Output of the broad phase.

    Attributes
    ----------
    pairs : ndarray(shape=[np, 2], dtype=int64)
        body pairs ``(i, j)`` with ``i < j``, sorted lexicographically.
    body_wall : ndarray(shape=[nbw, 2], dtype=int64)
        ``(body, wall)`` pairs, sorted lexicographically.
    boxes : ndarray(shape=[nbody, 4], dtype=float64), m
        tight (not grown) boxes ``[xmin, ymin, xmax, ymax]``.
    """

    pairs: np.ndarray
    body_wall: np.ndarray
    boxes: np.ndarray


def bounding_boxes(snapshot: GeometrySnapshot) -> np.ndarray:
    """Tight boxes ``[xmin, ymin, xmax, ymax]`` of every body, ndarray(shape=[nbody, 4]) in m.

    Raises :class:`NumericalFailure` naming the first body with a
    non-finite coordinate.
    """
    from deckrun.contact import broad_phase_kernels as kernels   # numba, loaded on first use

    boxes = np.empty((snapshot.nbody, 4))
    kernels.bounding_boxes_kernel(snapshot.kind, snapshot.boundary_offsets, snapshot.boundary_xy,
                                  snapshot.centre, snapshot.radius, boxes)
    bad = ~np.all(np.isfinite(boxes), axis=1)
    if np.any(bad):
        raise NumericalFailure(f"body {int(np.flatnonzero(bad)[0])} has a non-finite position "
                               f"at contact detection")
    if len(boxes) and not np.isfinite(np.ptp(boxes, axis=0)).all():
        raise NumericalFailure("the bodies are too far apart for contact detection (their "
                               "extent overflows float64)")
    return boxes


def _sorted_rows(rows: np.ndarray) -> np.ndarray:
    if rows.shape[0] == 0:
        return np.zeros((0, 2), np.int64)
    order = np.lexsort((rows[:, 1], rows[:, 0]))
    return np.ascontiguousarray(rows[order], dtype=np.int64)


def broad_phase(snapshot: GeometrySnapshot) -> CandidatePairs:
    """Candidate pairs by the cell grid (numba), O(nbody + pairs)."""
    from deckrun.contact import broad_phase_kernels as kernels

    boxes = bounding_boxes(snapshot)
    pairs = kernels.grid_pairs_kernel(boxes, snapshot.alert)
    walls = kernels.wall_pairs_kernel(boxes, snapshot.wall_a, snapshot.wall_b,
                                      snapshot.wall_normal, snapshot.alert)
    return CandidatePairs(_sorted_rows(pairs), _sorted_rows(walls), boxes)


def bounding_boxes_reference(snapshot: GeometrySnapshot) -> np.ndarray:
    """numpy version of :func:`bounding_boxes` (no error check)."""
    boxes = np.empty((snapshot.nbody, 4))
    for i in range(snapshot.nbody):
        if snapshot.kind[i] == 0:
            c, r = snapshot.centre[i], snapshot.radius[i]
            boxes[i] = [c[0] - r, c[1] - r, c[0] + r, c[1] + r]
        else:
            pts = snapshot.boundary(i)
            boxes[i, :2] = pts.min(axis=0)
            boxes[i, 2:] = pts.max(axis=0)
    return boxes


def broad_phase_reference(snapshot: GeometrySnapshot) -> CandidatePairs:
    """Brute-force numpy broad phase: every pair tested, O(nbody^2) memory and time."""
    boxes = bounding_boxes_reference(snapshot)
    h = 0.5 * snapshot.alert
    lo = boxes[:, :2] - h
    hi = boxes[:, 2:] + h
    overlap = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    i, j = np.nonzero(np.triu(overlap, k=1))
    pairs = np.stack([i, j], axis=1).astype(np.int64)

    rows = []
    alert = snapshot.alert
    corners = np.stack([boxes[:, [0, 1]], boxes[:, [2, 1]], boxes[:, [0, 3]], boxes[:, [2, 3]]],
                       axis=1)  # (nbody, 4, 2)
    for w in range(snapshot.nwall):
        a, b, n = snapshot.wall_a[w], snapshot.wall_b[w], snapshot.wall_normal[w]
        length = np.linalg.norm(b - a)
        t = (b - a) / length if length > 0 else np.zeros(2)
        d = (corners - a) @ n
        s = (corners - a) @ t
        hit = (d.min(axis=1) < alert) & (s.max(axis=1) >= -alert) & (s.min(axis=1) <= length + alert)
        for body in np.flatnonzero(hit):
            rows.append((body, w))
    walls = np.array(rows, dtype=np.int64).reshape(-1, 2)
    return CandidatePairs(_sorted_rows(pairs), _sorted_rows(walls), boxes)
