"""The one polygon routine: area, perimeter, centroid, polar moment;
batched and ragged shapes; no cancellation far from the origin."""

import numpy as np
import pytest

from deckrun.geometry import polygon_area, polygon_geometry, polygon_perimeter


def regular(n, d=1.0, angle=0.0, centre=(0.0, 0.0)):
    t = angle + 2 * np.pi * np.arange(n) / n
    return np.asarray(centre, float) + 0.5 * d * np.column_stack([np.cos(t), np.sin(t)])


def test_rectangle_exact():
    a, b = 0.3, 0.1
    v = np.array([[0, 0], [a, 0], [a, b], [0, b]], float) + 2.0
    g = polygon_geometry(v)
    assert g.area == pytest.approx(a * b, rel=1e-14)
    assert g.perimeter == pytest.approx(2 * (a + b), rel=1e-14)
    np.testing.assert_allclose(g.centroid, [2 + a / 2, 2 + b / 2], rtol=1e-14)
    assert g.polar_moment == pytest.approx(a * b * (a * a + b * b) / 12, rel=1e-12)
    assert polygon_area(v[::-1]) == pytest.approx(-a * b, rel=1e-14)     # clockwise: negative


def test_no_cancellation_far_from_the_origin():
    # a 1 mm pentagon 1 m from the origin: raw shoelace loses ~6 digits
    v = regular(5, 1e-3, 0.3)
    far = v + [1.0, -0.7]
    near, shifted = polygon_geometry(v), polygon_geometry(far)
    assert shifted.area == pytest.approx(near.area, rel=1e-12)
    assert shifted.polar_moment == pytest.approx(near.polar_moment, rel=1e-10)
    np.testing.assert_allclose(shifted.centroid, near.centroid + [1.0, -0.7], rtol=0, atol=1e-15)
    exact = 5 / 8 * 1e-6 * np.sin(2 * np.pi / 5)
    assert shifted.area == pytest.approx(exact, rel=1e-12)


def test_batched_and_ragged_agree():
    rng = np.random.default_rng(0)
    polys = [regular(k, rng.uniform(0.5, 2), rng.uniform(0, 6), rng.uniform(-5, 5, 2))
             for k in (3, 5, 7, 5)]
    ragged = polygon_geometry(np.concatenate(polys), np.cumsum([0] + [len(p) for p in polys]))
    for p, poly in enumerate(polys):
        one = polygon_geometry(poly)
        for name in ("area", "perimeter", "polar_moment"):
            assert getattr(ragged, name)[p] == pytest.approx(float(getattr(one, name)), rel=1e-13)
        np.testing.assert_allclose(ragged.centroid[p], one.centroid, rtol=1e-13)
    batch = np.stack([polys[1], polys[3]])               # (2, 5, 2)
    g = polygon_geometry(batch)
    assert g.area.shape == (2,) and g.centroid.shape == (2, 2)
    np.testing.assert_allclose(g.area, [ragged.area[1], ragged.area[3]], rtol=1e-14)
    np.testing.assert_allclose(polygon_perimeter(batch[None]), [[ragged.perimeter[1],
                                                                ragged.perimeter[3]]])


def test_bad_shapes():
    with pytest.raises(ValueError, match=r"\(\.\.\., k, 2\)"):
        polygon_geometry(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="offsets"):
        polygon_geometry(np.zeros((4, 2)), [0, 2, 5])


def test_shape_around_the_origin_is_not_shifted():
    # a rigid body's vertices in its own frame: the snapped reference point
    # is 0, so the numbers are those of the plain shoelace formula (the
    # rigid masses, and hence the regression decks, do not change)
    v = regular(5, 1e-3, 0.5 * np.pi)
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    g = polygon_geometry(v)
    assert g.area == area
    assert g.centroid[0] == ((x + xn) * cross).sum() / (6.0 * area)
