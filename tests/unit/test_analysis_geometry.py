"""Circularity, rearrangement and local strain."""

import numpy as np
import pytest

from deckrun.analysis import (Snapshot, circularity, force_network, jamming_branch_lengths,
                              local_strain, rearrangement, regular_polygon_circularity)
from deckrun.testing import snapshots
from deckrun.geometry import polygon_geometry


def _regular_polygon(n, d, angle=0.0, centre=(0.0, 0.0)):
    t = angle + 2 * np.pi * np.arange(n) / n
    return np.asarray(centre) + 0.5 * d * np.column_stack([np.cos(t), np.sin(t)])


def test_regular_pentagon_circularity():
    g = polygon_geometry(_regular_polygon(5, 1e-3, 0.3, (2.0, 1.0)))
    area, perimeter, centroid = g.area, g.perimeter, g.centroid
    np.testing.assert_allclose(centroid, [2.0, 1.0])
    snap = Snapshot(centre=[centroid], area=[area], perimeter=[perimeter], box=[0, 3, 0, 3])
    assert circularity(snap) == pytest.approx(0.864806, abs=5e-7)
    assert regular_polygon_circularity(5) == pytest.approx(np.pi / (5 * np.tan(np.pi / 5)))
    assert regular_polygon_circularity(0) == 1.0


def test_polygonised_disk_circularity():
    g = polygon_geometry(_regular_polygon(40, 1.0))
    area, perimeter = g.area, g.perimeter
    assert 4 * np.pi * area / perimeter ** 2 == pytest.approx(regular_polygon_circularity(40))


def test_affine_inward_motion_has_zero_theta():
    snap = snapshots.square_lattice(5, 5, strain_rate=0.3)
    theta, mean = rearrangement(snap)
    centre_particle = 12                     # sits on the box centre: no direction
    assert np.isnan(theta[centre_particle])
    assert np.nanmax(theta) < 1e-12 and mean < 1e-12
    outward = snap.replace(velocity=-snap.velocity)
    assert rearrangement(outward)[1] == pytest.approx(1.0)


def test_random_velocities_give_theta_one_half():
    # Uniform random directions make theta_i uniform on [0, 1]: mean 1/2,
    # SD 1/sqrt(12). With N = 4000 the standard error is 0.0046; 0.02 is 4.4 SE.
    rng = np.random.default_rng(2026)
    n = 4000
    centre = rng.uniform(0, 1, (n, 2))
    velocity = rng.normal(size=(n, 2))
    snap = Snapshot(centre=centre, area=np.full(n, 1e-4), box=[0, 1, 0, 1], velocity=velocity)
    theta, mean = rearrangement(snap)
    assert mean == pytest.approx(0.5, abs=0.02)
    assert np.all((theta >= 0) & (theta <= 1))
    assert np.std(theta) == pytest.approx(1 / np.sqrt(12), abs=0.02)


def test_zero_velocity_particles_are_excluded():
    snap = Snapshot(centre=[[0.2, 0.5], [0.8, 0.5]], area=[0.1, 0.1], box=[0, 1, 0, 1],
                    velocity=[[1.0, 0.0], [0.0, 0.0]])
    theta, mean = rearrangement(snap)
    assert theta[0] == pytest.approx(0.0) and np.isnan(theta[1]) and mean == pytest.approx(0.0)
    # the mean-of-centres option: x_c = (0.5, 0.5) here as well
    assert rearrangement(snap, centre="mean")[1] == pytest.approx(0.0)


def test_local_strain_uniform_shrink():
    jam = snapshots.square_lattice(4, 4)
    now = jam.replace(centre=0.9 * jam.centre, centre_jam=jam.centre)
    eps_l, n = local_strain(now, force_network(now))
    assert n == 24
    assert eps_l == pytest.approx(np.log(0.9))


def test_local_strain_uses_listed_jamming_lengths():
    jam = snapshots.square_lattice(2, 1)
    now = jam.replace(centre_jam=jam.centre, jam_pairs=[[1, 0]], jam_branch_length=[2.0])
    np.testing.assert_allclose(jamming_branch_lengths(now, [0], [1]), [2.0])
    eps_l, n = local_strain(now, force_network(now))
    assert (eps_l, n) == (pytest.approx(np.log(0.5)), 1)
