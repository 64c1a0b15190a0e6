"""Every settings and spec dataclass of a run, in one leaf module.

* the deck-level settings (:class:`SolverSettings`, :class:`MeshSettings`,
  :class:`FrictionSettings`, :class:`ThermoSettings`, the material, dump and
  compute specs): what the deck commands set; the ``solver`` command's
  keywords, defaults, bounds and docs are generated from
  :class:`SolverSettings`'s fields (``deckrun.commands.settings``);
* :class:`RunSettings`: all of them for one run, what the
  :class:`~deckrun.driver.scene.Scene` is built from (a
  :class:`~deckrun.simulation.Simulation` is a RunSettings with operations);
* :class:`EngineSettings`: what the engine (:mod:`deckrun.solver`) reads, in
  engine units (the alert distance in m) plus engine-only knobs. Every field it shares
  with :class:`SolverSettings` takes its default from there, so a default
  changed in :class:`SolverSettings` changes the deck docs, ``--check`` and
  the engine together.

This module imports nothing of deckrun but the errors (the engine's
validation looks its registries up when it runs), so every layer may use it.
Units are SI (2D plane strain: forces per unit thickness, N/m; stresses Pa;
density kg/m^3).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, make_dataclass
from pathlib import Path
from typing import Callable, Mapping

from deckrun.errors import DeckError

#: thermo keywords, in their canonical order: the allowed columns of
#: ``thermo`` and of thermo.csv, and the names usable in ``run until``
#: conditions and equal-style variables.  name -> (description, units)
THERMO_DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "step": ("time step number since the first step of the deck (the rigid preparation's steps included)", ""),
    "time": ("physical time", "s"),
    "dt": ("current time step h", "s"),
    "phi": ("packing fraction: current particle area / box area", ""),
    "phi_initial": ("packing fraction with the particles' initial (undeformed) areas (after "
                    "prepare jam: phi_0 V_0 / V, the box's strain alone)", ""),
    "P": ("pressure from the wall forces", "Pa"),
    "P_stress": ("pressure tr(sigma)/2 from the granular stress tensor", "Pa"),
    "PE": ("reduced pressure P / E", ""),
    "Z": ("coordination (2 N_pp + N_pw) / N_p over non-rattlers: a wall contact counts for "
          "its particle", ""),
    "Z_pp": ("particle-particle coordination 2 N_pp / N_p (wall contacts left out)", ""),
    "Z_Nc": ("coordination 2 N_c / N_p, N_c = N_pp + N_pw every contact (the paper's formula "
             "taken literally: a wall contact counts twice; 4 at the isostatic jamming of "
             "frictionless disks)", ""),
    "gamma": ("participation number Gamma = <f>^2 / <f^2> of the normal forces", ""),
    "R": ("mean circularity < 4 pi V_i / a_i^2 >", ""),
    "theta": ("mean rearrangement angle / pi (0 affine, 0.5 random)", ""),
    "eps": ("volumetric strain ln(phi / phi_0)", ""),
    "eps_l": ("mean local strain < ln(l / l_0) > over the force-bearing particle pairs, l the "
              "branch length, l_0 the distance of the same two centres at jamming (ours)", ""),
    "eps_l_paper": ("the paper's local strain < ln(l / <d>) > over the force-bearing particle "
                    "pairs, <d> the mean diameter", ""),
    "eps_l_paper_persist": ("the paper's local strain < ln(l / <d>) > over the pairs in "
                            "contact since jamming", ""),
    "eps_l_persist": ("< ln(l / l_0) > over the pairs in contact since jamming: the paper's "
                      "form less its value at jamming on the same contacts", ""),
    "q_p": ("stress ratio q / p = (sigma_1 - sigma_3) / (sigma_1 + sigma_3) of the wall "
            "stresses, sigma_1 axial (bottom, top), sigma_3 lateral (left, right)", ""),
    "eps_a": ("axial strain 1 - H / H0 of the box since 'shear' started (NaN before)", ""),
    "eps_v": ("volumetric strain 1 - A / A0 of the box since 'shear' started, contraction "
              "positive (NaN before)", ""),
    "gamma_s": ("shear strain of the periodic cell since 'shear simple' started (NaN "
                "without one)", ""),
    "tau_p": ("shear over normal stress -sigma_xy / sigma_yy of the periodic cell's contact "
              "stress (symmetric part; NaN without a cell)", ""),
    "a_c": ("fabric anisotropy 2 (F_1 - F_2) / (F_1 + F_2), F = <n n> over the force-bearing "
            "particle-particle pair normals between non-rattlers (0 isotropic, 2 all parallel)",
            ""),
    "phi_soft": ("packing fraction of the soft particles: their current area / box area "
                 "(phi_soft + phi_rigid = phi)", ""),
    "phi_rigid": ("packing fraction of the rigid particles (a rigid material): their area / "
                  "box area", ""),
    "Z_soft": ("mean contacts (particle and wall pairs) of the non-rattler soft particles "
               "(NaN: none)", ""),
    "Z_rigid": ("mean contacts (particle and wall pairs) of the non-rattler rigid particles "
                "(NaN: none)", ""),
    "nlgs_sweeps": ("NLGS sweeps of the last step", ""),
    "nlgs_error": ("final NLGS convergence error of the last step", ""),
    "penetration": ("deepest end-of-step contact penetration left by the last step's final "
                    "NLGS solve, in mean diameters (<= 0: none)", ""),
    "newton_iters": ("Newton iterations of the last step", ""),
    "I": ("measured inertial number: box strain rate x <d> sqrt(rho / P)", ""),
    "ke_ratio": ("kinetic / elastic energy of the particles (<< 1: quasi-static)", ""),
}
THERMO_KEYWORDS: tuple[str, ...] = tuple(THERMO_DESCRIPTIONS)
DEFAULT_THERMO_COLUMNS: tuple[str, ...] = ("step", "time", "phi", "P", "PE", "Z")

@dataclass
class MaterialSpec:
    """A named material: model ``linear``/``neohookean``/``rigid``, Young's
    modulus E (Pa), Poisson ratio nu (-), density (kg/m^3)."""

    name: str
    model: str
    E: float
    nu: float
    density: float


@dataclass
class MeshSettings:
    """Reference-mesh settings: target triangle count per particle, element
    formulation (one of ``deckrun.fem.formulations.FORMULATIONS``), minimum
    angle (degrees), and the boundary node count of a mesh graded toward the
    boundary (None: uniform)."""

    triangles: int = 92
    formulation: str = "T3-ANP"
    min_angle: float = 20.0
    boundary: int | None = None


@dataclass
class FrictionSettings:
    """Coulomb friction coefficients (-)."""

    particle_particle: float = 0.0
    particle_wall: float = 0.0


def setting(default, doc, engine=None, **constraints):
    """A settings field whose deck keyword is generated from it: ``doc``, the
    bounds (gt, ge, lt, le, min, max) or ``choices`` go to the command
    schema (``deckrun.commands.settings``) and to :func:`check_bounds`, so a
    default and its bounds live here only.

    engine: how a :class:`SolverSettings` field reaches
    :class:`EngineSettings` -- "value" (as it is), "diameters" (a length in
    mean particle diameters, converted to m by :meth:`SolverSettings.engine_values`),
    or None (read by the scene or an integrator style, not by the engine).
    """
    meta = dict(doc=doc, **constraints)
    if engine is not None:
        meta["engine"] = engine
    return field(default=default, metadata=meta)


_setting = setting

#: the metadata keys that bound a setting's value below and above (see
#: :func:`check_bounds`): key -> (holds(value, bound), interval bracket)
_LOWER = {"gt": (lambda v, b: v > b, "("), "ge": (lambda v, b: v >= b, "["),
          "min": (lambda v, b: v >= b, "[")}
_UPPER = {"lt": (lambda v, b: v < b, ")"), "le": (lambda v, b: v <= b, "]"),
          "max": (lambda v, b: v <= b, "]")}


def check_bounds(settings) -> None:
    """ValueError naming the first field of the dataclass ``settings`` whose
    value is outside the interval or choices its :func:`setting` declares
    (None passes: a field whose default is None means "chosen for you")."""
    for f in fields(settings):
        value = getattr(settings, f.name)
        if value is None:
            continue
        choices = f.metadata.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"{f.name} must be one of {', '.join(map(str, choices))}, "
                             f"got {value!r}")
        lower = [(b, holds, br) for k, (holds, br) in _LOWER.items()
                 if (b := f.metadata.get(k)) is not None]
        upper = [(b, holds, br) for k, (holds, br) in _UPPER.items()
                 if (b := f.metadata.get(k)) is not None]
        if all(holds(value, b) for b, holds, _ in lower + upper):
            continue
        lo = f"{lower[0][2]}{lower[0][0]:g}" if lower else "(-inf"
        hi = f"{upper[0][0]:g}{upper[0][2]}" if upper else "inf)"
        raise ValueError(f"{f.name} must be in {lo}, {hi}, got {value!r}")


@dataclass
class SolverSettings:
    """Contact solver and time integration settings: the keywords of the
    ``solver`` command, their defaults and documentation (one place). The
    integrator styles' own keywords are declared in their modules
    (:mod:`deckrun.solver.integrators`) and join these in the command."""

    name: str = setting("nlgs", "solver", choices=("nlgs",))
    tol: float = setting(1e-4, "NLGS convergence tolerance", engine="value", gt=0.0)
    theta: float = setting(0.5, "Moreau-Jean theta (dynamic integrator)", engine="value",
                           ge=0.5, le=1.0)
    norm: str = setting("quad", "NLGS convergence norm", engine="value",
                        choices=("quad", "maxm", "qm16"))
    max_sweeps: int = setting(10000, "NLGS sweep cap per contact solve (reported when hit)",
                              engine="value", min=1)
    check_every: int = setting(10, "check the NLGS convergence every k sweeps", engine="value",
                               min=1)
    relax: float = setting(1.0, "NLGS relaxation omega: < 1 under-, > 1 over-relaxed "
                           "(projected back onto the friction cone)", engine="value",
                           gt=0.0, le=1.9)
    anderson: int = setting(
        5, "NLGS Anderson acceleration: the number m of past sweeps mixed into each new "
           "iterate, the sweeps in the detection order (2-4x faster contact solves at "
           "N >= 100, the same compactions as plain NLGS within the seed spread: "
           "docs/speed_accuracy.md), or 0: plain NLGS, the contact order reshuffled every "
           "sweep (LMGC90's)", engine="value", min=0, max=20)
    penetration_tol: float = setting(
        1e-3, "NLGS: deepest end-of-step penetration a converged contact solve may leave, in "
              "mean diameters, checked besides tol (whose relative impulse change can be "
              "small long before a compressed packing is solved); 0: not checked",
        engine="diameters", ge=0.0)
    newton_tol: float = setting(1e-4, "Newton tolerance on the relative residual of each soft "
                                "body", engine="value", gt=0.0)
    newton_max: int = setting(20, "Newton iterations before the step is cut", engine="value",
                              min=1)
    newton_floor: float = setting(
        1e-11, "Newton: the smallest force scale of a body's residual, as a strain of its "
               "stiffest modulus lambda + 2 mu over its diameter (a body at rest, whose "
               "momentum scale is round-off, then converges; 1e5 above that round-off and "
               "below newton_tol for any reported pressure); 0: none", engine="value", ge=0.0, le=1e-6)
    detect_every: int = setting(1, "contact detection every N steps", engine="value", min=1,
                                max=1)
    alert: float = setting(0.05, "contact alert distance, in mean diameters", engine="diameters",
                           gt=0.0)
    adaptive: bool = setting(True, "dynamic integrator: redo a failed step at h/sqrt2, grow back "
                                   "by sqrt2 after grow_after good steps", engine="value")
    integrator: str = setting(
        "auto", "time integrator: dynamic (Moreau-Jean theta), quasistatic (backward Euler at "
                "load-increment steps), or auto: quasistatic while the strain-driven walls "
                "(compress, shear) load at an inertial number <= auto_inertial (1e-3), dynamic "
                "otherwise; the choices are "
                "the registered integrator styles")
    soften: str = setting(
        "contact", "when a soft particle gets its finite elements: contact (it moves as a "
                   "rigid body, with no FEM state, until another body or a wall comes within "
                   "reach of one step, then turns soft before that step) or start (every "
                   "soft particle is meshed from the first run)",
        choices=("contact", "start"))
    nlgs_parts: int = setting(
        2, "NLGS sweeps (point and block) split the packing into this many stripes whose "
           "contacts are updated at the same time, one core each, the contacts between "
           "stripes after them (a "
           "Gauss-Seidel order that depends on this, not on the number of cores; problems "
           "under 2000 contacts are swept whole); 1: one sequential sweep", engine="value",
        min=1, max=64)
    rotation_margin: float = setting(
        0.5, "the load-stiffness correction leaves a compressed soft body's rigid rotation "
             "this fraction of its dead-load stiffness, with a positive sign (the rigid "
             "rotation about the centre of mass is not exactly the tangent's eigenvector, "
             "overlap 0.997: the margin covers the rest)", engine="value", gt=0.0, le=2.0)
    nlgs_split_min: int = setting(
        2000, "NLGS: a contact problem with fewer contacts than this is swept whole, on one "
              "core, whatever nlgs_parts (a sweep of 2000 contacts takes ~0.3 ms, a parallel "
              "region tens of microseconds: N = 16 and most of N = 100 stay whole)",
        engine="value", min=0)

    contact_solve: str = setting(
        "auto", "contact solve of the soft steps: auto (blocks for a frictionless problem of "
                "a quasi-static step, nlgs otherwise: at N = 100 from jamming to P/E 0.3, one "
                "thread, the frictionless contact solves took 0.5-0.7x NLGS's time and stayed "
                "within 1e-4 in phi of blocks at tol 1e-5 up to P/E 0.1, where NLGS at tol "
                "1e-4 was 0.003-0.004 off on disks; at N = 500 alone on two threads they take "
                "NLGS's time, whose sweeps use both cores), nlgs (Gauss-Seidel to tol), newton (a "
                "semismooth Newton on the Alart-Curnier equations with sparse LU solves, exact "
                "to round-off; NLGS when its active sets do not settle) or hybrid (NLGS, "
                "finished by the Newton solve when it needs more than newton_after sweeps) or "
                "blocks (frictionless problems swept by blocks, one per pair of bodies, each "
                "solved exactly, the sweeps Anderson-mixed when anderson > 0, to block_tol; "
                "NLGS where there is friction); rigid steps always use NLGS",
        engine="value", choices=("auto", "nlgs", "newton", "hybrid", "blocks"))
    block_tol: float = setting(
        1e-3, "convergence tolerance of the block sweeps (contact_solve blocks, or auto on a "
              "frictionless quasi-static problem), on the norm of tol (a block is solved "
              "exactly, so the sweeps leave less error at a given tol than NLGS's: N = 100 "
              "frictionless compactions at 1e-3 stayed within 1e-4 in phi of block sweeps at "
              "1e-5 up to P/E 0.1; docs/speed_accuracy.md)", engine="value", gt=0.0)
    newton_after: int = setting(
        100, "contact_solve hybrid: NLGS sweeps after which an unconverged solve is "
             "finished by the Newton solve", engine="value", min=1)
    newton_set_max: int = setting(
        30, "contact_solve newton | hybrid: active sets (sparse LU solves) the Newton solve "
            "may try before it hands back to NLGS", engine="value", min=1)

    def engine_values(self, mean_diameter: float) -> dict:
        """The :class:`EngineSettings` keywords these settings give, lengths
        converted from mean diameters to m with ``mean_diameter`` (m)."""
        out = {}
        for f in fields(self):
            how = f.metadata.get("engine")
            if how == "value":
                out[f.name] = getattr(self, f.name)
            elif how == "diameters":
                out[f.name] = getattr(self, f.name) * mean_diameter
        return out


@dataclass(frozen=True)
class JamCriterion:
    """When ``prepare jam`` counts the rigid packing as jammed, and when it
    gives up; the ``prepare jam`` keywords of the same names are generated
    from these fields (``deckrun.commands.protocol``).

    Jammed is either of two tests (``deckrun.driver.protocol.jam``):

    * quiet: for ``settle_steps`` consecutive steps the kinetic energy
      KE / (N S <d>^2) < ``ke_tol`` and the walls' inertial number
      I_w = (|v_wall| / L) <d> sqrt(rho / S) < ``inertial_tol``;
    * stationary: over the last ``window`` steps the mean packing fraction
      of the window's second half differs from that of its first half by
      less than ``phi_tol`` (relative). A frictionless packing at jamming
      carries the isotropic stress but barely resists shear, and the two
      force-driven walls leave the box's aspect ratio free: the walls keep
      oscillating in antiphase (one in, the other out, the box area nearly
      constant; the work S dA of the wall forces nearly zero), kept up by
      the inexact contact solves (with plain NLGS, ``anderson 0``, the 16
      disks below became quiet after 1394 steps, the 14-gons not). Their
      speed crosses inertial_tol every few tens of steps (and the
      particles' kinetic energy may sit at ke_tol), so the quiet test never
      holds for settle_steps steps; the mean packing fraction stands
      still, which this test sees.

    Measured on N = 100 pentagons (``decks/in.pentagons``, seed 2026, mu
    0.4 and 0: quiet after 1052 and 2740 steps), 16 frictionless 44-gons
    (quiet after 1599), 20 frictionless disks jammed as circles, written to
    a packing file and read back (their mesh polygons; 10 of 11 seeds
    quiet after 326-1320 steps), and on three packings that never become
    quiet: 16 frictionless disks (92-triangle mesh polygons), 16
    frictionless 14-gons (the walls at I_w 1e-5 to 2e-4, period ~21
    steps, at most 9 and 19 quiet steps in a row in 6000 steps) and the
    11th read-back packing (box sides oscillating by 5.7e-4 in antiphase,
    the area by 4.6e-5, I_w ~1e-3, at most 3 quiet steps in a row in
    20000). At the defaults the stationary test ends the last three after
    1516, 1541 and 1269 steps and none of the others before the quiet test
    (the same steps and phi_0; on the pentagon decks the same restart
    arrays).
    """

    max_steps: int = setting(
        200000, "give up after this many rigid steps: the preparation stops with "
        "NotJammed (a NumericalFailure, exit status 3), the criterion values it reached "
        "in the message and the last state written (last_good_*.vtu, last_good.restart). "
        "200000 is 130-160x the steps the stationary test took on creeping frictionless "
        "near-disks (1269-1541) and 70-190x what N = 100 pentagons take to become quiet "
        "(1052, 2740): a preparation that has met neither test by then will not; at N = 20 "
        "it is ~10 min (103063 steps took 290 s)",
        min=1)
    ke_tol: float = setting(
        1e-6, "quiet test: the translational kinetic energy / (N S <d>^2) stays below "
        "this (and the walls' inertial number below inertial_tol) for settle_steps steps; "
        "1e-6 is a mean particle speed of ~1.6e-3 <d> per confinement time <d> sqrt(rho/S)",
        gt=0.0)
    inertial_tol: float = setting(
        1e-4, "quiet test: the walls' inertial number (|v_wall| / L) <d> sqrt(rho / S) "
        "stays below this: the paper's quasi-static bound (a force-driven wall keeps a "
        "creep of order the NLGS tolerance times the per-step velocity increment, so a "
        "much tighter bound is never met)", gt=0.0)
    settle_steps: int = setting(
        20, "quiet test: consecutive steps both ke_tol and inertial_tol must hold (one "
        "step below both happens in a creeping packing not yet jammed)", min=1)
    window: int = setting(
        1000, "stationary test: the steps over which the mean packing fraction must "
        "stand still (20 confinement times at the default step, ~50 periods of the "
        "walls' oscillation in frictionless near-disk packings, so that it averages "
        "out). A 500-step window fired before the quiet test on packings still "
        "compacting: N = 100 frictionless pentagons at phi_tol 1e-5 (step 2524 of "
        "2740), 16 frictionless 44-gons at 3e-6 (1477 of 1599)", min=10)
    phi_tol: float = setting(
        3e-6, "stationary test: jammed when the mean packing fraction of the window's "
        "second half differs from its first half's by less than this, relative: at the "
        "default window and step a mean wall inertial number of 1.5e-7, ~700x below "
        "inertial_tol. Measured over 1000 steps: the wall oscillation of jammed "
        "frictionless near-disks leaves 0.9-1.4e-7 (20-30x below); packings still "
        "compacting when they became quiet were at 1e-4 (N = 100 pentagons, mu 0), "
        "6e-2 (mu 0.4) and 7e-6 (16 frictionless 44-gons), so the stationary test does "
        "not end those before the quiet test does", gt=0.0)


@dataclass(frozen=True)
class FidelityPreset:
    """One ``fidelity`` preset: the values the fidelity knobs take where the
    deck names none (a ``mesh`` or ``solver`` keyword the deck gives wins).

    triangles, formulation: the reference mesh (MeshSettings); tol: NLGS
    tolerance (SolverSettings.tol); strain_scale: multiplies the
    quasi-static default strain step (1e-4, 4e-5 above mu = 0.4); doc: what
    it costs and errs, measured (docs/speed_accuracy.md, "The front").
    """

    name: str
    triangles: int
    formulation: str
    tol: float
    strain_scale: float
    doc: str

    def mesh_values(self) -> dict:
        return {"triangles": self.triangles, "formulation": self.formulation}

    def solver_values(self) -> dict:
        return {"tol": self.tol}


#: the ``fidelity`` presets, chosen from the measured speed/accuracy front
#: (benchmarks/fidelity_front.py, docs/speed_accuracy.md)
FIDELITY_PRESETS: dict[str, FidelityPreset] = {p.name: p for p in (
    FidelityPreset("fast", 24, "T3-ES", 1e-4, 1.0,
                   "T3-ES (T3-ANP with edge-smoothed shear), 24 triangles (a pentagon of 10 "
                   "boundary nodes, a disk an 11-gon), tol 1e-4, the default strain step: "
                   "0.41x the CPU of paper on 100 pentagons at mu 0.4 and 0.26x at mu 0, for "
                   "about twice paper's error in P/E (+62 / +52 % at P/E 0.01 / 0.03 at mu 0.4, "
                   "+70 / +32 % at mu 0, against T6-ANP 92 at a third of the step; paper: +32 / "
                   "+23 % and +33 / +14 %); phi at equal strain within 0.0004 of the reference. "
                   "On 100 disks 0.31-0.33x paper's CPU, 0.01-0.017 looser in phi at equal P/E "
                   "(an 11-gon jams as a polygon). At N = 500: 0.44-0.46x paper's wall time "
                   "(pentagons, mu 0.4); phi at P/E 0.3 that of paper without friction, "
                   "0.005-0.022 lower with it, so the fall of phi with mu is 2-3x paper's. For "
                   "exploring a scene, not for a figure's numbers"),
    FidelityPreset("paper", 92, "T3-ANP", 1e-4, 1.0,
                   "the paper's resolution and the defaults of every knob: T3-ANP "
                   "(locking-free), 92 triangles, tol 1e-4, the default strain step. It "
                   "over-predicts P/E by about a third near jamming: +32 / +23 % at P/E "
                   "0.01 / 0.03 on 100 pentagons at mu 0.4, +33 / +14 % at mu 0, +34-44 % on "
                   "16, against T6-ANP 92 at a third of the step, and packs 0.007-0.009 "
                   "looser in phi at equal P/E than T6-ANP 40 up to P/E 0.1; mesh "
                   "formulation T3-ES takes 40 % of that error away on the same mesh"),
    FidelityPreset("accurate", 92, "T6-ANP", 1e-4, 1.0,
                   "T6-ANP (quadratic, continuous linear dilatation), 92 triangles, tol "
                   "1e-4, the default strain step: within 0.2 % of T6-ANP 92 at a third of "
                   "the step and tol 1e-5 at P/E 0.01 on 100 pentagons (+1.8 / +8.1 % at 0.03, "
                   "mu 0 / 0.4), at 3-5x the CPU of paper; that reference lies a few per cent "
                   "above the continuum (docs/speed_accuracy.md, the converged reference)"),
)}


@dataclass
class ThermoSettings:
    """Thermo output: every ``every`` steps, these columns (THERMO_KEYWORDS)."""

    every: int = 100
    columns: tuple[str, ...] = DEFAULT_THERMO_COLUMNS


@dataclass
class DumpSpec:
    """A VTK dump series: kind particles/contacts/walls, every N steps, path
    stem; ``end``: also the state at the end of each run (and the last good
    state of a run stopped by a numerical failure), whatever ``every``."""

    kind: str
    every: int
    path: Path
    end: bool = True
    #: (thermo keyword, levels): also the first step of each run at which the
    #: quantity reaches each level from the side the run started on; None: none
    at: tuple | None = None
    #: particles in a periodic cell: also the ghost copies near its edges
    images: bool = False


@dataclass
class ComputeSpec:
    """A compute: id, style, every N steps, CSV path (or None), and the
    style's options (name -> value, as declared by the style in
    ``deckrun.analysis.registry``)."""

    id: str
    style: str
    every: int
    path: Path | None
    options: dict = field(default_factory=dict)


@dataclass
class Condition:
    """A ``run until`` condition: ``holds(thermo)`` is True when the run stops.

    text: the condition as written; names: thermo keywords it reads;
    holds: callable(mapping of thermo keyword -> float) -> bool.
    """

    text: str
    names: frozenset[str]
    holds: Callable[[Mapping[str, float]], bool]


@dataclass
class RunSettings:
    """Every setting of one run: what the deck's setting commands fill and
    the :class:`~deckrun.driver.scene.Scene` reads (it never calls back into
    the Simulation).

    output_dir: folder of every relative output path, thermo.csv, run.json;
    stdout: the thermo table's stream (None: sys.stdout); run_info: deck
    path, sha256 and -var values for run.json; user_shapes: grain shapes
    read by ``mesh read`` (name -> ``deckrun.mesh.user_shape.UserShape``);
    timestep: s, None: chosen from the stiffest body; gravity: m/s^2.
    """

    output_dir: Path = field(default_factory=lambda: Path("."))
    units: str = "si"
    seed: int = 0
    materials: dict[str, MaterialSpec] = field(default_factory=dict)
    user_shapes: dict = field(default_factory=dict)
    friction: FrictionSettings = field(default_factory=FrictionSettings)
    thermo_settings: ThermoSettings = field(default_factory=ThermoSettings)
    timestep: float | None = None
    gravity: tuple[float, float] = (0.0, 0.0)
    #: the ``fidelity`` preset (a FIDELITY_PRESETS name), None: the defaults
    fidelity: str | None = None
    #: the keywords the deck's latest ``mesh`` / ``solver`` line gave
    #: explicitly (``solver`` also those of the integrator styles): they
    #: win over the preset (:attr:`mesh_settings` and :attr:`solver_settings`
    #: are these over the preset over the defaults)
    mesh_given: dict = field(default_factory=dict)
    solver_given: dict = field(default_factory=dict)
    dumps: list[DumpSpec] = field(default_factory=list)
    computes: dict[str, ComputeSpec] = field(default_factory=dict)
    stdout: object = field(default=None, repr=False)
    run_info: dict = field(default_factory=dict)

    #: fields that say where outputs go in this process, not what the run is
    #: (restart files leave them out)
    RUNTIME_FIELDS = frozenset({"output_dir", "stdout"})

    def fidelity_preset(self) -> "FidelityPreset | None":
        """The FidelityPreset in force, or None."""
        return FIDELITY_PRESETS.get(self.fidelity) if self.fidelity else None

    @property
    def mesh_settings(self) -> MeshSettings:
        """The mesh settings in force (read-only, derived): the ``mesh``
        keywords given over the fidelity preset's over the defaults."""
        preset = self.fidelity_preset()
        return MeshSettings(**{**(preset.mesh_values() if preset else {}), **self.mesh_given})

    @property
    def solver_settings(self) -> SolverSettings:
        """The solver settings in force (read-only, derived): the ``solver``
        keywords given over the fidelity preset's over the defaults (the
        integrator styles' keywords are read by the styles,
        ``deckrun.solver.integrator.settings_for``)."""
        preset = self.fidelity_preset()
        own = SolverSettings.__dataclass_fields__
        given = {k: v for k, v in self.solver_given.items() if k in own}
        return SolverSettings(**{**(preset.solver_values() if preset else {}), **given})

    def user_shape(self, name: str):
        """The ``UserShape`` defined as ``name`` (DeckError when undefined)."""
        try:
            return self.user_shapes[name]
        except KeyError:
            raise DeckError(f"undefined mesh shape '{name}' (read it first with "
                            f"'mesh read FILE name {name}')") from None


#: a detected penetration deeper than this fraction of the smaller particle
#: diameter stops the run. The overlap is measured at the detection
#: configuration q_m = q_n + (1 - theta) h v_n, a prediction: with theta =
#: 0.5 the boundary nodes of a vibrating soft particle (speeds ~ strain x
#: c_p, metres per second at nu = 0.495) are extrapolated a few percent of d
#: into a neighbour although the end-of-step gap is non-negative, so a 2 %
#: guard stops healthy runs.
MAX_OVERLAP = 0.1


@dataclass
class EngineOnlySettings:
    """The engine settings no deck keyword sets (scripts, tests and the
    loading protocols set them); the rest of :class:`EngineSettings` comes
    from :class:`SolverSettings`."""

    h_min: float | None = setting(
        None, "smallest step, s; None: each integrator style's fraction of the step asked "
              "for (h_min_ratio, cut_min_ratio)", gt=0.0)
    cap_is_failure: bool = setting(
        True, "an NLGS solve reaching max_sweeps fails the attempt (with adaptive steps: "
              "cuts the step)")
    scramble: bool = setting(
        True, "plain NLGS (anderson 0) shuffles the contact order every sweep (seeded)")
    anderson_order: str = setting(
        "detection", "Anderson's sweep order: the detection order, or varied: each solve's "
                     "order the detection order cyclically shifted by a random offset and "
                     "reversed every other draw (the rigid preparation's: one fixed order "
                     "biases every solve alike, and 16 frictionless disks crept for 24950 "
                     "steps instead of jamming in 964)", choices=("detection", "varied"))
    seed: int = setting(2026, "seed of the NLGS shuffle", min=0)
    max_overlap: float | None = setting(
        MAX_OVERLAP, "fraction of the smaller particle diameter beyond which a detected "
                     "penetration raises NumericalFailure naming the pair; None: no guard",
        gt=0.0)
    recovery_speed: float | None = setting(
        None, "m/s; penetrations are removed at most at this speed (a gentle separation of "
              "initially overlapping particles); None: at once", gt=0.0)
    integrator: str = setting(
        "moreau_jean", "registry name of the integrator style that steps the engine "
                       "(deckrun.solver.integrator; the deck's auto|dynamic|quasistatic is "
                       "turned into one by the Scene)")


def _engine_fields() -> list:
    """The EngineSettings fields: SolverSettings' engine fields (lengths in m,
    default None: the deck's default fraction of the smallest diameter)
    then the engine-only ones."""
    out = []
    for f in fields(SolverSettings):
        how = f.metadata.get("engine")
        if how == "value":
            out.append((f.name, f.type, field(default=f.default, metadata=f.metadata)))
        elif how == "diameters":
            meta = dict(f.metadata, doc=f.metadata["doc"] + " (engine: m; None: the deck's "
                        "default fraction of the smallest diameter)")
            out.append((f.name, "float | None", field(default=None, metadata=meta)))
    out += [(f.name, f.type, field(default=f.default, metadata=f.metadata))
            for f in fields(EngineOnlySettings)]
    return out


def _validate_engine_settings(self):
    """ValueError naming the first setting out of its bounds (the
    integrator name is checked against the registry by the engine, which
    looks the style up)."""
    check_bounds(self)


#: Settings of the engine's time stepper and contact solver, in engine units
#: (generated: every field is declared once, in SolverSettings or
#: EngineOnlySettings, with its default, bounds and doc)
EngineSettings = make_dataclass(
    "EngineSettings", _engine_fields(), namespace={
        "validate": _validate_engine_settings,
        "__doc__": "Settings of the engine's time stepper and contact solver, in engine "
                   "units: the engine fields of SolverSettings (alert and penetration_tol "
                   "in m) and EngineOnlySettings, generated from their declarations.",
        "__module__": __name__})
