"""Policies a step attempt composes: what to do when Newton stalls, when a
body's K_eff is (nearly) singular, when an NLGS solve runs long, when a
kept factorisation may serve again.

Each policy is a small frozen object built by an integrator from its
settings (:mod:`deckrun.solver.integrators`); the step mechanics
(:mod:`deckrun.solver.moreau_jean`) call its methods and never read an
integrator's settings or a module constant. ``None`` in a
:class:`StepPolicy` field switches that policy off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NewtonStall:
    """Fail an attempt at once when Newton's residual stalls: from iteration
    ``after`` on, a residual not below ``ratio`` x its value three
    iterations earlier (newton_max would only give up after all its
    iterations)."""

    after: int
    ratio: float

    def stalled(self, history: list[float], k: int) -> bool:
        """Whether iteration k's residual (``history[k]``) has stalled."""
        return k >= self.after and history[k] > self.ratio * history[k - 3]


@dataclass(frozen=True)
class PenetrationGrace:
    """Keep an NLGS solve that reached its sweep cap with its norm met and
    its deepest end-of-step penetration within ``factor`` x penetration_tol
    (the next step's Signorini condition pushes that overlap out)."""

    factor: float

    def keeps(self, error: float, penetration: float, tol: float,
              penetration_tol: float | None) -> bool:
        """error: the solve's norm; penetration (m; NaN when the norm never
        met tol); tol: the norm's tolerance; penetration_tol (m; None: no
        penetration test, so nothing to grace)."""
        if penetration_tol is None or not error <= tol:
            return False
        return bool(penetration <= self.factor * penetration_tol)


@dataclass(frozen=True)
class InertiaRaise:
    """A body whose K_eff is indefinite, or nearly singular (max_i G_ii m_i
    above ``near_singular``, m_i its lumped nodal mass), gets ``factor`` x
    its inertia for the step, up to ``max_raises`` times, instead of
    failing the step (the raised part acts as a viscous term without
    velocity memory, :func:`deckrun.solver.moreau_jean.residuals`)."""

    factor: float
    max_raises: int
    near_singular: float

    def nearly_singular(self, grp, G, which, scale, info) -> np.ndarray:
        """(len(which),) bool: members whose factorisation succeeded (info <
        0) with max_i G_ii m_i > near_singular; G (len(which), 2nb, 2nb)
        boundary compliances in the boundary-last order, scale (B,) the
        members' inertia factors."""
        m_b = grp.mass[which][:, grp.boundary] * scale[which, None]
        d = np.diagonal(G, axis1=1, axis2=2).reshape(len(which), grp.nb, 2)
        ratio = (d * m_b[..., None]).max(axis=(1, 2))
        return (info < 0) & (ratio > self.near_singular)


@dataclass(frozen=True)
class FactorReuse:
    """Keep a body's K_eff factorisation of an earlier step for a step's
    first Newton iteration while it is close to the new K_eff
    (:func:`deckrun.solver.factor_reuse.stale`): its diagonal changed by at
    most ``tolerance`` (relative 2-norm), its stiffness along the rigid
    rotation by at most ``rotation_tol``; a body that a kept factorisation
    did not converge is factorised afresh for ``backoff`` steps."""

    tolerance: float
    rotation_tol: float
    backoff: int


@dataclass(frozen=True)
class SweepCap:
    """The NLGS sweep cap of a quasi-static attempt, from the typical
    sweeps per solve of the recent accepted steps (that running value is
    the state of the integrator that uses the cap, kept in restarts).

    factor: the cap is factor x the typical sweeps per solve, at least
    ``minimum``, ``growth`` x larger with every retry of the step, never
    above the settings' max_sweeps; memory: the weight of the last step in
    the running typical value.
    """

    factor: float
    minimum: int
    growth: float
    memory: float

    def cap(self, typical: float | None, max_sweeps: int, retries: int = 0) -> int:
        """Sweeps per solve beyond which the attempt is cut (``typical``
        None: no step accepted yet, the settings' max_sweeps)."""
        if typical is None:
            return max_sweeps
        cap = max(self.minimum, self.factor * typical) * self.growth ** retries
        return int(min(max_sweeps, cap))

    def fold(self, typical: float | None, stats) -> float:
        """The typical sweeps per solve after an accepted step's ``stats``."""
        per_solve = stats.sweeps / max(stats.newton_iterations + stats.redetections, 1)
        return per_solve if typical is None else (1 - self.memory) * typical + self.memory * per_solve


@dataclass(frozen=True)
class StepPolicy:
    """What distinguishes one integrator's step attempt from another's.

    theta: the scheme's theta; follower_trigger: the relative rotational
    inertia loss beyond which a body's rotation is stabilised
    (:class:`~deckrun.solver.rotation_stabilisation.FollowerRotation`);
    follower_margin: the margin that correction leaves the rotation (None:
    ``solver rotation_margin``; or per soft group a (B,) array, the
    quasi-static integrator's damped particles);
    max_sweeps: the NLGS cap per solve (None: the settings' max_sweeps);
    defer_penetration: the first Newton iteration's NLGS solve stops on its
    norm alone, and Newton converges only once a solve meets the
    penetration test too; first_solve_tol, solve_forcing: the NLGS
    tolerances of an inexact Newton
    (:func:`deckrun.solver.moreau_jean.solve_tolerance`; 1 and 0: every
    solve to tol), used in a step whose predecessor needed more than
    inexact_after Newton iterations; quasistatic: the step is a
    quasi-static load increment (``contact_solve auto`` then sweeps a
    frictionless problem by blocks:
    :func:`~deckrun.solver.contact_solve.resolve_method`); start_at_rest:
    Newton starts at q_n (v^0 = -(1 - theta)/theta v_n) rather than with the
    last step's velocity carried on (q^0 = q_n + h v_n). The other
    fields are the policies above (None: off).
    """

    theta: float
    follower_trigger: float = -0.5
    follower_margin: list | None = None
    inertia: InertiaRaise | None = None
    max_sweeps: int | None = None
    newton_stall: NewtonStall | None = None
    penetration_grace: PenetrationGrace | None = None
    factor_reuse: FactorReuse | None = None
    defer_penetration: bool = False
    first_solve_tol: float = 1.0
    solve_forcing: float = 0.0
    inexact_after: int = 0
    quasistatic: bool = False
    start_at_rest: bool = False

    def margin_of(self, group: int, default: float):
        """The load-stiffness correction's margin for soft group ``group``:
        ``default`` (the settings' rotation_margin) without a
        ``follower_margin``, else that group's (B,) array."""
        return default if self.follower_margin is None else self.follower_margin[group]
