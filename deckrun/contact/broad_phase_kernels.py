"""numba kernels of the broad phase: bounding boxes, cell grid, walls.

Pure functions on flat arrays; the numpy reference is in ``broad_phase.py``.
Boxes are rows ``[xmin, ymin, xmax, ymax]`` in m.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def bounding_boxes_kernel(kind, boundary_offsets, boundary_xy, centre, radius, boxes):
    """Fill ``boxes (nbody, 4)`` with each body's tight axis-aligned box (m).

    Disks (kind 0) use centre +- radius, polylines (kind 1) their points.
    """
    for i in range(kind.shape[0]):
        if kind[i] == 0:
            boxes[i, 0] = centre[i, 0] - radius[i]
            boxes[i, 1] = centre[i, 1] - radius[i]
            boxes[i, 2] = centre[i, 0] + radius[i]
            boxes[i, 3] = centre[i, 1] + radius[i]
        else:
            s = boundary_offsets[i]
            e = boundary_offsets[i + 1]
            x0 = boundary_xy[s, 0]
            y0 = boundary_xy[s, 1]
            x1 = x0
            y1 = y0
            for p in range(s + 1, e):
                x = boundary_xy[p, 0]
                y = boundary_xy[p, 1]
                if x < x0:
                    x0 = x
                if x > x1:
                    x1 = x
                if y < y0:
                    y0 = y
                if y > y1:
                    y1 = y
            boxes[i, 0] = x0
            boxes[i, 1] = y0
            boxes[i, 2] = x1
            boxes[i, 3] = y1


@njit(cache=True)
def _scan_grid(boxes, half_alert, cell_start, cell_bodies, nx, ny, x0, y0, cell, out, fill):
    """Visit every overlapping pair once (i < j); count them, or write them into out."""
    n = boxes.shape[0]
    count = 0
    for i in range(n):
        cx = int((0.5 * (boxes[i, 0] + boxes[i, 2]) - x0) / cell)
        cy = int((0.5 * (boxes[i, 1] + boxes[i, 3]) - y0) / cell)
        ax0 = boxes[i, 0] - half_alert
        ay0 = boxes[i, 1] - half_alert
        ax1 = boxes[i, 2] + half_alert
        ay1 = boxes[i, 3] + half_alert
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                c = gx * ny + gy
                for q in range(cell_start[c], cell_start[c + 1]):
                    j = cell_bodies[q]
                    if j <= i:
                        continue
                    if (ax0 <= boxes[j, 2] + half_alert and boxes[j, 0] - half_alert <= ax1
                            and ay0 <= boxes[j, 3] + half_alert and boxes[j, 1] - half_alert <= ay1):
                        if fill:
                            out[count, 0] = i
                            out[count, 1] = j
                        count += 1
    return count


@njit(cache=True)
def grid_pairs_kernel(boxes, alert):
    """Candidate pairs (i < j) whose boxes, each grown by alert / 2, overlap.

    Parameters
    ----------
    boxes : ndarray(shape=[nbody, 4]) tight boxes, m
    alert : float, m

    Returns
    -------
    pairs : ndarray(shape=[np, 2], dtype=int64), unsorted.

    The cell is at least the largest grown box, so two overlapping boxes
    have their centres in the same or adjacent cells; each body sits in the
    cell of its box centre. The cell is enlarged when the grid would have
    more than ~4 cells per body (sparse scenes), which keeps memory O(N).
    """
    n = boxes.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    half = 0.5 * alert
    cell = 0.0
    x0 = np.inf
    y0 = np.inf
    x1 = -np.inf
    y1 = -np.inf
    for i in range(n):
        w = max(boxes[i, 2] - boxes[i, 0], boxes[i, 3] - boxes[i, 1]) + alert
        if w > cell:
            cell = w
        mx = 0.5 * (boxes[i, 0] + boxes[i, 2])
        my = 0.5 * (boxes[i, 1] + boxes[i, 3])
        x0 = min(x0, mx)
        y0 = min(y0, my)
        x1 = max(x1, mx)
        y1 = max(y1, my)
    if not cell > 0.0:
        cell = 1.0
    # bodies absurdly far apart for their size: a cell count that fits an
    # integer (the loop below coarsens the grid further)
    span = max(x1 - x0, y1 - y0)
    if span / cell > 1.0e9:
        cell = span / 1.0e9
    nx = int((x1 - x0) / cell) + 1
    ny = int((y1 - y0) / cell) + 1
    while nx * ny > 4 * n + 16:
        cell *= 1.5
        nx = int((x1 - x0) / cell) + 1
        ny = int((y1 - y0) / cell) + 1
    ncell = nx * ny
    # counting sort of the bodies by cell
    body_cell = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = int((0.5 * (boxes[i, 0] + boxes[i, 2]) - x0) / cell)
        cy = int((0.5 * (boxes[i, 1] + boxes[i, 3]) - y0) / cell)
        c = cx * ny + cy
        body_cell[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    cursor = cell_start[:-1].copy()
    cell_bodies = np.empty(n, np.int64)
    for i in range(n):
        c = body_cell[i]
        cell_bodies[cursor[c]] = i
        cursor[c] += 1
    dummy = np.zeros((0, 2), np.int64)
    npairs = _scan_grid(boxes, half, cell_start, cell_bodies, nx, ny, x0, y0, cell, dummy, False)
    pairs = np.empty((npairs, 2), np.int64)
    _scan_grid(boxes, half, cell_start, cell_bodies, nx, ny, x0, y0, cell, pairs, True)
    return pairs


@njit(cache=True)
def _wall_hit(boxes, i, wall_a, wall_b, wall_normal, w, alert):
    """Is body i's box within alert of wall w's half-plane, inside the wall's extent?"""
    ax = wall_a[w, 0]
    ay = wall_a[w, 1]
    nx_ = wall_normal[w, 0]
    ny_ = wall_normal[w, 1]
    tx = wall_b[w, 0] - ax
    ty = wall_b[w, 1] - ay
    length = np.sqrt(tx * tx + ty * ty)
    if length > 0.0:
        tx /= length
        ty /= length
    dmin = np.inf
    smin = np.inf
    smax = -np.inf
    for cx in range(2):
        for cy in range(2):
            px = boxes[i, 2 * cx] - ax
            py = boxes[i, 1 + 2 * cy] - ay
            d = px * nx_ + py * ny_
            s = px * tx + py * ty
            dmin = min(dmin, d)
            smin = min(smin, s)
            smax = max(smax, s)
    return dmin < alert and smax >= -alert and smin <= length + alert


@njit(cache=True)
def wall_pairs_kernel(boxes, wall_a, wall_b, wall_normal, alert):
    """Candidate (body, wall) pairs, ndarray(shape=[nbw, 2], dtype=int64), body-major.

    A body is a candidate of a wall when some corner of its box is closer
    than ``alert`` to the wall line or behind it, and the box's shadow on
    the wall line meets the wall segment grown by ``alert``. Bodies behind a
    wall are kept on purpose: the narrow phase reports them as overlaps.
    O(nbody * nw); the box has four walls.
    """
    n = boxes.shape[0]
    nw = wall_a.shape[0]
    count = 0
    for i in range(n):
        for w in range(nw):
            if _wall_hit(boxes, i, wall_a, wall_b, wall_normal, w, alert):
                count += 1
    out = np.empty((count, 2), np.int64)
    k = 0
    for i in range(n):
        for w in range(nw):
            if _wall_hit(boxes, i, wall_a, wall_b, wall_normal, w, alert):
                out[k, 0] = i
                out[k, 1] = w
                k += 1
    return out
