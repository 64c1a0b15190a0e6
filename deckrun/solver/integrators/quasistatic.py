"""Quasi-static stepping: backward Euler whose step is a load increment.

``solver integrator quasistatic`` (and ``auto`` while ``compress`` or
``shear`` loads at an inertial number <= ``auto_inertial``). For loading slow enough that
inertia plays no role (the paper's I0 = 1e-4), resolving elastic waves is
wasted work. Each step is the Moreau-Jean step with theta = 1 over the
time that moves the walls by one strain increment (``strain_step`` of the
box's smaller side: hundreds of elastic transit times), and the inertia is
kept as a regularisation: ``K_eff = M + h^2 K_t`` with ``M / h^2`` about
1e-5 of the stiffness keeps rattlers and caged particles (no stiffness in
their rigid modes) regular without affecting loaded ones. Over such steps
backward Euler is an over-damped relaxation: a packing that loses static
equilibrium moves to its next equilibrium within a few steps (its
rearrangement is counted in steps, not resolved in time).

What makes the large step hold:

* the load-stiffness correction of
  :mod:`deckrun.solver.rotation_stabilisation`, applied to every body whose
  rotational stiffness is negative (``rotation_trigger``), keeps K_eff
  positive definite and Newton quadratic; a particle that turned back and
  forth over its last two steps (by more than ``damp_turn``) has that
  correction's margin raised to ``damp_margin`` for ``damp_steps`` steps
  (:meth:`QuasiStatic.note_turns`): without friction nothing else held
  such a turn, whose contact normals are only seen at the next step, and
  frictionless disks flipped by ~0.013 rad a step at twice the Newton
  iterations;
* a body whose K_eff is still indefinite (a sway at |sigma| ~ G) or nearly
  singular has its inertia raised for the step
  (:class:`~deckrun.solver.step_policies.InertiaRaise`), rather than the
  step cut for every body; the raised part has no memory of the last
  step's velocity (a viscous regulariser);
* a loaded body's K_eff changes little from one increment to the next, so
  a step's first Newton iteration keeps the factorisation of an earlier
  step where it is close (:class:`~deckrun.solver.step_policies.FactorReuse`,
  :mod:`deckrun.solver.factor_reuse`; restarts rebuild them bit for bit).

Step control (:meth:`QuasiStatic.advance`): the step starts at the one
asked for and is cut by 2 on a failure -- Newton (failed as soon as its
residual stalls), a factorisation, an NLGS solve reaching its sweep cap
(failed at once), an overlap -- down to ``cut_min_ratio`` of it. It grows
by sqrt 2 after an easy step (at most ``easy_newton`` Newton iterations and
a final NLGS solve under a quarter of max_sweeps), shrinks by sqrt 2 after
a hard one (more than half of newton_max), stays below the size that last
failed (by sqrt 2) for ``cut_hold_steps`` accepted steps after a cut --
twice as long each time a cut comes within two holds of the last one, up
to ``cut_hold_max`` (a rearrangement that outlasts the hold is not retried
at the failing size every ``cut_hold_steps``) -- and
is kept below the step at which the fastest node would travel
``alert_fraction`` of the alert distance -- never above the step asked for.
The node speed of that bound is each node's net displacement over the
last ``alert_window`` accepted steps (``friction_alert_window`` with
friction) over their time
(:class:`~deckrun.solver.motion_window.MotionWindow`), so a node that goes
back and forth (a contact node whose normal jumps between a corner's two
faces, a boundary node of a deformed particle late in a frictionless
compaction) does not hold the step, while a node that travels keeps its
speed. ``theta`` and ``adaptive`` of the settings are not used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deckrun.errors import DeckError, NumericalFailure
from deckrun.settings import setting
from deckrun.solver.contact_solve import block_sweeps, resolve_method
from deckrun.solver.integrator import IntegratorStyle, register
from deckrun.solver.moreau_jean import attempt_step, try_step
from deckrun.solver.motion_window import MotionWindow
from deckrun.solver.rotation_stabilisation import rotation_modes
from deckrun.solver.step_policies import (FactorReuse, InertiaRaise, NewtonStall,
                                          PenetrationGrace, StepPolicy, SweepCap)


@dataclass
class QuasiStaticSettings:
    """Keywords of the quasi-static integrator (``solver ...``); each doc
    says what was measured to choose the default."""

    strain_step: float | None = setting(
        None, "quasistatic: box strain per step (relative change of the box side), the load "
              "increment; default default_strain_step (1e-4), or frictional_strain_step (4e-5) "
              "when the particle friction is above frictional_above (0.4), times the fidelity "
              "preset's strain scale (what each costs and errs: docs/speed_accuracy.md)",
        gt=0.0, le=0.01)
    default_strain_step: float = setting(
        1e-4, "quasistatic: the strain step at particle friction <= frictional_above when "
              "strain_step is not given (measured on 16 pentagons against dynamic references: "
              "|dphi| <= 0.001 at mu <= 0.4)", gt=0.0, le=0.01)
    frictional_strain_step: float = setting(
        4e-5, "quasistatic: the default strain step above frictional_above (at mu = 0.8: "
              "1e-4 lands 0.006 dense against dynamic references on 16 pentagons; 3e-5, 4e-5 "
              "and 5e-5 agree with them alike, within 0.0011 in phi on three or four of five "
              "seeds, the others on another branch of the packing, 0.002-0.006 off; at "
              "N = 100 against 3e-5, 4e-5 stays within the 0.0004 of a warm-start control, "
              "5e-5 ends 0.0010 dense: docs/speed_accuracy.md, 'The quasi-static "
              "integrator')",
        gt=0.0, le=0.01)
    frictional_above: float = setting(
        0.4, "quasistatic: particle friction above which the default strain step is "
             "frictional_strain_step (1e-4 keeps |dphi| <= 0.001 at mu <= 0.4)", ge=0.0)
    qs_inertial: float = setting(
        1e-3, "quasistatic: inertial number at which the inertia that regularises the steps "
              "is taken (density scaling when the loading is slower; forces, time and "
              "displacements stay physical; the compaction was measured rate independent "
              "below 1e-2)", gt=0.0, le=0.1)
    auto_inertial: float = setting(
        1e-3, "integrator auto: quasistatic while the strain-driven walls (compress, shear) "
              "load at an inertial number at or below this, dynamic otherwise", gt=0.0, le=0.1)
    tangent_reuse: float = setting(
        1e-2, "quasistatic: a particle keeps its K_eff factorisation of an earlier step for a "
              "step's first Newton iteration while the diagonal of its K_eff changed by at "
              "most this (relative; a modified Newton step, the same end state to "
              "newton_tol; N = 500 pentagons: soft stage 548 s against 612 s); 0: factorised "
              "again every step", ge=0.0, le=0.5)
    rotation_tol: float = setting(
        0.25, "quasistatic: a kept factorisation may differ from the new K_eff along the "
              "body's rigid rotation by this much (relative): the rotation correction switches "
              "on with the load and a factorisation without it holds almost no stiffness "
              "there (at 1e-2 a quarter fewer factorisations were kept and condensation took "
              "longer)", gt=0.0, le=1.0)
    keep_backoff: int = setting(
        4, "quasistatic: steps for which a body that a kept factorisation did not bring to "
           "newton_tol in the first iteration is factorised afresh (just after jamming 44 % "
           "of the kept bodies converged there, at P/E 0.2 97 %)", min=0)
    rotation_trigger: float = setting(
        -1e-3, "quasistatic: relative loss of a body's rotational inertia beyond which its "
               "load-stiffness correction is applied (any compressed body at load-increment "
               "steps; the round-off of an unloaded one stays below it)", ge=-1.0, lt=0.0)
    damp_turn: float = setting(
        1e-3, "quasistatic: a soft particle that turned by more than this (rad) in each of "
              "the last two steps, the other way each time, has its rotation damped: "
              "frictionless particles turned back and forth by ~0.013 rad a step (N = 100 "
              "disks), which doubled the Newton iterations (docs/speed_accuracy.md); "
              "0: never damped", ge=0.0)
    damp_margin: float = setting(
        2.0, "quasistatic: the load-stiffness correction's margin of a damped particle (its "
             "rotational spring within a step; rotation_margin for the others)",
        gt=0.0, le=10.0)
    damp_steps: int = setting(
        20, "quasistatic: steps a damped particle stays damped after its last flip", min=1)
    easy_newton: int = setting(
        6, "quasistatic: Newton iterations of a step that lets the next one grow by sqrt 2 "
           "(frictionless pentagons take 5-6 at any step: with 4 a cut step never grew back "
           "and ran at 18 % of the increment, 4x slower; with the inexact solves of "
           "first_solve_tol they take 7-8: use 8 with them, 6 left 286 steps instead of 172 "
           "from P/E 0.03 to 0.05 at N = 100)", min=1)
    newton_start: str = setting(
        "auto", "quasistatic: where a step's Newton starts: velocity (q_n + h v_n, the last "
                "step's velocity carried on; q_n if that fails), rest (q_n), or auto: rest "
                "when no contact carries friction, else velocity. Frictionless at N = 100 "
                "from one jammed state to P/E 0.3: rest took 0.79x the soft stage on "
                "pentagons (3.7 Newton iterations a step against 5.1) and 0.89x on disks; "
                "against a dynamic compaction at I0 = 1e-3 the disks started at rest stay "
                "within 0.0009 in phi, those started with their velocity within 0.0018 (the "
                "two starts take different branches at P/E 0.05-0.1); N = 500 pentagons: "
                "632 s against 809 s of soft stage, the same end state. With friction rest "
                "gains nothing (N = 100 pentagons, mu = 0.4: 59.7 s against 57.5 s, 2.5 "
                "iterations a step either way): docs/speed_accuracy.md",
        choices=("auto", "velocity", "rest"))
    newton_stall_after: int = setting(
        8, "quasistatic: from this Newton iteration on, a residual that has not fallen below "
           "newton_stall_ratio x its value three iterations earlier fails the attempt at once "
           "(cut attempts cost 23 s instead of 80 s at N = 100, the same end state); 0: never",
        min=0)
    newton_stall_ratio: float = setting(
        0.5, "quasistatic: see newton_stall_after", gt=0.0, lt=1.0)
    alert_fraction: float = setting(
        0.5, "quasistatic: the fastest node may travel at most this fraction of the alert "
             "distance per step", gt=0.0, le=1.0)
    alert_window: int = setting(
        8, "quasistatic, frictionless scenes: the node speed of the alert_fraction bound is "
           "each node's net displacement over this many accepted steps over their time (a "
           "node that goes back and forth does not hold the step; 2: about its mean velocity "
           "over the step just taken). N = 500 pentagons, mu = 0: 959 steps against 1526 "
           "with 2, 0.72x the soft stage, the same compaction within the agreement criteria",
        min=1, max=64)
    friction_alert_window: int = setting(
        2, "quasistatic: alert_window where any contact has friction (N = 100 pentagons, "
           "mu = 0.8: 4635 steps and 10 cuts with 2, 4870 and 49 cuts with 8, 1.11x the soft "
           "stage; mu = 0.4: the bound never set the step)", min=1, max=64)
    sweep_cap_factor: float = setting(
        10.0, "quasistatic: an NLGS solve needing this many times the typical sweeps per solve "
              "of the recent steps (at least sweep_cap_min, at most max_sweeps) cuts the step "
              "(at N = 100, P/E 0.2 solves take 20-100 sweeps; a step too large for a "
              "rearrangement ran into max_sweeps = 10^4 for 48 s before the cut)", gt=1.0)
    sweep_cap_min: int = setting(
        500, "quasistatic: the smallest sweep cap (see sweep_cap_factor) of NLGS solves",
        min=1)
    block_sweep_cap_min: int = setting(
        3000, "quasistatic: the smallest sweep cap where block sweeps solve (contact_solve "
              "auto on a frictionless scene, or blocks): their typical solve takes a few tens "
              "of sweeps, and with the cap at 500 a frictionless N = 500 stretch was cut 8 "
              "times where 3000 cut it none", min=1)
    sweep_cap_growth: float = setting(
        4.0, "quasistatic: the sweep cap grows by this factor with each retry of a step (a "
             "fixed cap failed an N = 100 step down to the smallest step, its contact state "
             "needing 1200-2000 sweeps at any step size)", ge=1.0)
    sweep_memory: float = setting(
        0.2, "quasistatic: weight of the last step in the running typical sweeps per solve",
        gt=0.0, le=1.0)
    penetration_grace: float = setting(
        3.0, "quasistatic: a capped NLGS solve whose norm is met and whose deepest "
             "penetration is within this many penetration_tol is kept rather than the step "
             "cut (the next step pushes that overlap out; at N = 500, P/E 0.2 a third of the "
             "cuts were such solves); 0: never", ge=0.0)
    defer_penetration: bool = setting(
        True, "quasistatic: the first Newton iteration's NLGS solve stops on its norm alone "
              "(its answer is discarded by the next linearisation: 90 sweeps instead of 350 "
              "with the penetration test), and Newton ends only once a solve meets the "
              "penetration test")
    first_solve_tol: float = setting(
        1.0, "quasistatic: the NLGS tolerance of a soft step's first Newton iteration, as a "
             "multiple of tol (an inexact Newton: its answer is moved by the next "
             "linearisation). Measured on frictionless pentagons with 10, solve_forcing 0.1 "
             "and easy_newton 8: 0.84-0.95x the time on stretches at N = 100 and 500, but "
             "1.11x on a whole N = 100 run (docs/speed_accuracy.md); 1: to tol", ge=1.0, le=1e3)
    solve_forcing: float = setting(
        0.0, "quasistatic: later Newton iterations solve the contacts to max(tol, this x the "
             "relative residual of the iterate), at most first_solve_tol x tol; Newton ends only "
             "after a solve to tol; 0: every solve to tol (see first_solve_tol)", ge=0.0, le=1.0)
    inexact_after: int = setting(
        3, "quasistatic: first_solve_tol and solve_forcing apply in a step whose predecessor "
           "needed more than this many Newton iterations (frictionless pentagons take 5-8; "
           "frictional steps that converge in 2 would pay a third iteration for the solve to "
           "tol)", min=0)
    cut_hold_steps: int = setting(
        10, "quasistatic: after a cut the step stays below the size that failed (by sqrt 2) "
            "for this many accepted steps (without it the step grew back into the failing "
            "size every other step: 14 of 27 cuts of an N = 500 run)", min=0)
    cut_hold_max: int = setting(
        80, "quasistatic: the longest hold after a cut: a cut of a step's first attempt that "
            "comes within two holds of the last cut doubles the hold (cut_hold_steps, 20, "
            "40, ...) up to this, so that a rearrangement lasting longer than the hold does "
            "not fail every step that grows back (a failed attempt costs about ten accepted "
            "steps at mu = 0.8). Measured against a fixed hold: N = 100 pentagons, mu = 0.8, "
            "9 cuts against 10 and 140 s against 142 s; N = 500, mu = 0.8, 4825 steps against "
            "4741, the same end state within the agreement criteria; cut_hold_steps or less: "
            "a fixed hold", min=0)
    cut_min_ratio: float = setting(
        1e-4, "quasistatic: the smallest step, as a fraction of the step asked for; an "
              "attempt failing below it stops the run", gt=0.0, lt=1.0)
    inertia_raise: float = setting(
        10.0, "quasistatic: factor on the inertia of a body whose K_eff is indefinite or "
              "nearly singular, applied up to inertia_raises times before the step fails",
        gt=1.0)
    inertia_raises: int = setting(
        6, "quasistatic: see inertia_raise (0: never raised)", min=0)
    near_singular: float = setting(
        10.0, "quasistatic: a body whose boundary compliance times its nodal mass exceeds "
              "this at some dof counts as nearly singular and gets its inertia raised (with "
              "inertia alone the product is 1; above 10 the dead loads cancel over 90 % of "
              "the inertia along some mode: such bodies stalled the N = 500 NLGS solves "
              "beyond P/E 0.2, 16 -> 2 cuts)", gt=1.0)


@register("quasistatic")
class QuasiStatic(IntegratorStyle):
    """Backward Euler at load-increment steps (see the module docstring).

    time_scale : s >= 1; each step of physical length h is solved over the
        pseudo-time h / s, with every velocity (bodies, walls) s times the
        physical one. For the residual this is the same as scaling every
        mass by s^2: the loading runs at an effective inertial number s
        times the physical one (``before_run`` picks s so that it is
        ``qs_inertial``), where the compaction is measured rate independent
        and the regularisation M / h^2 keeps Newton and NLGS fast. Forces,
        displacements, time and the walls' speed stay physical.
    """

    Settings = QuasiStaticSettings
    auto_priority = 10

    def __init__(self, settings=None):
        super().__init__(settings)
        self.time_scale = 1.0
        #: NLGS sweeps per solve of the recent accepted steps (the sweep cap's base)
        self.sweeps_typical = None
        #: the step that last failed (s; None: none recently) and the steps accepted since
        self.h_failed = None
        self.steps_since_cut = 0
        #: accepted steps the step stays below h_failed after the last cut (None: no cut yet)
        self.hold = None
        #: per soft group: (B,) rotation of each particle in the last step, rad
        self.turns = None
        #: per soft group: (B,) steps each particle stays damped (0: not damped)
        self.damped = None
        #: the last accepted steps' velocities: the alert bound's node speed
        self.motion = MotionWindow(self.settings.alert_window)

    # ---------------------------------------------------------- hooks
    @classmethod
    def suits(cls, scene, settings) -> bool:
        """While the loading (``compress``, ``shear``: the Scene's
        ``compression_inertial``) runs at an inertial number <= auto_inertial."""
        I0 = scene.compression_inertial
        return I0 is not None and I0 <= settings.auto_inertial

    def before_run(self, scene) -> None:
        I0 = scene.compression_inertial
        self.time_scale = max(1.0, self.settings.qs_inertial / I0) if I0 else 1.0

    def step_size(self, scene, h: float) -> float:
        """The step (s) that moves the strain-driven walls by ``strain_step``
        of the box's smaller side: ``h = strain_step L / (2 v)`` (two walls
        close in at v: ``compress``'s four, ``shear``'s axial two, whose
        height is the smaller side once the shear has begun); without a
        loading, the run's ``timestep``."""
        side = scene.box_side()
        if not scene.compression_speed or side is None:
            if scene.settings.timestep:
                return float(scene.settings.timestep)
            raise DeckError("solver integrator quasistatic: no loading to set the step from; "
                            "use 'compress isotropic' first, or give a 'timestep'")
        return self.strain_step(scene) * side / (2.0 * scene.compression_speed)

    def strain_step(self, scene) -> float:
        """The load increment: ``strain_step``, else ``default_strain_step``,
        or ``frictional_strain_step`` above a particle friction of
        ``frictional_above``, times the ``fidelity`` preset's strain_scale."""
        s = self.settings
        if s.strain_step is not None:
            return float(s.strain_step)
        frictional = scene.settings.friction.particle_particle > s.frictional_above
        step = s.frictional_strain_step if frictional else s.default_strain_step
        preset = scene.settings.fidelity_preset()
        return step * (preset.strain_scale if preset else 1.0)

    def run_info(self, scene) -> dict:
        return {"strain_step": self.strain_step(scene)}

    # ---------------------------------------------------------- state
    def state(self) -> dict:
        return {"sweeps_typical": self.sweeps_typical, "h_failed": self.h_failed,
                "steps_since_cut": self.steps_since_cut, "hold": self.hold,
                "time_scale": self.time_scale,
                "turns": self.turns, "damped": self.damped, "motion": self.motion.state()}

    def load_state(self, state: dict) -> None:
        self.sweeps_typical = state.get("sweeps_typical")
        self.h_failed = state.get("h_failed")
        self.steps_since_cut = int(state.get("steps_since_cut", 0))
        hold = state.get("hold")
        self.hold = None if hold is None else int(hold)
        self.time_scale = float(state.get("time_scale", self.time_scale))
        turns, damped = state.get("turns"), state.get("damped")
        self.turns = None if turns is None else [np.asarray(t, float) for t in turns]
        self.damped = None if damped is None else [np.asarray(d, np.int64) for d in damped]
        self.motion.load_state(state.get("motion"))

    @classmethod
    def state_from_flat(cls, solver_state: dict) -> dict:
        keys = ("sweeps_typical", "h_failed", "steps_since_cut")
        return {k: solver_state[k] for k in keys if k in solver_state}

    # ---------------------------------------------------------- stepping
    def sweep_cap(self, engine=None) -> SweepCap:
        """The sweep cap of this engine's next attempt (``engine`` None: the
        NLGS cap, for folding the typical sweeps, where the minimum plays no
        part)."""
        s = self.settings
        minimum = s.sweep_cap_min
        if engine is not None:
            frictionless = engine.frictionless()
            method = resolve_method(engine.settings.contact_solve, soft=True,
                                    frictionless=frictionless, quasistatic=True)
            if block_sweeps(method, frictionless):
                minimum = s.block_sweep_cap_min
        return SweepCap(s.sweep_cap_factor, minimum, s.sweep_cap_growth, s.sweep_memory)

    def policy(self, engine, retries=0) -> StepPolicy:
        s = self.settings
        reuse = FactorReuse(s.tangent_reuse, s.rotation_tol, s.keep_backoff) \
            if s.tangent_reuse > 0.0 else None
        stall = NewtonStall(s.newton_stall_after, s.newton_stall_ratio) \
            if s.newton_stall_after > 0 else None
        grace = PenetrationGrace(s.penetration_grace) if s.penetration_grace > 0 else None
        inertia = InertiaRaise(s.inertia_raise, s.inertia_raises, s.near_singular) \
            if s.inertia_raises > 0 else None
        return StepPolicy(theta=1.0, follower_trigger=s.rotation_trigger,
                          follower_margin=self.margins(engine), inertia=inertia,
                          max_sweeps=self.sweep_cap(engine).cap(self.sweeps_typical,
                                                                 engine.settings.max_sweeps,
                                                                 retries),
                          newton_stall=stall, penetration_grace=grace, factor_reuse=reuse,
                          defer_penetration=s.defer_penetration,
                          first_solve_tol=s.first_solve_tol, solve_forcing=s.solve_forcing,
                          inexact_after=s.inexact_after, quasistatic=True,
                          start_at_rest=self.starts_at_rest(engine))

    def starts_at_rest(self, engine) -> bool:
        """Whether a step's Newton starts at q_n (``newton_start``: rest, or
        auto on a scene whose contacts carry no friction)."""
        start = self.settings.newton_start
        return start == "rest" or (start == "auto" and engine.frictionless())

    def margins(self, engine):
        """The load-stiffness correction's margin (StepPolicy.follower_margin):
        None (``rotation_margin``) where no particle is damped, else per soft
        group a (B,) array with ``damp_margin`` for the damped particles and
        ``rotation_margin`` for the others (see :meth:`note_turns`)."""
        if self.damped is None or not any(d.any() for d in self.damped):
            return None
        groups = engine.store.groups
        if len(self.damped) != len(groups) or any(d.shape[0] != len(g)
                                                   for d, g in zip(self.damped, groups)):
            return None                    # a particle softened since: counted afresh
        base = engine.settings.rotation_margin
        return [np.where(d > 0, self.settings.damp_margin, base) for d in self.damped]

    def note_turns(self, store, u_start) -> None:
        """After an accepted step: each soft particle's rotation over it
        (:func:`step_turns`), and which particles to damp -- those that
        turned by more than ``damp_turn`` in each of the last two steps, the
        other way each time, for ``damp_steps`` steps from their last flip."""
        s = self.settings
        if s.damp_turn <= 0.0:
            return
        turns = step_turns(store, u_start)
        old, left = self.turns, self.damped
        same = old is not None and left is not None and len(old) == len(turns) \
            and all(a.shape == b.shape for a, b in zip(old, turns))
        damped = []
        for gi, t in enumerate(turns):
            if not same:
                damped.append(np.zeros(t.shape[0], np.int64))
                continue
            flip = (t * old[gi] < 0.0) & (np.abs(t) > s.damp_turn) & (np.abs(old[gi]) > s.damp_turn)
            damped.append(np.where(flip, s.damp_steps, np.maximum(left[gi] - 1, 0)))
        self.turns, self.damped = turns, damped

    def advance(self, engine, h):
        h_max = float(h)
        h_try = h_max if engine.h_current is None else min(engine.h_current, h_max)
        h_min = engine.settings.h_min if engine.settings.h_min is not None \
            else h_max * self.settings.cut_min_ratio
        retries = 0
        u_start = [grp.u.copy() for grp in engine.store.groups] \
            if self.settings.damp_turn > 0.0 else None

        def attempt(engine, h, retries, policy):
            return scaled_attempt(engine, h, retries, policy, self.time_scale)

        while True:
            policy = self.policy(engine, retries)
            try:
                st = try_step(engine, h_try, retries, policy, attempt)
            except NumericalFailure as err:
                if h_try / 2.0 < h_min:
                    raise NumericalFailure(
                        f"{err} -- and the quasi-static step reached h_min = {h_min:.3g} s; "
                        "lower the strain step, loosen tol / raise max_sweeps") from err
                if retries == 0:
                    self.hold = self.next_hold()
                self.h_failed = h_try
                self.steps_since_cut = 0
                h_try /= 2.0
                retries += 1
                continue
            self.steps_since_cut += 1
            self.motion.size = self.settings.alert_window if engine.frictionless() \
                else self.settings.friction_alert_window
            self.motion.add(h_try, engine.store)
            engine.h_current = self.next_step(engine, st, h_try, h_max)
            self.sweeps_typical = self.sweep_cap().fold(self.sweeps_typical, st)
            self.note_turns(engine.store, u_start)
            return st

    def next_hold(self) -> int:
        """The hold (accepted steps below the size that failed) after a cut
        of a step's first attempt: ``cut_hold_steps``, doubled up to
        ``cut_hold_max`` when this cut comes within two holds of the last
        one (the step grew back into a rearrangement that is still going
        on, or failed while held), else ``cut_hold_steps`` again."""
        s = self.settings
        if self.hold is None or self.steps_since_cut > 2 * self.hold:
            return s.cut_hold_steps
        return max(s.cut_hold_steps, min(2 * self.hold, s.cut_hold_max))

    def next_step(self, engine, st, h, h_max):
        """The step to try next after an accepted step of h s (see the
        module docstring; :attr:`motion` holds that step already)."""
        s = self.settings
        if st.newton_iterations <= s.easy_newton and st.sweeps_last < engine.settings.max_sweeps / 4:
            h_next = h * math.sqrt(2.0)
        elif st.newton_iterations > engine.settings.newton_max / 2:
            h_next = h / math.sqrt(2.0)
        else:
            h_next = h
        if self.h_failed is not None:
            hold = s.cut_hold_steps if self.hold is None else self.hold
            if self.steps_since_cut <= hold:
                h_next = min(h_next, self.h_failed / math.sqrt(2.0))
            else:
                self.h_failed = None
        speed = self.motion.speed(engine.store)
        if speed > 0:
            h_next = min(h_next, s.alert_fraction * engine.alert() / speed)
        return min(h_next, h_max)


def step_turns(store, u_start):
    """Each soft particle's rotation over the step just taken, rad: a list
    of (B,) arrays, one per soft group, ``r . M du / r . M r`` with r the
    rigid rotation about the centre of mass at the step's start
    (:func:`~deckrun.solver.rotation_stabilisation.rotation_modes`) and du
    the step's displacements (``u_start``: the groups' u at the start). A
    group whose size changed since (a particle softened) counts from zero."""
    out = []
    for grp, u0 in zip(list(store.groups), list(u_start) + [None] * len(store.groups)):
        B = len(grp)
        if B == 0 or u0 is None or u0.shape != grp.u.shape:
            out.append(np.zeros(B))
            continue
        r = rotation_modes((grp.X + u0).reshape(B, grp.n, 2), grp.mass)
        w = np.repeat(grp.mass, 2, axis=1) * r
        rMr = np.einsum("bi,bi->b", r, w)
        turn = np.einsum("bi,bi->b", w, (grp.u - u0).reshape(B, -1))
        out.append(np.divide(turn, rMr, out=np.zeros(B), where=rMr > 0.0))
    return out


def scaled_attempt(engine, h, retries, policy, scale):
    """:func:`attempt_step` over the pseudo-time h / scale with velocities
    scaled by ``scale`` (see :class:`QuasiStatic`); the state comes back in
    physical time and velocities, ``stats.h`` is the physical step."""
    if scale == 1.0:
        return attempt_step(engine, h, retries, policy)
    scale_velocities(engine.store, scale)
    try:
        st = attempt_step(engine, h / scale, retries, policy)
    finally:
        scale_velocities(engine.store, 1.0 / scale)
    engine.time += h - h / scale
    st.h = h
    st.time = engine.time
    return st


def scale_velocities(store, factor):
    """Multiply every body's, wall's and the periodic cell's velocity by ``factor`` (in place)."""
    for grp in store.groups:
        if len(grp):
            grp.v = grp.v * factor
    store.rigid.velocity = store.rigid.velocity * factor
    for wall in store.walls:
        wall.velocity = wall.velocity * factor
    if store.cell is not None:
        store.cell.scale_rates(factor)
