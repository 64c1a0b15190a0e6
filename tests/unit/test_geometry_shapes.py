"""Shapes: areas, perimeters, circularity and shape factor against closed forms
(REFERENCE.md section A)."""

import math

import numpy as np
import pytest

from deckrun.geometry import (check_shape, circularity, disk_boundary, polygon_area,
                              polygon_perimeter, regular_polygon_circularity,
                              regular_polygon_vertices, rotation_matrix, shape_area,
                              shape_circularity, shape_factor, shape_perimeter)


def test_pentagon_numbers_from_reference():
    assert regular_polygon_circularity(5) == pytest.approx(0.864806, abs=1e-6)
    assert shape_factor(5) == pytest.approx(2.377641, abs=1e-6)
    assert shape_factor(0) == math.pi
    assert shape_circularity("disk") == 1.0
    # V_p = (n d^2 / 8) sin(2 pi / n) = c d^2 / 4
    assert shape_area("polygon", 5, 2.0) == pytest.approx(shape_factor(5) * 4.0 / 4.0)


@pytest.mark.parametrize("n", [3, 4, 5, 6, 12])
def test_polygon_vertices_match_closed_forms(n):
    d = 1.7
    v = regular_polygon_vertices(n, d, angle=0.3, centre=(2.0, -1.0))
    assert v.shape == (n, 2)
    assert np.allclose(np.hypot(*(v - [2.0, -1.0]).T), d / 2)
    assert polygon_area(v) == pytest.approx(shape_area("polygon", n, d), rel=1e-13)
    assert polygon_area(v) > 0                      # counter-clockwise
    assert polygon_perimeter(v) == pytest.approx(shape_perimeter("polygon", n, d), rel=1e-13)
    assert circularity(v) == pytest.approx(math.pi / (n * math.tan(math.pi / n)), rel=1e-13)
    assert circularity(v[::-1]) == pytest.approx(circularity(v))   # orientation-free


def test_first_vertex_points_up_at_angle_zero():
    v = regular_polygon_vertices(5, 1.0)
    assert np.allclose(v[0], [0.0, 0.5])


@pytest.mark.parametrize("n", [8, 22, 100])
def test_polygonised_disk_circularity(n):
    p = disk_boundary(n, 1.0, angle=0.1)
    assert circularity(p) == pytest.approx(regular_polygon_circularity(n), rel=1e-13)
    assert circularity(disk_boundary(4000)) == pytest.approx(1.0, abs=1e-6)


def test_vectorised_area_and_disk_perimeter():
    d = np.array([0.8, 1.0, 1.2])
    assert np.allclose(shape_area("disk", 0, d), math.pi * d ** 2 / 4)
    assert shape_perimeter("disk", 0, 1.0) == math.pi


def test_rotation_matrix_is_ccw():
    assert np.allclose(rotation_matrix(math.pi / 2) @ [1.0, 0.0], [0.0, 1.0])


@pytest.mark.parametrize("args", [("square", 4), ("polygon", 2), ("polygon", 4.5)])
def test_bad_shapes_are_named(args):
    with pytest.raises(ValueError, match="polygon|shape"):
        check_shape(*args)
    assert check_shape("disk", 7) == ("disk", 0)
