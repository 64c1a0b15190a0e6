"""The semismooth Newton contact solve against the dense reference and NLGS."""

import numpy as np
import pytest

from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.active_set import solve_active_set
from deckrun.solver.contact_solve import solve_contacts
from deckrun.solver.nlgs import solve_reference
from deckrun.testing.contact_problems import random_problem


def law_violation(r, u, mu):
    """Largest violation of Signorini-Coulomb at (r, u) (nc, 2), u with
    the gap anticipation, relative to the largest |r| and |u|."""
    rs = max(np.abs(r).max(), 1e-300)
    us = max(np.abs(u).max(), 1e-300)
    v = [np.max(-r[:, 0]) / rs, np.max(-u[:, 0]) / us,
         np.max(np.abs(r[:, 1]) - mu * r[:, 0]) / rs,
         np.max(np.abs(r[:, 0] * u[:, 0])) / (rs * us)]
    closed = r[:, 0] > 1e-9 * rs
    inside = closed & (np.abs(r[:, 1]) < mu * r[:, 0] * (1 - 1e-9))
    if inside.any():
        v.append(np.max(np.abs(u[inside, 1])) / us)     # sticking: no slip
    sliding = closed & ~inside & (mu > 0)
    if sliding.any():
        v.append(np.max(r[sliding, 1] * u[sliding, 1]) / (rs * us))   # friction opposes slip
    return max(v)


def dense_velocities(H, Gd, uf, prob, r):
    u = (uf + H @ Gd @ H.T @ r.ravel()).reshape(-1, 2)
    u[:, 0] += prob.gap_rate
    return u


@pytest.mark.parametrize("mu", [0.0, 0.1, 0.4, 1.0])
@pytest.mark.parametrize("seed", range(6))
def test_newton_meets_the_contact_laws_exactly_or_says_it_did_not(mu, seed):
    prob, H, Gd, uf = random_problem(np.random.default_rng(seed), mu=mu)
    out = solve_active_set(prob)
    if not out.converged:
        # high friction can make the active sets cycle: that is reported,
        # and solve_contacts then hands the problem to NLGS (tested below)
        assert mu >= 1.0
        return
    u = dense_velocities(H, Gd, uf, prob, out.r)
    assert law_violation(out.r, u, prob.mu) < 1e-10
    assert out.residual < 1e-12
    if mu < 1.0:
        # at mu = 1 a Coulomb problem may have several solutions (seed 5 has
        # two: both meet the laws above); below it these are unique
        W = H @ Gd @ H.T
        ref = solve_reference(W, uf, prob.gap_rate, prob.mu, tol=1e-14)
        assert np.abs(out.r - ref).max() <= 1e-9 * np.abs(ref).max()
    # the status it reports is the one the answer has
    assert np.array_equal(out.status > 0, out.r[:, 0] > 0) or np.all(out.r[out.status == 0] == 0)


def test_newton_from_its_own_answer_stops_at_once():
    prob, *_ = random_problem(np.random.default_rng(3), mu=0.4)
    out = solve_active_set(prob)
    again = solve_active_set(prob, out.r)
    assert again.converged and again.iterations <= 1
    assert np.allclose(again.r, out.r, rtol=0, atol=1e-12 * np.abs(out.r).max())


@pytest.mark.parametrize("method", ["newton", "hybrid"])
@pytest.mark.parametrize("mu", [0.0, 0.4, 1.0])
def test_every_method_solves_the_same_problem(method, mu):
    """newton and hybrid give the dense reference's answer (to NLGS's
    tolerance), also where the Newton solve cycles and hands back to NLGS
    (mu = 1, seed 4)."""
    for seed in (2, 4):
        prob, H, Gd, uf = random_problem(np.random.default_rng(seed), mu=mu)
        W = H @ Gd @ H.T
        ref = solve_reference(W, uf, prob.gap_rate, prob.mu, tol=1e-14)
        out, count = solve_contacts(prob, None, method, newton_after=3, newton_iterations=30,
                                    tol=1e-10, max_sweeps=100000, check_every=1, anderson=0)
        assert out.converged
        assert np.abs(out.r - ref).max() <= 1e-6 * np.abs(ref).max()
        assert count.solves <= 1 and count.fallbacks <= count.solves
        u = dense_velocities(H, Gd, uf, prob, out.r)
        assert law_violation(out.r, u, prob.mu) < 1e-6


def test_a_cycling_newton_solve_hands_back_to_nlgs():
    prob, *_ = random_problem(np.random.default_rng(4), mu=1.0)
    assert not solve_active_set(prob).converged
    out, count = solve_contacts(prob, None, "newton", newton_after=1, newton_iterations=30,
                                tol=1e-10, max_sweeps=100000, check_every=1, anderson=0)
    assert count.fallbacks == 1 and out.converged and out.sweeps > 0


def test_frictionless_newton_has_no_tangential_impulse_and_reports_slip():
    prob, *_ = random_problem(np.random.default_rng(1), mu=0.0)
    out = solve_active_set(prob)
    assert out.converged
    assert np.all(out.r[:, 1] == 0.0)
    assert set(np.unique(out.status)) <= {NK.OPEN, NK.SLIP}
