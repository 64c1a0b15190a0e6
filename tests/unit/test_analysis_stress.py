"""Packing fraction, wall pressure and the granular stress tensor."""

import numpy as np
import pytest

from deckrun.analysis import (Snapshot, granular_stress, packing_fraction, particle_pressures,
                              stress_pressure, volumetric_strain, wall_pressure, wall_pressures)
from deckrun.testing import snapshots


@pytest.mark.parametrize("nodes", [1, 2, 3])
def test_lattice_wall_pressure_equals_stress_pressure(nodes):
    d, f = 0.002, 3.0
    snap = snapshots.square_lattice(4, 4, diameter=d, force=f, nodes_per_contact=nodes)
    np.testing.assert_allclose(wall_pressures(snap), f / d)
    sigma = granular_stress(snap)
    np.testing.assert_allclose(sigma, (f / d) * np.eye(2), atol=1e-9 * f / d)
    assert stress_pressure(sigma) == pytest.approx(wall_pressure(snap), rel=1e-12)
    # particle stress: M^i / V_i with M^i = -f d I and V_i = pi d^2 / 4
    np.testing.assert_allclose(particle_pressures(snap), f * d / (np.pi * d * d / 4),
                               rtol=1e-12)


def test_rectangular_lattice_pressure():
    snap = snapshots.square_lattice(6, 3, diameter=1.0, force=2.0)
    assert wall_pressure(snap) == pytest.approx(2.0)
    assert stress_pressure(granular_stress(snap)) == pytest.approx(2.0)


def test_packing_fraction_both_areas_and_strain():
    snap = Snapshot(centre=np.zeros((2, 2)), area=[0.3, 0.2], area_initial=[0.31, 0.21],
                    box=[0, 1, 0, 1], phi_jam=0.4)
    assert packing_fraction(snap) == pytest.approx(0.5)
    assert packing_fraction(snap, initial_area=True) == pytest.approx(0.52)
    assert volumetric_strain(0.5, 0.4) == pytest.approx(-np.log(0.4 / 0.5))


def _concurrent_forces(rng, centre, radius):
    """Three contact forces on a disk, concurrent at one point and summing to zero."""
    target = centre + 0.4 * radius * rng.uniform(-1, 1, 2)
    angles = np.array([0.3, 2.4, 4.3]) + rng.uniform(-0.2, 0.2, 3)
    points = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    dirs = target - points
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    # magnitudes m with sum m_k dirs_k = 0: the null space of the 2 x 3 matrix
    _, _, vt = np.linalg.svd(dirs.T)
    m = vt[-1] * np.sign(vt[-1].sum())
    return points, dirs * m[:, None]


def test_stress_symmetric_for_torque_free_frictional_forces():
    rng = np.random.default_rng(7)
    centres = np.array([[2.0, 2.0], [5.0, 3.0], [3.0, 6.0]])
    a, pts, frc = [], [], []
    for k, c in enumerate(centres):
        p, f = _concurrent_forces(rng, c, 0.5)
        assert np.all(np.linalg.norm(f, axis=1) > 1e-3)
        a += [k] * 3
        pts.append(p)
        frc.append(f)
    pts, frc = np.vstack(pts), np.vstack(frc)
    nrm = frc / np.linalg.norm(frc, axis=1)[:, None]   # normals only orient pairs here
    snap = Snapshot(centre=centres, area=np.full(3, 0.8), box=[0, 8, 0, 8],
                    contact_body_a=a, contact_body_b=np.full(9, -1),
                    contact_point=pts, contact_normal=nrm, contact_force=frc)
    sigma = granular_stress(snap)
    # the forces are not central (they do not pass through the centres) ...
    arms = pts - centres[np.repeat(np.arange(3), 3)]
    cross = np.abs(arms[:, 0] * frc[:, 1] - arms[:, 1] * frc[:, 0])
    assert cross.max() > 1e-2
    # ... yet each disk is torque free, so sigma is symmetric
    assert sigma[0, 1] == pytest.approx(sigma[1, 0], abs=1e-12)


def test_antisymmetric_part_is_the_net_torque():
    snap = snapshots.square_lattice(2, 2, force=1.0, nodes_per_contact=1)
    # add a tangential force on particle 0 at its right contact point: a torque
    point = np.array([[1.0, 0.5]])
    t = 0.25
    extra = dict(
        contact_body_a=np.r_[snap.contact_body_a, 0], contact_body_b=np.r_[snap.contact_body_b, -1],
        contact_point=np.r_[snap.contact_point, point],
        contact_normal=np.r_[snap.contact_normal, [[0.0, 1.0]]],
        contact_force=np.r_[snap.contact_force, [[0.0, t]]],
        contact_status=np.r_[snap.contact_status, 2])
    sigma = granular_stress(snap.replace(**extra))
    torque = 0.5 * t           # arm (0.5, 0) x force (0, t)
    assert -(sigma[1, 0] - sigma[0, 1]) * snap.box_area == pytest.approx(torque)
