"""The paper's loading protocol on an :class:`~deckrun.solver.engine.Engine`.

1. ``make_box``: four walls around a packing, in the analysis order
   left, right, bottom, top (wall w is contact body ``-1 - w``).
2. ``jam``: rigid particles, each wall pushed by a force ``S * L`` (S the
   preparation stress in Pa, L the current wall length) until the packing
   is static: kinetic energy and wall speed below thresholds for a number
   of consecutive steps (:class:`JamState`: where it stands between two
   steps, so that a checkpoint inside it resumes).
3. ``compression_velocity``: the paper's wall speed
   ``v = I0 L0 / (<d> sqrt(rho / S))``; ``set_compression`` makes the four
   walls kinematic, moving inward at v.

Units SI, per unit thickness (2D): forces N/m, masses kg/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deckrun.contact.snapshot import BOX_WALLS, box_walls
from deckrun.errors import NumericalFailure

_INWARD = {"left": (1.0, 0.0), "right": (-1.0, 0.0), "bottom": (0.0, 1.0), "top": (0.0, -1.0)}


def make_box(engine, box, overhang=None):
    """Add the four kinematic (fixed) walls of ``box = (xmin, xmax, ymin, ymax)``
    (m) to ``engine`` in the order of :data:`deckrun.contact.snapshot.BOX_WALLS`
    (left, right, bottom, top; segments from
    :func:`deckrun.contact.snapshot.box_walls`); returns their wall indices.
    Each wall overhangs the box by ``overhang`` (default half the box side)
    so that the corners stay closed while the walls move."""
    xmin, xmax, ymin, ymax = map(float, box)
    o = 0.5 * max(xmax - xmin, ymax - ymin) if overhang is None else float(overhang)
    wall_a, wall_b, normal = box_walls(xmin, ymin, xmax, ymax, o)
    return [engine.add_wall(a, b, normal=n) for a, b, n in zip(wall_a, wall_b, normal)]


def box_of(engine, walls):
    """Current box (xmin, xmax, ymin, ymax) in m from the four box walls."""
    st = engine.store.walls
    left, right, bottom, top = (st[w] for w in walls)
    return np.array([left.a[0], right.a[0], bottom.a[1], top.a[1]])


def wall_lengths(box):
    """Lengths (4,) m of the walls' faces on the assembly, order left, right, bottom, top."""
    xmin, xmax, ymin, ymax = box
    return np.array([ymax - ymin, ymax - ymin, xmax - xmin, xmax - xmin])


def compression_velocity(inertial, L0, mean_diameter, density, stress):
    """The paper's wall speed v = I0 L0 / (<d> sqrt(rho / S)) in m/s
    (I0 -, L0 m, <d> m, rho kg/m^3, S Pa)."""
    return inertial * L0 / (mean_diameter * math.sqrt(density / stress))


def set_compression(engine, walls, speed):
    """Make the four box walls kinematic, each moving inward at ``speed`` m/s."""
    for w, name in zip(walls, BOX_WALLS):
        engine.set_wall_velocity(w, speed * np.asarray(_INWARD[name]))


def set_confining_force(engine, walls, stress, wall_mass):
    """Confine the box under ``stress`` (Pa): the left and bottom walls are
    held fixed, the right and top walls are driven by the force
    ``stress * L`` (N/m) along their inward normals (L their current
    length, ``wall_mass`` kg/m). Holding two walls removes the rigid drift
    of the whole assembly that four force-driven walls leave undamped
    (nothing external fixes the total momentum); the stress state is the
    same isotropic one."""
    lengths = wall_lengths(box_of(engine, walls))
    for k, (w, length) in enumerate(zip(walls, lengths)):
        if BOX_WALLS[k] in ("left", "bottom"):
            engine.set_wall_velocity(w, (0.0, 0.0))
        else:
            engine.set_wall_force(w, stress * length, mass=wall_mass)


@dataclass
class JamResult:
    """Outcome of :func:`jam`: steps taken, final time (s), box (4,) m, side
    L0 = sqrt of the box area (m), packing fraction phi_0, the final
    kinetic energy per particle over S <d>^2 (-), and the NLGS Anderson
    memory the preparation ran with (None: a restart from before it was
    recorded)."""

    steps: int
    time: float
    box: np.ndarray
    L0: float
    phi0: float
    kinetic: float
    anderson: int | None = None


#: the rigid preparation's NLGS Anderson memory by default (``prepare jam
#: ... anderson M``). Measured (docs/speed_accuracy.md, "The rigid preparation"): N = 500
#: pentagons, mu 0.4, seeds 1, 2, 2026: 42-55 s against 129-272 s with plain
#: NLGS, phi_0 within 0.0021 and Z_0 +0.10 / 0.00 / -0.04 (at N = 100 Z_0
#: came out 0.09-0.18 higher in four seeds: the rigid frictional forces
#: are not unique at tol 1e-4); 0 is plain NLGS, LMGC90's solver
JAM_ANDERSON = 5
#: the preparation's jamming criterion by default (``prepare jam ...
#: inertial_tol I settle_steps K``): the walls' inertial number below 1e-4
#: (the paper's quasi-static regime, I0 = 1e-4) and the kinetic energy below
#: ke_tol, both for 20 consecutive steps (one step below both happens in a
#: creeping packing that is not yet jammed)
JAM_INERTIAL_TOL = 1e-4
JAM_SETTLE_STEPS = 20


@dataclass
class JamState:
    """Where :func:`jam` stands between two steps: what a checkpoint written
    inside ``prepare jam`` holds (``Scene.jam_loop``) so that the
    preparation goes on from it as if never stopped.

    The preparation: ``stress`` Pa, step ``h`` s, ``max_steps``,
    ``ke_tol``, ``inertial_tol``, ``settle_steps``, the NLGS ``anderson``
    memory. The loop: ``steps`` done, ``quiet`` (the consecutive steps so
    far that met the jamming criterion), the last step's scaled kinetic
    energy ``kinetic`` and wall inertial number ``inertial``, and
    ``restore``: the engine settings (theta, anderson, anderson_order) to
    put back when the preparation ends.
    """

    stress: float
    h: float
    max_steps: int
    ke_tol: float
    inertial_tol: float
    settle_steps: int
    anderson: int
    steps: int = 0
    quiet: int = 0
    kinetic: float = math.nan
    inertial: float = math.nan
    restore: dict | None = None

    def same_preparation(self, other: "JamState") -> bool:
        """``other`` is this preparation (the same parameters, whatever its loop state)."""
        names = ("stress", "h", "max_steps", "ke_tol", "inertial_tol", "settle_steps",
                 "anderson")
        return all(getattr(self, n) == getattr(other, n) for n in names)


def jam(engine, walls, stress, h, mean_diameter, density, max_steps=200000,
        ke_tol=1e-6, inertial_tol=None, settle_steps=None, on_step=None, anderson=JAM_ANDERSON,
        after_step=None, resume=None):
    """Rigid isotropic compaction under ``stress`` (Pa) until jammed.

    Jammed means, for ``settle_steps`` consecutive steps, both
    ``KE / (N S <d>^2) < ke_tol`` (mean kinetic energy per particle against
    the work scale of the confining stress) and the inertial number of the
    walls ``I_w = (|v_wall| / L) <d> sqrt(rho / S) < inertial_tol``.
    Left and bottom walls are fixed, right and top walls force-driven
    (:func:`set_confining_force`) with a mass of one row of particles
    (rho L <d>), which moves them across a loose box in a few
    ``<d> sqrt(rho/S)``. ``on_step(k, stats, kinetic, inertial)`` is called
    after each step k with its StepStats, the scaled kinetic energy and the
    walls' inertial number (the quantities of the jamming criterion).
    ``inertial_tol`` (None: JAM_INERTIAL_TOL) defaults to the paper's quasi-static bound I < 1e-4
    (a force-driven wall keeps a creep of order the NLGS tolerance times
    the per-step velocity increment S h / (rho <d>), so a much tighter bound
    is never met). Raises NumericalFailure after ``max_steps`` steps without jamming.
    ``anderson``: the NLGS Anderson memory of the preparation (0: plain
    NLGS; the engine's own setting, the soft stage's, is restored after).

    ``after_step(state)`` is called after every step that does not end the
    preparation, with the loop's :class:`JamState` (checkpoints store it,
    and may stop the run there by raising). ``resume``: such a state,
    restored with the engine it was written with; the loop goes on from it
    (its parameters must be the ones given) and ends where, and as, the
    uninterrupted preparation would: the same arithmetic in the same order.
    """
    inertial_tol = JAM_INERTIAL_TOL if inertial_tol is None else inertial_tol
    settle_steps = JAM_SETTLE_STEPS if settle_steps is None else settle_steps
    state = JamState(float(stress), float(h), int(max_steps), float(ke_tol),
                     float(inertial_tol), int(settle_steps), int(anderson))
    if resume is not None:
        if not resume.same_preparation(state):
            raise ValueError("jam: the state to resume is another preparation's")
        state = resume
    else:
        state.restore = dict(theta=engine.settings.theta, anderson=engine.settings.anderson,
                             anderson_order=engine.settings.anderson_order)
    # theta = 1 for the rigid preparation: with theta = 0.5 persistent rigid
    # contacts under a constant force chatter (end-of-step velocities
    # alternate in sign while the positions stand still), so the kinetic
    # energy never decays and the jammed state is never detected.
    # The preparation's own NLGS memory (JAM_ANDERSON unless asked), not the
    # soft stage's: it is the preparation's speed/fidelity knob.
    # With Anderson, each solve's sweep order is varied (a fixed one made 16
    # frictionless disks creep: EngineSettings.anderson_order). On resume
    # the engine has these settings already (a checkpoint holds them), so
    # this changes nothing and keeps its work arrays.
    engine.configure(theta=1.0, anderson=int(anderson), anderson_order="varied")
    try:
        result = _jam(engine, walls, state, mean_diameter, density, on_step, after_step)
    finally:
        engine.configure(**state.restore)
    result.anderson = int(anderson)
    return result


def translational_kinetic_energy(engine):
    """Kinetic energy of the particles' centre-of-mass motion, J/m. The
    rotational part is left out: a rattler spinning inside its cage touches
    nothing and would keep the assembly from ever counting as static."""
    st = engine.store
    e = 0.5 * np.sum(st.rigid.mass * (st.rigid.velocity[:, :2] ** 2).sum(1))
    for g in st.groups:
        if len(g):
            m = g.mass.sum(1)
            vc = (g.mass[..., None] * g.v).sum(1) / m[:, None]
            e += 0.5 * np.sum(m * (vc ** 2).sum(1))
    return float(e)


def _jam(engine, walls, state, mean_diameter, density, on_step, after_step):
    stress, h = state.stress, state.h
    n = engine.nbody
    scale = stress * mean_diameter ** 2 * max(n, 1)
    t_inertial = mean_diameter * math.sqrt(density / stress)
    jammed = False
    for k in range(state.steps + 1, state.max_steps + 1):
        box = box_of(engine, walls)
        side = math.sqrt((box[1] - box[0]) * (box[3] - box[2]))
        set_confining_force(engine, walls, stress, wall_mass=density * side * mean_diameter)
        stats = engine.step(h)
        kinetic = translational_kinetic_energy(engine) / scale
        wall_speed = max(abs(engine.store.walls[w].normal_speed) for w in walls)
        inertial = wall_speed / side * t_inertial
        if on_step is not None:
            on_step(k, stats, kinetic, inertial)
        quiet = state.quiet + 1 if (kinetic < state.ke_tol and inertial < state.inertial_tol) else 0
        state.steps, state.quiet, state.kinetic, state.inertial = k, quiet, kinetic, inertial
        if quiet >= state.settle_steps:
            jammed = True
            break
        if after_step is not None:
            after_step(state)
    if not jammed:
        raise NumericalFailure(
            f"prepare jam: not jammed after {state.max_steps} steps (kinetic energy "
            f"{state.kinetic:.3g} x N S <d>^2, wall inertial number {state.inertial:.3g}); raise "
            f"max_steps or loosen ke_tol")
    # stop the walls where they are: the soft stage drives them kinematically
    set_compression(engine, walls, 0.0)
    box = box_of(engine, walls)
    area = (box[1] - box[0]) * (box[3] - box[2])
    phi0 = float(engine.particle_summary().area.sum() / area)
    return JamResult(state.steps, engine.time, box, math.sqrt(area), phi0, state.kinetic)
