"""Biaxial shear statistics on hand-built states with known answers: the
stress ratio of a known wall stress state, the box strains, the fabric
anisotropy of known normal sets, and the residual-state test on
synthetic series."""

import numpy as np
import pytest

from deckrun.analysis import Snapshot, thermo_values
from deckrun.analysis.shear import (MIN_SAMPLES, axial_strain, fabric_anisotropy,
                                    fabric_tensor, principal_wall_stresses, residual_state,
                                    stress_ratio, volumetric_strain_box)


def _walls_snapshot(sigma_1, sigma_3, box=(0.0, 2.0, 0.0, 1.0), box_shear=None):
    """A snapshot whose wall forces carry sigma_1 on bottom/top and sigma_3 on left/right."""
    xmin, xmax, ymin, ymax = box
    width, height = xmax - xmin, ymax - ymin
    forces = [sigma_3 * height, sigma_3 * height, sigma_1 * width, sigma_1 * width]
    return Snapshot(centre=np.zeros((1, 2)), area=[0.5], box=box, wall_force=forces,
                    box_shear=box_shear)


def test_stress_ratio_of_a_known_wall_state():
    snap = _walls_snapshot(sigma_1=300.0, sigma_3=100.0)
    assert principal_wall_stresses(snap) == pytest.approx((300.0, 100.0))
    # p = 200, q = 100
    assert stress_ratio(300.0, 100.0) == pytest.approx(0.5)
    assert thermo_values(snap, ["q_p"])["q_p"] == pytest.approx(0.5)
    assert stress_ratio(100.0, 100.0) == 0.0
    assert np.isnan(stress_ratio(0.0, 0.0))


def test_box_strains_from_the_shear_start():
    start = (0.0, 1.0, 0.0, 1.0)
    now = (0.0, 1.25, 0.1, 0.8)           # height 0.7, width 1.25: area 0.875
    assert axial_strain(now, start) == pytest.approx(0.3)
    assert volumetric_strain_box(now, start) == pytest.approx(0.125)
    snap = _walls_snapshot(1.0, 1.0, box=now, box_shear=start)
    values = thermo_values(snap, ["eps_a", "eps_v"])
    assert values["eps_a"] == pytest.approx(0.3)
    assert values["eps_v"] == pytest.approx(0.125)


def test_box_strains_are_undefined_without_a_shear():
    snap = _walls_snapshot(1.0, 1.0)
    values = thermo_values(snap, ["eps_a", "eps_v"])
    assert np.isnan(values["eps_a"]) and np.isnan(values["eps_v"])


def test_fabric_anisotropy_of_known_normals():
    angles = np.linspace(0.0, np.pi, 360, endpoint=False)     # uniform: isotropic
    uniform = np.column_stack([np.cos(angles), np.sin(angles)])
    assert fabric_tensor(uniform) == pytest.approx(0.5 * np.eye(2), abs=1e-12)
    assert fabric_anisotropy(uniform) == pytest.approx(0.0, abs=1e-12)
    vertical = np.tile([0.0, 1.0], (7, 1)) * np.where(np.arange(7) % 2, 1, -1)[:, None]
    assert fabric_anisotropy(vertical) == pytest.approx(2.0)
    # P(theta) = (1 + a cos 2 theta) / pi sampled exactly: fabric anisotropy a
    a = 0.4
    weights = 1.0 + a * np.cos(2 * angles)
    f = np.einsum("k,ka,kb->ab", weights, uniform, uniform) / weights.sum()
    f2, f1 = np.linalg.eigvalsh(f)
    assert 2 * (f1 - f2) / (f1 + f2) == pytest.approx(a)
    assert np.isnan(fabric_anisotropy(np.zeros((0, 2))))


def test_fabric_anisotropy_keyword_counts_particle_pairs_only():
    # a 2 x 1 pair of touching particles pressed by the side walls: one
    # horizontal particle pair (a_c = 2); the wall contacts are left out
    snap = Snapshot(
        centre=[[0.5, 0.5], [1.5, 0.5]], area=[0.7, 0.7], box=[0.0, 2.0, 0.0, 1.0],
        contact_body_a=[1, 0, 1], contact_body_b=[0, -1, -2],
        contact_point=[[1.0, 0.5], [0.0, 0.5], [2.0, 0.5]],
        contact_normal=[[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]],
        contact_force=[[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]],
        wall_force=[1.0, 1.0, 0.0, 0.0])
    assert thermo_values(snap, ["a_c"])["a_c"] == pytest.approx(2.0)


def _series(k, q_p, phi, eps_end=0.3):
    eps = np.linspace(0.0, eps_end, k)
    return eps, q_p(eps), phi(eps)


def test_residual_state_found_on_a_noisy_plateau():
    rng = np.random.default_rng(3)
    eps, q_p, phi = _series(
        600, lambda e: 0.45 * (1 - np.exp(-e / 0.02)) + 0.01 * rng.standard_normal(e.size),
        lambda e: 0.80 - 0.02 * (1 - np.exp(-e / 0.03)) + 5e-4 * rng.standard_normal(e.size))
    state = residual_state(eps, q_p, phi, window=0.05, qp_tol=0.02, phi_tol=0.002)
    assert state.reached, state.reason
    assert state.eps_a_start == pytest.approx(0.25) and state.eps_a_end == pytest.approx(0.3)
    assert state.q_p.mean == pytest.approx(0.45, abs=0.005)
    assert state.q_p.std == pytest.approx(0.01, rel=0.25)
    assert state.phi.mean == pytest.approx(0.78, abs=5e-4)
    assert state.samples == np.count_nonzero(eps >= 0.25)


def test_residual_state_refuses_a_rising_series():
    eps, q_p, phi = _series(600, lambda e: 0.2 + 1.0 * e, lambda e: 0.8 + 0 * e)
    state = residual_state(eps, q_p, phi, window=0.05, qp_tol=0.02, phi_tol=0.002)
    assert not state.reached
    assert state.q_p.trend == pytest.approx(0.05)
    assert "q/p trend" in state.reason and "phi" not in state.reason


def test_residual_state_refuses_a_dilating_packing():
    eps, q_p, phi = _series(600, lambda e: 0.4 + 0 * e, lambda e: 0.8 - 0.1 * e)
    state = residual_state(eps, q_p, phi, window=0.05, qp_tol=0.02, phi_tol=0.002)
    assert not state.reached and "phi trend" in state.reason
    assert state.phi.trend == pytest.approx(-0.005)


def test_residual_state_needs_one_window_and_enough_samples():
    eps, q_p, phi = _series(600, lambda e: 0.4 + 0 * e, lambda e: 0.8 + 0 * e, eps_end=0.04)
    assert "less than one window" in residual_state(eps, q_p, phi, 0.05, 0.02, 0.002).reason
    eps, q_p, phi = _series(4 * MIN_SAMPLES, lambda e: 0.4 + 0 * e,
                            lambda e: 0.8 + 0 * e)
    state = residual_state(eps, q_p, phi, 0.05, 0.02, 0.002)
    assert not state.reached and "samples" in state.reason
    assert residual_state([], [], [], 0.05, 0.02, 0.002).reason == "no samples"


def test_a_simple_shear_names_its_strain_and_ratio():
    from deckrun.driver.shear import SimpleShear
    shear = SimpleShear(pressure=100.0, speed=1e-3, inertial=1e-4, window=0.05)
    for k in range(1001):                      # tau/p rising by 0.5 over the window
        g = 1e-3 * k
        shear.record(g, 0.2 + 10.0 * g, 0.8)
    state = shear.residual()
    assert not state.reached and "tau_p trend +0.5" in state.reason
    assert state.eps_a_end == pytest.approx(1.0) and state.strain == "gamma_s"
    assert shear.run_info()["residual"]["ratio"] == "tau_p"
