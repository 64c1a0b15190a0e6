"""The contact solve of a step: NLGS, the semismooth Newton, or both.

``solver ... contact_solve`` chooses:

* ``auto`` (the default): ``blocks`` for a frictionless problem of a
  quasi-static step, ``nlgs`` for every other (:func:`resolve_method`);
* ``nlgs``: nonlinear Gauss-Seidel (:func:`deckrun.solver.nlgs.solve_nlgs`)
  to ``tol``, as LMGC90;
* ``newton``: the semismooth Newton of :mod:`deckrun.solver.active_set`
  (exact to round-off when it converges); NLGS from the same warm start
  when it does not (its active sets cycle, or a matrix is singular);
* ``hybrid``: NLGS for at most ``newton_after`` sweeps; a solve not
  converged by then is finished by the Newton solve from NLGS's answer, or,
  if that does not converge, by NLGS for the rest of its cap;
* ``blocks``: a frictionless problem by Gauss-Seidel over blocks, one per
  pair of bodies, each block solved exactly
  (:mod:`deckrun.solver.block_nlgs_kernels`), the sweeps Anderson-mixed
  when ``anderson`` > 0, to ``block_tol``; a problem with friction by NLGS.

Every choice returns an :class:`~deckrun.solver.nlgs.NLGSResult`; a
Newton answer reports the NLGS sweeps that preceded it, its Alart-Curnier
residual as ``error`` and its deepest end-of-step penetration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.solver import nlgs_kernels as K
from deckrun.solver.active_set import solve_active_set
from deckrun.solver.nlgs import ContactProblem, NLGSResult, solve_nlgs

METHODS = ("nlgs", "newton", "hybrid", "blocks")


def resolve_method(setting: str, *, soft: bool, frictionless: bool, quasistatic: bool) -> str:
    """The method of one contact solve (one of :data:`METHODS`) for the
    ``contact_solve`` setting: ``nlgs`` for a step without soft bodies (a
    hyperstatic rigid packing's W is singular, which the Newton solve
    cannot take); ``auto`` is ``blocks`` for a frictionless problem of a
    quasi-static step -- where the two nodal contacts of a face-to-face
    contact are nearly redundant and a point sweep splits their load
    slowly -- and ``nlgs`` otherwise; any other value is itself."""
    if not soft:
        return "nlgs"
    if setting == "auto":
        return "blocks" if frictionless and quasistatic else "nlgs"
    return setting


def block_sweeps(method: str, frictionless: bool) -> bool:
    """A solve by ``method`` runs the block sweeps (``blocks`` on a
    frictionless problem; a frictional one is swept point by point): it
    stops at ``block_tol`` instead of ``tol``, and the quasi-static sweep
    cap is at least ``block_sweep_cap_min``."""
    return method == "blocks" and frictionless


@dataclass
class NewtonCount:
    """What the Newton solves of one contact solve did: solves (0 or 1),
    converged (0 or 1), iterations (linear solves), fallbacks (Newton solves
    that handed back to NLGS)."""

    solves: int = 0
    converged: int = 0
    iterations: int = 0
    fallbacks: int = 0


def solve_contacts(prob: ContactProblem, r0, method: str, newton_after: int,
                   newton_iterations: int, **nlgs) -> tuple[NLGSResult, NewtonCount]:
    """Solve ``prob`` from the warm start ``r0`` (nc, 2) by ``method``
    (see the module docstring); ``nlgs`` are the keywords of
    :func:`~deckrun.solver.nlgs.solve_nlgs` (its ``max_sweeps`` the cap of
    the whole solve). Returns (result, what the Newton solves did)."""
    count = NewtonCount()
    if method in ("nlgs", "blocks") or prob.nc == 0:
        return solve_nlgs(prob, r0, blocks=method == "blocks", **nlgs), count
    if method not in METHODS:
        raise ValueError(f"contact_solve {method!r} must be one of {', '.join(METHODS)}")
    cap = int(nlgs.get("max_sweeps", 1000))
    first = None
    start = r0
    if method == "hybrid":
        first = solve_nlgs(prob, r0, **dict(nlgs, max_sweeps=min(newton_after, cap)))
        if first.converged:
            return first, count
        start = first.r
    newton = solve_active_set(prob, start, max_iterations=newton_iterations)
    count.solves = 1
    count.iterations = newton.iterations
    done = 0 if first is None else first.sweeps
    if newton.converged:
        count.converged = 1
        pen = penetration(prob, newton.vc)
        return NLGSResult(newton.r, newton.status, newton.vc, done, newton.residual, True, 0,
                          pen), count
    count.fallbacks = 1
    rest = solve_nlgs(prob, start, **dict(nlgs, max_sweeps=max(cap - done, 1)))
    rest.sweeps += done
    if first is not None:
        rest.tangential_updates += first.tangential_updates
    return rest, count


def penetration(prob: ContactProblem, vc) -> float:
    """Deepest end-of-step penetration (m; negative: none) at the
    contact-space velocities vc, or nan when theta h is unknown."""
    if not prob.theta_h:
        return float("nan")
    rate = K.deepest_penetration_rate(prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt,
                                      prob.gap_rate, prob.dof_off, vc)
    return float(rate) * float(prob.theta_h) if np.isfinite(rate) else float("nan")
