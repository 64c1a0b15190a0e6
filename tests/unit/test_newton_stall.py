"""The quasi-static step's stalled-Newton exit (StepPolicy.newton_stall, a
NewtonStall) and its deferred penetration test (StepPolicy.defer_penetration).

Newton on the soft bodies is driven here by a scripted residual sequence
(the residual, tangent, condensation and contact-solve stages replaced by
stubs), so what is tested is the control logic of ``moreau_jean.newton``:
a residual stuck above newton_tol fails the attempt after ``k_stall``
iterations instead of ``newton_max``; a residual that keeps falling, however
slowly it started, is never cut by it; without the setting (the dynamic
integrator) nothing changes. With the penetration test deferred, Newton
stops only once the last contact solve's answer meets that test.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from deckrun.errors import NumericalFailure
from deckrun.solver import moreau_jean as MJ
from deckrun.solver.integrators.quasistatic import QuasiStaticSettings
from deckrun.solver.step_policies import NewtonStall, StepPolicy

#: the quasi-static style's default stall policy
NEWTON_STALL = NewtonStall(QuasiStaticSettings().newton_stall_after,
                           QuasiStaticSettings().newton_stall_ratio)


class _Group:
    n = 1

    def __len__(self):
        return 1


def _run(monkeypatch, residual_of_k, newton_stall, defer=False, penetration=0.0, groups=1,
         solves=None, tolerances=None, last_iterations=None, inexact=None, mu=0.4,
         quasistatic=False, methods=None):
    """newton() on stubs whose relative residual at iteration k is
    residual_of_k(k); a contact solve without the penetration test leaves
    ``penetration`` (m, against a penetration_tol of 1e-6 m), one with it
    none; ``solves`` (a list) gets each solve's check_penetration,
    ``tolerances`` (a list) its NLGS tolerance; ``last_iterations``: the
    Newton iterations of the previous step (None: none); ``inexact``: the
    StepPolicy's (first_solve_tol, solve_forcing, inexact_after); ``mu``
    the particles' friction (the walls' is 0), ``quasistatic`` the
    StepPolicy's, ``methods`` (a list) gets each solve's method. Returns
    the stats (or raises)."""
    last = None if last_iterations is None else SimpleNamespace(newton_iterations=last_iterations)
    engine = SimpleNamespace(settings=SimpleNamespace(newton_max=20, newton_tol=1e-4, tol=1e-4,
                                                      contact_solve="auto", block_tol=1e-3),
                             store=SimpleNamespace(groups=[_Group()] * groups), time=0.0,
                             frictionless=lambda: mu == 0.0,
                             alert=lambda: 1.0, penetration_tol=lambda: 1e-6, last_stats=last)
    solves = [] if solves is None else solves
    tolerances = [] if tolerances is None else tolerances
    methods = [] if methods is None else methods

    def contact_solve(engine, ss, r, stats, *caps, check_penetration=True, tol=None,
                      method=None):
        solves.append(check_penetration)
        tolerances.append(tol)
        methods.append(method)
        stats.penetration = 0.0 if check_penetration else penetration
        return r, 0.0

    monkeypatch.setattr(MJ, "residuals", lambda engine, ss, k, params, stats: residual_of_k(k))
    monkeypatch.setattr(MJ, "reassemble_tangents", lambda *a: None)
    monkeypatch.setattr(MJ, "condense", lambda *a: None)
    monkeypatch.setattr(MJ, "contact_solve", contact_solve)
    ss = SimpleNamespace(h=1e-3, prob=SimpleNamespace(nc=3))
    stats = SimpleNamespace(redetections=0, newton_iterations=0, step=7, newton_error=0.0,
                            penetration=float("nan"))
    first, forcing, after = (1.0, 0.0, 0) if inexact is None else inexact
    params = StepPolicy(theta=1.0, newton_stall=newton_stall, defer_penetration=defer,
                        first_solve_tol=first, solve_forcing=forcing, inexact_after=after,
                        quasistatic=quasistatic)
    MJ.newton(engine, ss, np.zeros((0, 2)), params, stats)
    return stats


def test_a_stalled_newton_fails_after_k_stall_iterations(monkeypatch):
    plateau = lambda k: 0.0 if k == 0 else 1.8e-4      # stuck at 1.8 x newton_tol
    with pytest.raises(NumericalFailure, match="Newton stalled") as err:
        _run(monkeypatch, plateau, NEWTON_STALL)
    assert "after 8 iterations" in str(err.value)
    # the dynamic integrator's step (no newton_stall) runs to newton_max
    with pytest.raises(NumericalFailure, match="newton_max = 20"):
        _run(monkeypatch, plateau, None)


def test_a_slowly_converging_newton_is_not_cut(monkeypatch):
    # flat for the first iterations, then falling by 0.7 per iteration
    # (0.34 over three): converges at iteration 15, never seen as stalled
    slow = lambda k: 0.0 if k == 0 else 1e-2 * 0.7 ** max(k - 3, 0)
    stats = _run(monkeypatch, slow, NEWTON_STALL)
    assert 8 < stats.newton_iterations < 20
    assert stats.newton_error <= 1e-4


# ------------------------------------------------- the deferred penetration test
converged_at_once = lambda k: 0.0 if k == 0 else 1e-6      # below newton_tol at k = 1


def test_a_deferred_first_solve_that_leaves_a_penetration_needs_a_checked_one(monkeypatch):
    # Newton's residual is met after the first solve, but that solve did not
    # apply the penetration test and left 2 x penetration_tol: one more
    # iteration, with a checked solve, before the step is accepted
    solves = []
    stats = _run(monkeypatch, converged_at_once, NEWTON_STALL, defer=True, penetration=2e-6,
                 solves=solves)
    assert solves == [False, True] and stats.newton_iterations == 2


def test_a_deferred_first_solve_within_the_test_ends_newton(monkeypatch):
    solves = []
    stats = _run(monkeypatch, converged_at_once, NEWTON_STALL, defer=True, penetration=0.5e-6,
                 solves=solves)
    assert solves == [False] and stats.newton_iterations == 1


def test_without_deferral_or_soft_bodies_every_solve_is_checked(monkeypatch):
    for defer, groups in ((False, 1), (True, 0)):
        solves = []
        _run(monkeypatch, converged_at_once, NEWTON_STALL, defer=defer, penetration=2e-6,
             groups=groups, solves=solves)
        assert solves == [True]


def test_solve_tolerance_is_loose_first_then_follows_the_residual_down_to_tol():
    params = StepPolicy(theta=1.0, first_solve_tol=10.0, solve_forcing=0.1)
    assert MJ.solve_tolerance(1e-4, params, 0, 0.0) == pytest.approx(1e-3)
    assert MJ.solve_tolerance(1e-4, params, 1, 0.5) == pytest.approx(1e-3)     # capped
    assert MJ.solve_tolerance(1e-4, params, 2, 3e-3) == pytest.approx(3e-4)
    assert MJ.solve_tolerance(1e-4, params, 3, 2e-4) == pytest.approx(1e-4)    # floored at tol
    exact = StepPolicy(theta=1.0)
    assert [MJ.solve_tolerance(1e-4, exact, k, 0.5) for k in range(3)] == [1e-4] * 3


def test_an_inexact_newton_does_not_end_on_a_loose_solve(monkeypatch):
    """After a step of 5 iterations the first solve is at 10 tol and the
    second at 0.1 x its residual (1e-2, so 1e-3): the residual 5e-5 that
    follows meets newton_tol, but Newton goes on to a solve to tol."""
    residual = {1: 1e-2, 2: 5e-5, 3: 1e-5}
    tolerances = []
    stats = _run(monkeypatch, lambda k: residual.get(k, 0.0), None, tolerances=tolerances,
                 last_iterations=5, inexact=(10.0, 0.1, 3))
    assert tolerances == pytest.approx([1e-3, 1e-3, 1e-4])
    assert stats.newton_iterations == 3


def test_after_an_easy_step_every_solve_is_to_tol(monkeypatch):
    """A step whose predecessor converged in 2 iterations (<= inexact_after)
    solves every contact problem to tol and ends as soon as it may."""
    residual = {1: 1e-2, 2: 5e-5}
    tolerances = []
    stats = _run(monkeypatch, lambda k: residual.get(k, 0.0), None, tolerances=tolerances,
                 last_iterations=2, inexact=(10.0, 0.1, 3))
    assert tolerances == [1e-4, 1e-4]
    assert stats.newton_iterations == 2


@pytest.mark.parametrize("mu, quasistatic, method, tol", [
    (0.0, True, "blocks", 1e-3),      # contact_solve auto: a frictionless quasi-static problem
    (0.4, True, "nlgs", 1e-4),        # friction: NLGS to tol
    (0.0, False, "nlgs", 1e-4),       # a dynamic step: NLGS to tol
])
def test_auto_sweeps_frictionless_quasistatic_problems_by_blocks_to_block_tol(
        monkeypatch, mu, quasistatic, method, tol):
    residual = {1: 1e-2, 2: 1e-5}
    tolerances, methods = [], []
    _run(monkeypatch, lambda k: residual.get(k, 0.0), None, tolerances=tolerances,
         methods=methods, mu=mu, quasistatic=quasistatic)
    assert methods == [method, method]
    assert tolerances == [tol, tol]
