"""Quasi-static stepping: backward Euler whose step is a load increment.

For loading slow enough that inertia plays no role (the paper's I0 = 1e-4),
resolving elastic waves is wasted work. This integrator takes the
Moreau-Jean step with theta = 1 (backward Euler) at steps set by the
loading -- the caller asks for the step that moves the walls by one strain
increment (``run.scene``: ``h = strain_step L / (2 v_wall)``), hundreds
of elastic transit times -- and keeps the inertia as a regularisation:
``K_eff = M + h^2 K_t`` with ``M / h^2`` about 1e-5 of the stiffness, which
keeps rattlers and caged particles (no stiffness in their rigid modes)
regular without affecting loaded ones. Over such steps backward Euler is
an over-damped relaxation: a packing that loses static equilibrium moves
to its next equilibrium within a few steps (its rearrangement is counted
in steps, not resolved in time).

What makes the large step hold is the load-stiffness correction of
:mod:`deckrun.solver.rotation_stabilisation`, applied here to every body
whose rotational stiffness is negative (``TRIGGER``): K_eff stays
positive definite at load-increment steps and Newton quadratic. A body
that its dead loads leave free to sway, beyond |sigma| ~ G, is negative
along that shear too: its inertia is raised for the step
(``StepParams.raise_inertia``, :func:`deckrun.solver.moreau_jean.factor_keff`)
rather than the step cut for every body; so is one whose K_eff is still
definite but nearly singular (``moreau_jean.near_singular``: its contacts
stalled NLGS at N = 500 beyond P/E 0.2). The raised part has no memory of
the last step's velocity (a viscous regulariser, ``(s - 1) M v / h``): as
a mass it carried the unstable sway from step to step, and from P/E ~ 0.2
on (N = 100 pentagons, mu = 0.4) node speeds of 40-5000 x the wall speed
held the step at 2-10 % of the load increment by the alert bound; without
the memory the same stretch runs at the full increment but for a few
rearrangements (P/E 0.2 -> 0.29 in 145 steps).

A loaded body's K_eff changes little from one load increment to the
next, so a step's first Newton iteration keeps the factorisation of an
earlier step for every body whose K_eff diagonal changed by at most
``tangent_reuse`` of the settings (:mod:`deckrun.solver.factor_reuse`;
restarts rebuild the kept factorisations bit for bit).

Step control (``advance``): the step starts at the one asked for, is cut
by 2 on a failure (Newton -- failed as soon as its residual stalls,
``NEWTON_STALL``, not after ``newton_max`` iterations --, a factorisation, an NLGS solve reaching
``sweep_cap`` sweeps -- failed at once, not after the remaining Newton
iterations --, an overlap) down to ``h_min``; it grows by sqrt 2 after a
step that was easy (at most ``EASY_NEWTON`` Newton iterations and a final
NLGS solve under a quarter of ``max_sweeps``), shrinks by sqrt 2 after a hard one (more than half of
``newton_max``), stays below the size that last failed (by sqrt 2) for
``CUT_HOLD_STEPS`` accepted steps after a cut, and is kept below the step at which the fastest node would
travel ``ALERT_FRACTION`` of the alert distance -- never above the step
asked for. ``theta`` and ``adaptive`` of the settings are not used.

The node speed of that bound is the mean of each node's velocity at the
step's start and end, not the end velocity alone: a contact node in a
period-2 chatter (its velocity flipping sign every step) must not hold
the step; a node that travels -- what could close a contact beyond the
alert distance -- keeps its speed, and the in-step re-detection
(:mod:`deckrun.solver.moreau_jean`) still catches one that does. Such a
chatter held the study decks' frictionless pentagons at 3-6 % of the load
increment (session 17); its main cause was a bug since fixed -- the
contact law used the settings' theta (0.5 in those decks) while the step
moves with theta = 1, so a gap g closed to -g and a penetration was
pushed out as far (``Engine._build_problem`` now takes the step's theta).
What is left of it is the frozen contact frame at a few corner-corner
contacts, whose normal jumps between a corner's two faces.
"""

from __future__ import annotations

import math

import numpy as np

from deckrun.errors import NumericalFailure
from deckrun.solver.integrator import register
from deckrun.solver.moreau_jean import MoreauJean, StepParams, attempt_step, try_step

#: correct a body's rotation once it would lose 0.1 % of its inertia (any
#: compressed body at these steps; round-off of an unloaded one stays out)
TRIGGER = -1e-3
#: Newton iterations of a step that lets the next one grow. Measured (session
#: 18, 40 steps from the N = 100 study's checkpoints, strain per wall second
#: 6 against 4): frictionless pentagons at P/E 0.12 4.0x (they take 5-6
#: iterations at any step, and with 4 a step once cut never grew back:
#: held at 18 % of the increment), frictionless disks at P/E 0.15 1.0x,
#: pentagons mu 0.1 and 0.4 identical (<= 4 iterations). Session 16's
#: opposite result at mu 0.1 was measured with the contact-law bug
EASY_NEWTON = 6
#: a Newton attempt whose residual, from this iteration on, has not halved
#: over the last three iterations is failed at once (cut) instead of after
#: newton_max (20) iterations. Measured (session 18, N = 100 pentagons,
#: mu 0.4, from one jammed state to P/E 0.3, two runs side by side): 18-28
#: attempts failed on newton_max near P/E 0.003, each after 20 iterations
#: with the residual stuck at 1.5-2x newton_tol; with the exit the cut
#: attempts cost 23 s instead of 80 s, the answer unchanged (phi 0.9741,
#: Z 5.21, Gamma 0.830)
NEWTON_STALL = (8, 0.5)
#: the fastest body may travel at most this fraction of the alert distance per step
ALERT_FRACTION = 0.5
#: an NLGS solve that needs SWEEP_CAP_FACTOR x the typical sweeps per solve
#: of the recent steps (at least SWEEP_CAP_MIN; at most the settings'
#: max_sweeps) is not ground through: the step is cut. Measured at N = 100
#: pentagons, P/E 0.2: solves take 20-100 sweeps; a step too large for a
#: rearrangement ran into max_sweeps = 10^4 and cost 48 s before the cut
SWEEP_CAP_FACTOR = 10.0
SWEEP_CAP_MIN = 500
#: the cap grows by this factor with each retry of a step (measured: a
#: fixed cap of 10x failed one N = 100 step at P/E 0.21 down to h_min, the
#: contact state needing ~1200-2000 sweeps at every step size)
SWEEP_CAP_GROWTH = 4.0
#: an NLGS solve that reaches its cap with the norm met and no contact
#: ending the step deeper than PENETRATION_GRACE x penetration_tol is kept
#: rather than the step cut (the next step's Signorini condition starts from
#: that small overlap and pushes it out). Measured (session 20, N = 500
#: pentagons, mu 0.4, P/E 0.2, Anderson NLGS): the cuts took 2/3 of the wall
#: time, a third of them such solves (norm met, 5-12 loaded contacts 1.2e-6
#: to 1.1e-5 m inside against 1e-6 m); over 240 s from one checkpoint 2
#: solves kept, 58 -> 76 steps (plain NLGS: none kept, no gain)
PENETRATION_GRACE = 3.0
#: weight of the last step in the running typical sweeps per solve
SWEEP_MEMORY = 0.2
#: after a cut, the step stays below the size that failed (by sqrt 2) for
#: this many accepted steps. Measured (session 24, N = 500 pentagons, mu 0.4,
#: beyond P/E 0.28): without it the step grew back into the failing size
#: every other step -- 0.000451 s failed, 0.000225 s and 0.000318 s passed,
#: 0.000451 s failed again -- 14 of the run's 27 cuts
CUT_HOLD_STEPS = 10


@register("quasistatic")
class QuasiStatic(MoreauJean):
    """Backward Euler at load-increment steps (see module docstring).

    time_scale : s >= 1; each step of physical length h is solved over the
        pseudo-time h / s, with every velocity (bodies, walls) s times the
        physical one. For the residual this is the same as scaling every
        mass by s^2: the loading runs at an effective inertial number s
        times the physical one (``run.scene`` picks s so that it is
        ``qs_inertial``, 1e-3 by default), where the compaction is measured
        rate independent and the regularisation M / h^2 keeps Newton and
        NLGS fast. Forces, displacements, time and the walls' speed stay
        physical; only the (negligible) inertial forces are scaled.
    """

    time_scale: float = 1.0

    def params(self, engine, retries=0) -> StepParams:
        return StepParams(theta=1.0, follower_trigger=TRIGGER, raise_inertia=True,
                          max_sweeps=self.sweep_cap(engine, retries), newton_stall=NEWTON_STALL,
                          penetration_grace=PENETRATION_GRACE,
                          tangent_reuse=engine.settings.tangent_reuse, defer_penetration=True)

    @staticmethod
    def sweep_cap(engine, retries=0):
        """Sweeps per NLGS solve beyond which this attempt is cut (see
        SWEEP_CAP_FACTOR), SWEEP_CAP_GROWTH x larger with every retry of the
        step: a contact state that needs many sweeps at any step reaches
        max_sweeps after a few cheap cuts instead of failing down to h_min."""
        s = engine.settings
        if engine.sweeps_typical is None:
            return s.max_sweeps
        cap = max(SWEEP_CAP_MIN, SWEEP_CAP_FACTOR * engine.sweeps_typical) * SWEEP_CAP_GROWTH ** retries
        return int(min(s.max_sweeps, cap))

    @staticmethod
    def record_sweeps(engine, st):
        """Fold an accepted step's sweeps per solve into engine.sweeps_typical."""
        per_solve = st.sweeps / max(st.newton_iterations + st.redetections, 1)
        typ = engine.sweeps_typical
        engine.sweeps_typical = per_solve if typ is None else \
            (1 - SWEEP_MEMORY) * typ + SWEEP_MEMORY * per_solve

    def advance(self, engine, h):
        s = engine.settings
        h_max = float(h)
        h_try = h_max if engine.h_current is None else min(engine.h_current, h_max)
        h_min = s.h_min if s.h_min is not None else h_max * 1e-4
        retries = 0
        start = step_velocities(engine.store)
        def attempt(engine, h, retries, params):
            return scaled_attempt(engine, h, retries, params, self.time_scale)

        while True:
            params = self.params(engine, retries)
            try:
                st = try_step(engine, h_try, retries, params, attempt)
            except NumericalFailure as err:
                if h_try / 2.0 < h_min:
                    raise NumericalFailure(
                        f"{err} -- and the quasi-static step reached h_min = {h_min:.3g} s; "
                        "lower the strain step, loosen tol / raise max_sweeps") from err
                engine.h_failed = h_try
                engine.steps_since_cut = 0
                h_try /= 2.0
                retries += 1
                continue
            engine.steps_since_cut += 1
            engine.h_current = self._next_step(engine, st, h_try, h_max, start)
            self.record_sweeps(engine, st)
            return st

    def _next_step(self, engine, st, h, h_max, start=None):
        s = engine.settings
        if st.newton_iterations <= EASY_NEWTON and st.sweeps_last < s.max_sweeps / 4:
            h_next = h * math.sqrt(2.0)
        elif st.newton_iterations > s.newton_max / 2:
            h_next = h / math.sqrt(2.0)
        else:
            h_next = h
        if engine.h_failed is not None:
            if engine.steps_since_cut <= CUT_HOLD_STEPS:
                h_next = min(h_next, engine.h_failed / math.sqrt(2.0))
            else:
                engine.h_failed = None
        speed = fastest_speed(engine.store, start)
        if speed > 0:
            h_next = min(h_next, ALERT_FRACTION * engine.alert() / speed)
        return min(h_next, h_max)


def step_velocities(store):
    """Copies of every body's velocities: a list of (B, n, 2) arrays (one per
    soft group) and the rigid bodies' (nr, 3) (vx, vy, omega); the ``start``
    of :func:`fastest_speed`."""
    return [grp.v.copy() for grp in store.groups], store.rigid.velocity.copy()


def fastest_speed(store, start=None):
    """Largest node (soft) or rim (rigid) speed of any body, m/s.

    start : optional, :func:`step_velocities` at the start of the step just
        taken; the speed is then that of each node's mean velocity over the
        step, ``(v_start + v_end) / 2`` (a velocity that flips sign every
        step -- contact chatter, see the module docstring -- cancels; a
        body that travels keeps its speed). A group or rigid set whose size
        changed since, or is new (a body softened), uses its end velocity.
    """
    groups, rigid = start if start is not None else ([], None)
    groups = list(groups) + [None] * (len(store.groups) - len(groups))   # a group added since
    v = 0.0
    for grp, v_start in zip(store.groups, groups):
        if len(grp):
            vel = grp.v if v_start is None or v_start.shape != grp.v.shape else 0.5 * (grp.v + v_start)
            v = max(v, float(np.sqrt((vel ** 2).sum(-1)).max()))
    r = store.rigid
    if len(r):
        vel = r.velocity if rigid is None or rigid.shape != r.velocity.shape \
            else 0.5 * (r.velocity + rigid)
        v = max(v, float((np.hypot(vel[:, 0], vel[:, 1]) + np.abs(vel[:, 2]) * r.radius).max()))
    return v


def scaled_attempt(engine, h, retries, params, scale):
    """:func:`attempt_step` over the pseudo-time h / scale with velocities
    scaled by ``scale`` (see :class:`QuasiStatic`); the state comes back in
    physical time and velocities, ``stats.h`` is the physical step."""
    if scale == 1.0:
        return attempt_step(engine, h, retries, params)
    scale_velocities(engine.store, scale)
    try:
        st = attempt_step(engine, h / scale, retries, params)
    finally:
        scale_velocities(engine.store, 1.0 / scale)
    engine.time += h - h / scale
    st.h = h
    st.time = engine.time
    return st


def scale_velocities(store, factor):
    """Multiply every body's and wall's velocity by ``factor`` (in place)."""
    for grp in store.groups:
        if len(grp):
            grp.v = grp.v * factor
    store.rigid.velocity = store.rigid.velocity * factor
    for wall in store.walls:
        wall.velocity = wall.velocity * factor
