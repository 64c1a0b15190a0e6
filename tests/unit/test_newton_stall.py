"""The quasi-static step's stalled-Newton exit (StepParams.newton_stall).

Newton on the soft bodies is driven here by a scripted residual sequence
(the residual, tangent, condensation and contact-solve stages replaced by
stubs), so what is tested is the control logic of ``moreau_jean.newton``:
a residual stuck above newton_tol fails the attempt after ``k_stall``
iterations instead of ``newton_max``; a residual that keeps falling, however
slowly it started, is never cut by it; without the setting (the dynamic
integrator) nothing changes.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from deckrun.errors import NumericalFailure
from deckrun.solver import moreau_jean as MJ
from deckrun.solver.quasistatic import NEWTON_STALL


class _Group:
    n = 1

    def __len__(self):
        return 1


def _run(monkeypatch, residual_of_k, newton_stall):
    """newton() on stubs whose relative residual at iteration k is
    residual_of_k(k); returns the stats (or raises)."""
    engine = SimpleNamespace(settings=SimpleNamespace(newton_max=20, newton_tol=1e-4),
                             store=SimpleNamespace(groups=[_Group()]), time=0.0,
                             alert=lambda: 1.0)
    monkeypatch.setattr(MJ, "residuals", lambda engine, ss, k, params, stats: residual_of_k(k))
    monkeypatch.setattr(MJ, "reassemble_tangents", lambda *a: None)
    monkeypatch.setattr(MJ, "condense", lambda *a: None)
    monkeypatch.setattr(MJ, "contact_solve", lambda engine, ss, r, stats, *caps: (r, 0.0))
    ss = SimpleNamespace(h=1e-3)
    stats = SimpleNamespace(redetections=0, newton_iterations=0, step=7, newton_error=0.0)
    params = MJ.StepParams(theta=1.0, newton_stall=newton_stall)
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
