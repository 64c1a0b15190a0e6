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
         solves=None):
    """newton() on stubs whose relative residual at iteration k is
    residual_of_k(k); a contact solve without the penetration test leaves
    ``penetration`` (m, against a penetration_tol of 1e-6 m), one with it
    none; ``solves`` (a list) gets each solve's check_penetration. Returns
    the stats (or raises)."""
    engine = SimpleNamespace(settings=SimpleNamespace(newton_max=20, newton_tol=1e-4),
                             store=SimpleNamespace(groups=[_Group()] * groups), time=0.0,
                             alert=lambda: 1.0, penetration_tol=lambda: 1e-6)
    solves = [] if solves is None else solves

    def contact_solve(engine, ss, r, stats, *caps, check_penetration=True):
        solves.append(check_penetration)
        stats.penetration = 0.0 if check_penetration else penetration
        return r, 0.0

    monkeypatch.setattr(MJ, "residuals", lambda engine, ss, k, params, stats: residual_of_k(k))
    monkeypatch.setattr(MJ, "reassemble_tangents", lambda *a: None)
    monkeypatch.setattr(MJ, "condense", lambda *a: None)
    monkeypatch.setattr(MJ, "contact_solve", contact_solve)
    ss = SimpleNamespace(h=1e-3, prob=SimpleNamespace(nc=3))
    stats = SimpleNamespace(redetections=0, newton_iterations=0, step=7, newton_error=0.0,
                            penetration=float("nan"))
    params = StepPolicy(theta=1.0, newton_stall=newton_stall, defer_penetration=defer)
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
