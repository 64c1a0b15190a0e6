"""Moreau–Jean theta step without contacts (REFERENCE.md §D): energy ratio
per step on a linear mode, (1 + (1-theta)^2 w^2 h^2) / (1 + theta^2 w^2 h^2),
momentum conservation of a free neo-Hookean body, quadratic Newton."""

import numpy as np
import pytest
from scipy.linalg import eigh

from deckrun.fem import Material, internal_force_and_tangent, lumped_mass, consistent_mass
from deckrun.testing.theta_step import theta_step
from deckrun.testing.meshes import unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("theta,expected", [(0.5, 1.0), (0.55, 0.9232), (1.0, 0.5)])
def test_energy_ratio_on_a_mode(form, et, theta, expected):
    mat = Material("linear", 1.0, 0.3, 2.0)
    m = unit_square(2, element_type=et, perturb=0.2, seed=3)
    X, el = m.nodes, m.elements
    n = X.shape[0]
    fixed = np.concatenate([2 * m.sides["bottom"], 2 * m.sides["bottom"] + 1])
    free = np.setdiff1d(np.arange(2 * n), fixed)
    M = consistent_mass(form, X, el, mat.density) if form.startswith("T6") else np.diag(
        np.repeat(lumped_mass(form, X, el, mat.density), 2))
    _, K = internal_force_and_tangent(form, mat, X, el, np.zeros((1, n, 2)))
    w2, modes = eigh(K[0][np.ix_(free, free)], M[np.ix_(free, free)])
    w = np.sqrt(w2[1])
    q0 = np.zeros(2 * n)
    q0[free] = 1e-2 * modes[:, 1]
    h = 1.0 / w                                        # w h = 1
    res = theta_step(form, mat, X, el, M, q0.reshape(n, 2), np.zeros((n, 2)), h, theta,
                     fixed_dofs=fixed)
    q1, v1 = res.q.ravel(), res.v.ravel()
    E0 = 0.5 * q0 @ K[0] @ q0
    E1 = 0.5 * q1 @ K[0] @ q1 + 0.5 * v1 @ M @ v1
    exact = (1 + (1 - theta) ** 2) / (1 + theta ** 2)
    assert abs(E1 / E0 - exact) < 1e-9               # linear problem: Newton tolerance
    assert abs(exact - expected) < 5e-5               # §D values (4 digits)
    assert res.iterations <= 2                        # linear: one Newton step


@pytest.mark.parametrize("form,et", FORMS)
def test_free_body_momentum_and_quadratic_newton(form, et):
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    m = unit_square(3, element_type=et, perturb=0.2, seed=5)
    X, el = m.nodes, m.elements
    n = X.shape[0]
    mass = lumped_mass(form, X, el, mat.density)
    rng = np.random.default_rng(1)
    v = 0.3 * rng.standard_normal((n, 2)) + (0.5, -0.2)
    q = np.zeros((n, 2))
    P0 = (mass[:, None] * v).sum(axis=0)
    iters = []
    for step in range(5):
        res = theta_step(form, mat, X, el, mass, q, v, h=0.05, theta=0.5, step=step)
        q, v = res.q, res.v
        iters.append(res.iterations)
    # internal forces sum to zero and the lumped mass is diagonal: linear
    # momentum is conserved to the Newton tolerance (angular momentum is
    # not exactly: the theta scheme is a trapezoidal, not a midpoint, rule)
    assert np.abs((mass[:, None] * v).sum(axis=0) - P0).max() < 1e-10
    assert max(iters) <= 8 and np.all(np.isfinite(q))


def test_follower_pressure_dynamic_step_converges_fast():
    """A ring-like loading (pressure on the whole boundary of a square):
    the load stiffness in K_eff keeps Newton quadratic at a large step."""
    mat = Material("neohookean", 1.0, 0.45, 1.0)
    m = unit_square(3, perturb=0.2, seed=2)
    X, el = m.nodes, m.elements
    n = X.shape[0]
    loop = np.append(m.sides["boundary"], m.sides["boundary"][0])
    mass = lumped_mass("T3-ANP", X, el, 1.0)
    res = theta_step("T3-ANP", mat, X, el, mass, np.zeros((n, 2)), np.zeros((n, 2)),
                     h=0.5, theta=1.0, pressure=[(loop, 0.2)])
    assert res.iterations <= 7
    # a closed-loop pressure has no resultant: the centre of mass stays put
    assert np.abs((mass[:, None] * res.v).sum(axis=0)).max() < 1e-12
