"""Bulk modulus of a series and the compaction model (REFERENCE.md §A)."""

import numpy as np
import pytest

from deckrun.analysis import (bulk_modulus, bulk_modulus_model, fit_coordination,
                              fit_phi_max, pressure_model, pressure_small_deformation,
                              shape_factor)


def test_shape_factor():
    assert shape_factor(5) == pytest.approx(2.377641, abs=1e-6)
    assert shape_factor(0) == pytest.approx(np.pi)
    assert shape_factor(400) == pytest.approx(np.pi, rel=1e-4)


@pytest.mark.parametrize("order", [1, 2])
def test_bulk_modulus_of_log_series_is_constant(order):
    # P = a ln(phi): K = phi dP/dphi = phi * a / phi = a
    a = 0.37
    phi = np.sort(np.random.default_rng(5).uniform(0.8, 0.97, 60))
    phi_u, p_u, k = bulk_modulus(phi, a * np.log(phi), order=order)
    np.testing.assert_allclose(k, a, rtol=1e-9)
    assert phi_u.size == 60


def test_bulk_modulus_merges_stalled_samples_and_sorts():
    phi = np.array([0.9, 0.8, 0.8, 0.85, 0.95, 0.87, 0.92])
    p = 2.0 * np.log(phi)
    phi_u, p_u, k = bulk_modulus(phi, p, window=5)
    np.testing.assert_array_equal(phi_u, np.unique(phi))
    np.testing.assert_allclose(k, 2.0, rtol=1e-9)


def test_bulk_modulus_of_power_law():
    # P = phi^3: K = 3 phi^3; the local quadratic in ln(phi) errs by O(h^2) = 6e-5 here
    phi = np.linspace(0.8, 0.95, 80)
    _, _, k = bulk_modulus(phi, phi ** 3)
    np.testing.assert_allclose(k[3:-3], 3 * phi[3:-3] ** 3, rtol=1e-4)
    np.testing.assert_allclose(k, 3 * phi ** 3, rtol=5e-4)      # one-sided at the ends


def test_bulk_modulus_robust_to_noise():
    rng = np.random.default_rng(11)
    phi = np.linspace(0.8, 0.95, 200)
    p = 0.5 * np.log(phi) + rng.normal(0, 1e-5, phi.size)
    _, _, k = bulk_modulus(phi, p, window=31, order=1)
    assert np.median(np.abs(k - 0.5)) < 0.02


def test_small_deformation_pressure_vanishes_at_jamming():
    assert pressure_small_deformation(0.83, 0.83, 5) == 0.0
    phi = 0.9
    assert pressure_small_deformation(phi, 0.83, 5) == pytest.approx(
        phi * np.log(phi / 0.83) / 2.377641, rel=1e-6)


def test_model_pressure_and_limits():
    phi0, phimax = 0.83, 0.98
    assert pressure_model(phi0, phi0, phimax, 5) == pytest.approx(0.0, abs=1e-15)
    phi = np.linspace(phi0, 0.975, 50)
    p = pressure_model(phi, phi0, phimax, 5)
    assert np.all(np.diff(p) > 0)                 # Z grows with phi: P increases
    # small-strain limit: slope at phi_0 is Z_0 A / c * phi_0 / (phi_max - phi_0) = Z_0/(4c)
    h = 1e-7
    slope = pressure_model(phi0 + h, phi0, phimax, 5, xi=0.0) / h
    assert slope == pytest.approx(4.0 / (4 * shape_factor(5)), rel=1e-5)
    k = bulk_modulus_model(phi, phi0, phimax, 5)
    assert np.all(np.diff(k) > 0)


def _exact_k(phi, *args):
    h = 1e-7
    return phi * (pressure_model(phi + h, *args) - pressure_model(phi - h, *args)) / (2 * h)


def test_numerical_k_of_model_pressure_matches_its_derivative():
    args = (0.83, 0.98, 5)
    phi = np.linspace(0.85, 0.97, 300)
    _, _, k_num = bulk_modulus(phi, pressure_model(phi, *args))
    # the local quadratic errs by O(h^2 P'''/P'), largest near phi_max: 0.3 % at 0.97
    np.testing.assert_allclose(k_num[3:-3], _exact_k(phi, *args)[3:-3], rtol=4e-3)


def test_model_bulk_modulus_is_the_leading_term_at_phi_max():
    # Kglobal keeps only the divergent term of phi dP/dphi: 7-15 % low in the
    # middle of the range, exact as phi -> phi_max
    args = (0.83, 0.98, 5)
    ratio = lambda phi: bulk_modulus_model(phi, *args) / _exact_k(phi, *args)
    assert 0.8 < ratio(0.9) < 0.95
    assert ratio(0.98 - 1e-5) == pytest.approx(1.0, abs=2e-3)


def test_fit_recovers_phi_max():
    phi0, phimax = 0.83, 0.9712
    phi = np.linspace(phi0, 0.965, 40)
    data = pressure_model(phi, phi0, phimax, 5, z_jam=3.8, xi=5.1)
    fit = fit_phi_max(phi, data, phi0, 5, z_jam=3.8, xi=5.1)
    assert fit.phi_max == pytest.approx(phimax, abs=1e-7)
    assert fit.rms < 1e-9


def test_fit_recovers_phi_max_with_noise_for_disks():
    rng = np.random.default_rng(4)
    phi0, phimax = 0.84, 0.955
    phi = np.linspace(phi0, 0.95, 60)
    data = pressure_model(phi, phi0, phimax, 0) * (1 + rng.normal(0, 0.01, phi.size))
    assert fit_phi_max(phi, data, phi0, 0).phi_max == pytest.approx(phimax, abs=2e-3)


def test_fit_coordination():
    phi0 = 0.82
    phi = np.linspace(phi0, 0.98, 30)
    z = 3.9 + 5.1 * (phi - phi0) ** 0.5
    fit = fit_coordination(phi, z, phi0, z_jam=3.9)
    assert fit.xi == pytest.approx(5.1) and fit.exponent == 0.5
    fit = fit_coordination(phi, z, phi0)
    assert (fit.xi, fit.z_jam) == (pytest.approx(5.1), pytest.approx(3.9))
    free = fit_coordination(phi, 3.9 + 5.1 * (phi - phi0) ** 0.6, phi0, z_jam=3.9,
                            exponent=None)
    assert (free.xi, free.exponent) == (pytest.approx(5.1, rel=1e-5), pytest.approx(0.6, rel=1e-5))
