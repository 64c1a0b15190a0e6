"""Edge smoothing cells (deckrun.fem.smoothing): topology and the smoothed
gradient, on a distorted structured mesh."""

import numpy as np

from deckrun.fem.smoothing import cell_gradients, edge_cells
from deckrun.testing.meshes import unit_square


def test_cells_tile_the_mesh_one_per_edge():
    m = unit_square(4, 3, perturb=0.2, seed=3)
    cells = edge_cells(m.elements)
    nx, ny = 4, 3
    # edges of a structured triangulation: horizontal, vertical, one diagonal per cell
    assert cells.nodes.shape == (nx * (ny + 1) + ny * (nx + 1) + nx * ny, 4)
    boundary = cells.elements[:, 1] < 0
    assert boundary.sum() == 2 * (nx + ny)
    # a boundary cell's fourth node is its padding (its first node again)
    assert np.array_equal(cells.nodes[boundary, 3], cells.nodes[boundary, 0])
    # every triangle lies in exactly the three cells of its edges
    counts = np.bincount(cells.elements[cells.elements >= 0], minlength=len(m.elements))
    assert np.all(counts == 3)
    for e, row in enumerate(cells.of_element):
        assert all(e in cells.elements[c] for c in row)
    # the positions point at the triangle's own nodes
    for c in range(len(cells.nodes)):
        for s in range(2):
            e = cells.elements[c, s]
            if e >= 0:
                assert np.array_equal(cells.nodes[c, cells.positions[c, s]], m.elements[e])
    _, A = cell_gradients(m.nodes[None], m.elements, cells)
    assert np.isclose(A.sum(), 1.0, rtol=1e-13)        # the unit square's area


def test_smoothed_gradient_of_an_affine_field_is_exact():
    m = unit_square(5, perturb=0.25, seed=4)
    cells = edge_cells(m.elements)
    G = np.array([[0.3, -0.2], [0.15, 0.4]])
    u = m.nodes @ G.T + np.array([0.1, 0.2])
    b, _ = cell_gradients(m.nodes[None], m.elements, cells)
    grad = np.einsum("cki,ckJ->ciJ", u[cells.nodes], b[0])
    assert np.abs(grad - G).max() < 1e-13
    # a boundary cell's padding row carries no gradient
    boundary = cells.elements[:, 1] < 0
    assert np.all(b[0][boundary, 3] == 0.0)
