"""Broad phase: the cell grid finds exactly the brute-force candidate pairs."""

import numpy as np
import pytest

from deckrun.contact import GeometrySnapshot, bounding_boxes, box_walls, broad_phase, broad_phase_reference
from deckrun.contact.broad_phase import bounding_boxes_reference
from deckrun.testing.scenes import lattice_scene, regular_polygon_boundary
from deckrun.errors import NumericalFailure


def random_scene(seed, nbody=80, box=10.0, alert=0.1):
    """Bodies of mixed kinds and sizes (0.1..1.5 m) at random places, overlaps allowed."""
    rng = np.random.default_rng(seed)
    disks, polys = [], []
    for _ in range(nbody):
        c = rng.uniform(0.0, box, 2)
        r = rng.uniform(0.05, 0.75)
        if rng.uniform() < 0.4:
            disks.append((c, r))
        else:
            polys.append(regular_polygon_boundary(c, r, rng.uniform(0, 6.3), int(rng.integers(3, 7)),
                                                  int(rng.integers(1, 5))))
    return GeometrySnapshot.from_bodies(disks, polys, box_walls(0.5, 0.5, box - 0.5, box - 0.5), alert)


def assert_same(a, b):
    np.testing.assert_array_equal(a.pairs, b.pairs)
    np.testing.assert_array_equal(a.body_wall, b.body_wall)
    np.testing.assert_allclose(a.boxes, b.boxes)


@pytest.mark.parametrize("seed", range(6))
def test_grid_equals_brute_force_on_random_scenes(seed):
    snap = random_scene(seed, alert=0.05 * (seed + 1))
    grid, brute = broad_phase(snap), broad_phase_reference(snap)
    assert grid.pairs.shape[0] > 0 and grid.body_wall.shape[0] > 0
    assert_same(grid, brute)
    assert np.all(grid.pairs[:, 0] < grid.pairs[:, 1])


def test_grid_equals_brute_force_on_dense_lattice():
    snap = lattice_scene(300, disk_fraction=0.3, polydispersity=0.2, seed=3)
    assert_same(broad_phase(snap), broad_phase_reference(snap))


def test_sparse_scene_enlarges_cells_and_stays_exact():
    # Tiny bodies spread far apart would need ~1e8 cells of their own size.
    rng = np.random.default_rng(1)
    centres = rng.uniform(0.0, 1e3, (200, 2))
    centres[1] = centres[0] + [0.015, 0.0]
    snap = GeometrySnapshot.from_bodies([(c, 0.01) for c in centres], alert=0.001)
    grid = broad_phase(snap)
    assert_same(grid, broad_phase_reference(snap))
    assert [0, 1] in grid.pairs.tolist()


def test_alert_is_split_between_the_two_boxes():
    # Two unit squares 0.3 apart along x: candidates iff alert > 0.3.
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    for alert, expected in ((0.29, 0), (0.31, 1)):
        snap = GeometrySnapshot.from_bodies(polylines=[sq, sq + [1.3, 0.0]], alert=alert)
        assert broad_phase(snap).pairs.shape[0] == expected
        assert broad_phase_reference(snap).pairs.shape[0] == expected


def test_walls_catch_bodies_near_and_behind_but_not_beyond_the_extent():
    walls = (np.array([[0.0, 0.0]]), np.array([[10.0, 0.0]]), np.array([[0.0, 1.0]]))
    disks = [((5.0, 0.55), 0.5),   # 0.05 above the wall: candidate
             ((5.0, 0.7), 0.5),    # 0.2 above: not with alert 0.1
             ((5.0, -3.0), 0.5),   # escaped behind the wall: candidate (reported as an overlap)
             ((12.0, 0.4), 0.5)]   # beyond the wall's end: not
    snap = GeometrySnapshot.from_bodies(disks, walls=walls, alert=0.1)
    for bp in (broad_phase(snap), broad_phase_reference(snap)):
        assert bp.body_wall.tolist() == [[0, 0], [2, 0]]


def test_degenerate_scenes():
    empty = GeometrySnapshot.from_bodies(alert=0.1)
    assert broad_phase(empty).pairs.shape == (0, 2)
    one = GeometrySnapshot.from_bodies([((0, 0), 1.0)], alert=0.1)
    assert broad_phase(one).pairs.shape == (0, 2)


def test_boxes_match_reference_and_non_finite_positions_are_named():
    snap = random_scene(7)
    np.testing.assert_allclose(bounding_boxes(snap), bounding_boxes_reference(snap))
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    bad = GeometrySnapshot.from_bodies([((0, 0), 1.0)], [sq, sq + [np.nan, 0]], alert=0.1)
    with pytest.raises(NumericalFailure, match="body 2"):
        broad_phase(bad)
