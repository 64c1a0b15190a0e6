"""Every settings and spec dataclass of a run, in one leaf module.

* the deck-level settings (:class:`SolverSettings`, :class:`MeshSettings`,
  :class:`FrictionSettings`, :class:`ThermoSettings`, the material, dump and
  compute specs): what the deck commands set; the ``solver`` command's
  keywords, defaults, bounds and docs are generated from
  :class:`SolverSettings`'s fields (``deckrun.commands.settings``);
* :class:`RunSettings`: all of them for one run, what the
  :class:`~deckrun.run.scene.Scene` is built from (a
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

from dataclasses import dataclass, field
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
    "phi_initial": ("packing fraction with the particles' initial (undeformed) areas", ""),
    "P": ("pressure from the wall forces", "Pa"),
    "P_stress": ("pressure tr(sigma)/2 from the granular stress tensor", "Pa"),
    "PE": ("reduced pressure P / E", ""),
    "Z": ("coordination (2 N_pp + N_pw) / N_p over non-rattlers", ""),
    "Z_pp": ("particle-particle coordination 2 N_pp / N_p", ""),
    "gamma": ("participation number Gamma = <f>^2 / <f^2> of the normal forces", ""),
    "R": ("mean circularity < 4 pi V_i / a_i^2 >", ""),
    "theta": ("mean rearrangement angle / pi (0 affine, 0.5 random)", ""),
    "eps": ("volumetric strain ln(phi / phi_0)", ""),
    "eps_l": ("mean local strain < ln(l / l_0) > over pair branch vectors", ""),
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
    formulation (T3, T3-ANP, T6), minimum angle (degrees), and the boundary
    node count of a mesh graded toward the boundary (None: uniform)."""

    triangles: int = 92
    formulation: str = "T3-ANP"
    min_angle: float = 20.0
    boundary: int | None = None


@dataclass
class FrictionSettings:
    """Coulomb friction coefficients (-)."""

    particle_particle: float = 0.0
    particle_wall: float = 0.0


def _setting(default, doc, **constraints):
    """A settings field whose deck keyword is generated from it: ``doc``, the
    bounds (gt, ge, le, min) or ``choices`` go to the command schema
    (``deckrun.commands.settings``), so a default lives here only."""
    return field(default=default, metadata=dict(doc=doc, **constraints))


@dataclass
class SolverSettings:
    """Contact solver and time integration settings: the keywords of the
    ``solver`` command, their defaults and documentation (one place)."""

    name: str = _setting("nlgs", "solver", choices=("nlgs",))
    tol: float = _setting(1e-4, "NLGS convergence tolerance", gt=0.0)
    theta: float = _setting(0.5, "Moreau-Jean theta (dynamic integrator)", ge=0.5, le=1.0)
    norm: str = _setting("quad", "NLGS convergence norm", choices=("quad", "maxm", "qm16"))
    max_sweeps: int = _setting(10000, "NLGS sweep cap per contact solve (reported when hit)", min=1)
    check_every: int = _setting(10, "check the NLGS convergence every k sweeps", min=1)
    relax: float = _setting(1.0, "NLGS relaxation omega: < 1 under-, > 1 over-relaxed "
                            "(projected back onto the friction cone)", gt=0.0, le=1.9)
    anderson: int = _setting(
        5, "NLGS Anderson acceleration: the number m of past sweeps mixed into each new "
           "iterate, the sweeps in the detection order (2-4x faster contact solves at "
           "N >= 100, the same compactions to issue 9's agreement targets: "
           "docs/speed_accuracy.md), or 0: plain NLGS, the contact order reshuffled every "
           "sweep", min=0, max=20)
    penetration_tol: float = _setting(
        1e-3, "NLGS: deepest end-of-step penetration a converged contact solve may leave, in "
              "mean diameters, checked besides tol (whose relative impulse change can be "
              "small long before a compressed packing is solved); 0: not checked", ge=0.0)
    newton_tol: float = _setting(1e-4, "Newton tolerance on the relative residual of each soft body",
                                 gt=0.0)
    newton_max: int = _setting(20, "Newton iterations before the step is cut", min=1)
    detect_every: int = _setting(1, "contact detection every N steps", min=1)
    alert: float = _setting(0.05, "contact alert distance, in mean diameters", gt=0.0)
    adaptive: bool = _setting(True, "dynamic integrator: redo a failed step at h/sqrt2, grow back "
                                    "by sqrt2 after 10 good steps")
    integrator: str = _setting(
        "auto", "time integrator: dynamic (Moreau-Jean theta), quasistatic (backward Euler at "
                "load-increment steps), or auto: quasistatic while the walls compress at an "
                "inertial number <= 1e-3, dynamic otherwise",
        choices=("auto", "dynamic", "quasistatic"))
    strain_step: float | None = _setting(
        None, "quasistatic: box strain per step (relative change of the box side), the load "
              "increment; default 1e-4, or 3e-5 when the particle friction is above 0.4 "
              "(what each costs and errs: docs/speed_accuracy.md)", gt=0.0, le=0.01)
    soften: str = _setting(
        "contact", "when a soft particle gets its finite elements: contact (it moves as a "
                   "rigid body, with no FEM state, until another body or a wall comes within "
                   "reach of one step, then turns soft before that step) or start (every "
                   "soft particle is meshed from the first run)",
        choices=("contact", "start"))
    tangent_reuse: float = _setting(
        1e-2, "quasistatic: a particle keeps its K_eff factorisation of an earlier step for a "
              "step's first Newton iteration while the diagonal of its K_eff changed by at "
              "most this (relative; a modified Newton step, the same end state to "
              "newton_tol; docs/speed_accuracy.md); 0: factorised again every step", ge=0.0, le=0.5)
    nlgs_parts: int = _setting(
        2, "NLGS sweeps split the packing into this many stripes whose contacts are updated "
           "at the same time, one core each, the contacts between stripes after them (a "
           "Gauss-Seidel order that depends on this, not on the number of cores; problems "
           "under 2000 contacts are swept whole); 1: one sequential sweep", min=1, max=64)
    qs_inertial: float = _setting(
        1e-3, "quasistatic: inertial number at which the inertia that regularises the steps "
              "is taken (density scaling when the loading is slower; forces, time and "
              "displacements stay physical)", gt=0.0, le=0.1)


@dataclass(frozen=True)
class FidelityPreset:
    """One ``fidelity`` preset: the values the fidelity knobs take where the
    deck names none (a ``mesh`` or ``solver`` keyword the deck gives wins).

    triangles, formulation: the reference mesh (MeshSettings); tol: NLGS
    tolerance (SolverSettings.tol); strain_scale: multiplies the
    quasi-static default strain step (1e-4, 3e-5 above mu = 0.4); doc: what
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
    FidelityPreset("fast", 92, "T3-ANP", 1e-4, 3.0,
                   "T3-ANP, 92 triangles, tol 1e-4, 3x the quasi-static strain step: 0.6x "
                   "the CPU of paper for 16 pentagons (measured with plain NLGS); 100 "
                   "pentagons at mu 0.4 from particles create to P/E 0.3 no cheaper than "
                   "paper (224 s against 218 s, both with the Anderson NLGS: 3x the sweeps "
                   "per step); slower for frictionless disks"),
    FidelityPreset("paper", 92, "T3-ANP", 1e-4, 1.0,
                   "the paper's resolution: T3-ANP (locking-free), 92 triangles, tol 1e-4, "
                   "the default strain step (the defaults of every knob)"),
    FidelityPreset("accurate", 92, "T6-ANP", 1e-4, 1.0,
                   "T6-ANP (quadratic, continuous linear dilatation), 92 triangles, tol "
                   "1e-4, the default strain step"),
)}


@dataclass
class ThermoSettings:
    """Thermo output: every ``every`` steps, these columns (THERMO_KEYWORDS)."""

    every: int = 100
    columns: tuple[str, ...] = DEFAULT_THERMO_COLUMNS


@dataclass
class DumpSpec:
    """A VTK dump series: kind particles/contacts/walls, every N steps, path stem."""

    kind: str
    every: int
    path: Path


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
    the :class:`~deckrun.run.scene.Scene` reads (it never calls back into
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
    mesh_settings: MeshSettings = field(default_factory=MeshSettings)
    user_shapes: dict = field(default_factory=dict)
    friction: FrictionSettings = field(default_factory=FrictionSettings)
    solver_settings: SolverSettings = field(default_factory=SolverSettings)
    thermo_settings: ThermoSettings = field(default_factory=ThermoSettings)
    timestep: float | None = None
    gravity: tuple[float, float] = (0.0, 0.0)
    #: the ``fidelity`` preset (a FIDELITY_PRESETS name), None: the defaults
    fidelity: str | None = None
    #: the keywords the deck's latest ``mesh`` / ``solver`` line gave
    #: explicitly: they win over the preset (mesh_settings and
    #: solver_settings are these over the preset over the defaults)
    mesh_given: dict = field(default_factory=dict)
    solver_given: dict = field(default_factory=dict)
    dumps: list[DumpSpec] = field(default_factory=list)
    computes: dict[str, ComputeSpec] = field(default_factory=dict)
    stdout: object = field(default=None, repr=False)
    run_info: dict = field(default_factory=dict)

    #: fields that say where outputs go in this process, not what the run is
    #: (restart files leave them out)
    RUNTIME_FIELDS = frozenset({"output_dir", "stdout"})

    def user_shape(self, name: str):
        """The ``UserShape`` defined as ``name`` (DeckError when undefined)."""
        try:
            return self.user_shapes[name]
        except KeyError:
            raise DeckError(f"undefined mesh shape '{name}' (read it first with "
                            f"'mesh read FILE name {name}')") from None


def _deck_default(name: str):
    """The default of :class:`SolverSettings` field ``name`` (the engine's
    default for the same setting)."""
    return SolverSettings.__dataclass_fields__[name].default


def _deck_bound(name: str, bound: str):
    return SolverSettings.__dataclass_fields__[name].metadata[bound]


#: a detected penetration deeper than this fraction of the smaller particle
#: diameter stops the run. The overlap is measured at the detection
#: configuration q_m = q_n + (1 - theta) h v_n, a prediction: with theta =
#: 0.5 the boundary nodes of a vibrating soft particle (speeds ~ strain x
#: c_p, metres per second at nu = 0.495) are extrapolated a few percent of d
#: into a neighbour although the end-of-step gap is non-negative, so a 2 %
#: guard stops healthy runs.
MAX_OVERLAP = 0.1


@dataclass
class EngineSettings:
    """Settings of the engine's time stepper and contact solver, in engine
    units. Fields shared with :class:`SolverSettings` (their meaning is
    documented there) take its defaults.

    norm : NLGS convergence norm, a :class:`SolverSettings` ``norm`` choice.
    alert : detection alert distance, m (None: ``SolverSettings.alert``'s
        default fraction of the smallest particle diameter).
    penetration_tol : NLGS penetration test, m (None: the default fraction
        of the smallest diameter, as for alert; 0: not checked).
    grow_after : with ``adaptive``, good steps before h grows by sqrt 2 (up
        to the requested h); ``h_min`` (s) stops the cutting (default the
        requested h / 1000).
    cap_is_failure : with ``adaptive``, a sweep-cap hit also cuts the step.
    scramble, seed : shuffle the contact order every sweep (seeded), for plain
        NLGS (anderson 0); Anderson sweeps in the detection order.
    anderson_order : "detection" (Anderson's sweeps in the detection order)
        or "varied": each solve's order the detection order cyclically
        shifted by a random offset and reversed every other draw (with
        ``scramble``; :func:`deckrun.solver.nlgs_kernels.vary_order`). The
        rigid preparation's: a fixed order biases every solve's error the
        same way, and 16 frictionless disks, their solves meeting tol at
        the first check, crept for 24950 steps instead of jamming (964 with
        the order varied, plain NLGS 899).
    max_overlap : fraction of the smaller particle diameter (see
        MAX_OVERLAP) beyond which a detected penetration raises
        NumericalFailure naming the pair; None: no guard.
    recovery_speed : m/s or None; when set, penetrations are removed at
        most at this speed (gap term clipped to -recovery_speed), a gentle
        separation of initially overlapping particles.
    integrator : name of the engine time integrator
        (:mod:`deckrun.solver.integrator` registry): "moreau_jean"
        (dynamics) or "quasistatic" (backward Euler whose step is a load
        increment; theta is 1 whatever ``theta`` says). The deck's
        ``integrator`` (auto|dynamic|quasistatic) is a policy the Scene
        turns into one of these.
    """

    theta: float = _deck_default("theta")
    tol: float = _deck_default("tol")
    norm: str = _deck_default("norm")
    max_sweeps: int = _deck_default("max_sweeps")
    check_every: int = _deck_default("check_every")
    relax: float = _deck_default("relax")
    anderson: int = _deck_default("anderson")
    newton_tol: float = _deck_default("newton_tol")
    newton_max: int = _deck_default("newton_max")
    detect_every: int = _deck_default("detect_every")
    tangent_reuse: float = _deck_default("tangent_reuse")
    nlgs_parts: int = _deck_default("nlgs_parts")
    alert: float | None = None
    penetration_tol: float | None = None
    adaptive: bool = _deck_default("adaptive")
    grow_after: int = 10
    h_min: float | None = None
    cap_is_failure: bool = True
    scramble: bool = True
    anderson_order: str = "detection"
    seed: int = 2026
    max_overlap: float | None = MAX_OVERLAP
    recovery_speed: float | None = None
    integrator: str = "moreau_jean"

    def validate(self):
        """ValueError naming the first setting out of its range."""
        from deckrun.solver.integrator import integrator_names

        norms = _deck_bound("norm", "choices")
        if not _deck_bound("theta", "ge") <= self.theta <= _deck_bound("theta", "le"):
            raise ValueError(f"theta must be in [0.5, 1], got {self.theta}")
        if self.norm not in norms:
            raise ValueError(f"norm must be one of {', '.join(norms)}, got {self.norm!r}")
        if not 0.0 < self.relax <= _deck_bound("relax", "le"):
            raise ValueError(f"relax must be in (0, {_deck_bound('relax', 'le')}], "
                             f"got {self.relax}")
        if self.tol <= 0 or self.max_sweeps < 1 or self.check_every < 1 or self.newton_max < 1:
            raise ValueError("tol > 0, max_sweeps >= 1, check_every >= 1, newton_max >= 1 needed")
        if self.integrator not in integrator_names():
            raise ValueError(f"integrator must be one of {', '.join(integrator_names())}, "
                             f"got {self.integrator!r}")
        if self.anderson_order not in ("detection", "varied"):
            raise ValueError(f"anderson_order must be detection or varied, got "
                             f"{self.anderson_order!r}")
        if self.detect_every != 1:
            raise ValueError("detect_every other than 1 is not supported yet")
        if not 1 <= self.nlgs_parts <= _deck_bound("nlgs_parts", "max"):
            raise ValueError(f"nlgs_parts must be in [1, {_deck_bound('nlgs_parts', 'max')}], "
                             f"got {self.nlgs_parts}")
        if not 0.0 <= self.tangent_reuse <= _deck_bound("tangent_reuse", "le"):
            raise ValueError(f"tangent_reuse must be in [0, {_deck_bound('tangent_reuse', 'le')}], "
                             f"got {self.tangent_reuse}")
