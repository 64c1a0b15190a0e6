"""Edge-based smoothing cells of a linear-triangle mesh (ES-FEM).

An edge's smoothing cell is made of one third of each triangle next to
the edge (the sub-triangle spanned by the edge and the triangle's
centroid): an interior edge's cell covers two triangles and has four
nodes, a boundary edge's cell covers one and has three. The displacement
gradient smoothed over a cell is the area-weighted mean of the constant
gradients of its triangles,

    grad_c u = sum_e (A_e / 3) grad_e u / A_c,    A_c = sum_e A_e / 3,

a constant gradient over four (or three) nodes. The cells tile the mesh:
each triangle gives one third of its area to each of its three edges.

Cells are stored padded to four nodes: a boundary cell repeats its first
node in the fourth place with a zero gradient, so every kernel loops over
four nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EdgeCells:
    """The edge smoothing cells of one T3 mesh.

    Attributes
    ----------
    nodes : (c, 4) int64, the cell's nodes: the edge's two nodes, the node
        opposite in the first triangle, the node opposite in the second
        (boundary edge: ``nodes[:, 0]`` again)
    elements : (c, 2) int64, the triangles of the cell (-1: none)
    positions : (c, 2, 3) int64, where each node of each of the cell's
        triangles sits in ``nodes`` (rows of a missing triangle: 0)
    of_element : (m, 3) int64, the three cells of each triangle (its
        edges 01, 12, 20)
    """

    nodes: np.ndarray
    elements: np.ndarray
    positions: np.ndarray
    of_element: np.ndarray


_CACHE: dict = {}


def edge_cells(elements: np.ndarray) -> EdgeCells:
    """The edge smoothing cells of the triangles ``elements`` (m, 3) int
    (ccw corners); cached per mesh."""
    elements = np.ascontiguousarray(elements, dtype=np.int64)
    if elements.ndim != 2 or elements.shape[1] != 3:
        raise ValueError(f"edge smoothing needs linear triangles (m, 3), got {elements.shape}")
    key = (elements.shape, elements.tobytes())
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    m = elements.shape[0]
    local = np.array([[0, 1], [1, 2], [2, 0]])
    ends = elements[:, local].reshape(3 * m, 2)               # (3m, 2) edges in element order
    keys = np.sort(ends, axis=1)
    uniq, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    c = uniq.shape[0]
    count = np.bincount(inverse, minlength=c)
    if np.any(count > 2):
        raise ValueError("an edge is shared by more than two triangles (not a manifold mesh)")
    cell_elements = np.full((c, 2), -1, dtype=np.int64)
    slot = np.zeros(c, dtype=np.int64)
    nodes = np.empty((c, 4), dtype=np.int64)
    positions = np.zeros((c, 2, 3), dtype=np.int64)
    # the cell's first two nodes: the edge as its first triangle runs it
    nodes[:, :2] = ends[first]
    for row in range(3 * m):
        cell = inverse[row]
        e, j = divmod(row, 3)
        s = slot[cell]
        slot[cell] += 1
        cell_elements[cell, s] = e
        opposite = elements[e, (j + 2) % 3]
        nodes[cell, 2 + s] = opposite
    boundary = cell_elements[:, 1] < 0
    nodes[boundary, 3] = nodes[boundary, 0]
    for s in range(2):
        has = cell_elements[:, s] >= 0
        for i in range(3):
            node = elements[cell_elements[has, s], i]
            # the first match: a boundary cell's padding repeats node 0 in place 3
            positions[has, s, i] = np.argmax(nodes[has] == node[:, None], axis=1)
    out = EdgeCells(nodes, cell_elements, positions,
                    np.ascontiguousarray(inverse.reshape(m, 3), dtype=np.int64))
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = out
    return out


def cell_gradients(X: np.ndarray, elements: np.ndarray, cells: EdgeCells):
    """Smoothed shape-function gradients and areas of the cells.

    X : (B, n, 2) reference coordinates, m; elements (m, 3).
    Returns b (B, c, 4, 2), 1/m (grad_c u = sum_I u_I (x) b_I; the padding
    node's row is zero) and A (B, c) cell areas, m^2.
    """
    Xe = X[:, elements]                                        # (B, m, 3, 2)
    d1 = Xe[:, :, 1] - Xe[:, :, 0]
    d2 = Xe[:, :, 2] - Xe[:, :, 0]
    twice = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]   # (B, m) 2 A_e
    # grad N_i = (rot90 of the opposite edge) / 2A_e
    y, x = Xe[..., 1], Xe[..., 0]
    dN = np.empty(Xe.shape)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        dN[:, :, i, 0] = (y[:, :, j] - y[:, :, k]) / twice
        dN[:, :, i, 1] = (x[:, :, k] - x[:, :, j]) / twice
    B = X.shape[0]
    c = cells.nodes.shape[0]
    b = np.zeros((B, c, 4, 2))
    A = np.zeros((B, c))
    for s in range(2):
        has = np.flatnonzero(cells.elements[:, s] >= 0)
        e = cells.elements[has, s]
        share = twice[:, e] / 6.0                               # (B, h) A_e / 3
        A[:, has] += share
        for i in range(3):
            pos = cells.positions[has, s, i]
            b[:, has, pos] += share[..., None] * dN[:, e, i]
    b /= A[..., None, None]
    return b, A


__all__ = ["EdgeCells", "edge_cells", "cell_gradients"]
