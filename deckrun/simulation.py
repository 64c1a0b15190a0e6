"""The Simulation: the state of one run and every operation a deck command
needs — also the Python API (``deckrun.simulation.Simulation``).

Settings (units, seed, materials, mesh, friction, solver, thermo, timestep,
gravity, dumps, computes) are plain dataclass attributes, set by the
``set_*``/``add_*`` methods and read by the engine.  Engine operations
(creating particles and walls, preparing, compressing, running, restarts)
are delegated to the Scene (``deckrun.study.scene``).  Nothing here parses
deck text: arguments arrive typed and validated.

Units are SI throughout (2D plane strain: forces per unit thickness, N/m;
stresses Pa; density kg/m^3).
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
    formulation (T3, T3-ANP, T6), minimum angle (degrees)."""

    triangles: int = 92
    element: str = "T3-ANP"
    min_angle: float = 20.0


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
              "(measured: frictional pentagons at mu = 0.8 need it for |dphi| <= 0.002, "
              "docs/speed_accuracy.md)", gt=0.0, le=0.01)
    qs_inertial: float = _setting(
        1e-3, "quasistatic: inertial number at which the inertia that regularises the steps "
              "is taken (density scaling when the loading is slower; forces, time and "
              "displacements stay physical)", gt=0.0, le=0.1)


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
class Simulation:
    """State and operations of one run.

    output_dir: folder for every relative output path, thermo.csv and the log.
    """

    output_dir: Path = field(default_factory=lambda: Path("."))
    units: str = "si"
    seed: int = 0
    materials: dict[str, MaterialSpec] = field(default_factory=dict)
    mesh_settings: MeshSettings = field(default_factory=MeshSettings)
    #: grain shapes read by ``mesh read`` (name -> deckrun.mesh.user_shape.UserShape)
    user_shapes: dict = field(default_factory=dict)
    friction: FrictionSettings = field(default_factory=FrictionSettings)
    solver_settings: SolverSettings = field(default_factory=SolverSettings)
    thermo_settings: ThermoSettings = field(default_factory=ThermoSettings)
    timestep: float | None = None          # s; None: chosen by the engine from the stiffest body
    gravity: tuple[float, float] = (0.0, 0.0)   # m/s^2
    dumps: list[DumpSpec] = field(default_factory=list)
    computes: dict[str, ComputeSpec] = field(default_factory=dict)
    stdout: object = field(default=None, repr=False)   # thermo table stream (None: sys.stdout)
    run_info: dict = field(default_factory=dict)   # deck path, sha256, -var values (run.json)
    _scene: object = field(default=None, repr=False)
    #: periodic / on-signal checkpoints (deckrun.io.checkpoint.Checkpointer), None: none
    checkpoint: object = field(default=None, repr=False)

    # ------------------------------------------------------------ settings

    def set_units(self, system: str) -> None:
        """Unit system; only ``si`` (m, kg, s, Pa)."""
        self.units = system

    def set_seed(self, seed: int) -> None:
        """Seed of every random choice (placement, orientations, NLGS order)."""
        self.seed = seed

    def add_material(self, name: str, model: str, E: float, nu: float, density: float) -> None:
        """Define (or redefine) material ``name``: E in Pa, nu in [0, 0.5), density in kg/m^3."""
        self.materials[name] = MaterialSpec(name, model, E, nu, density)

    def set_mesh(self, triangles: int, element: str, min_angle: float) -> None:
        """Reference mesh: target triangles per particle, element T3|T3-ANP|T6, min angle (deg)."""
        self.mesh_settings = MeshSettings(triangles, element, min_angle)

    def read_mesh(self, path: Path, name: str | None = None):
        """Read a grain shape from a 2D triangle mesh file (any format meshio
        reads), validate and normalise it (``deckrun.mesh.user_shape``) and
        define it as ``name`` (default: the file's stem) for ``shape="mesh"``.
        Returns the ``UserShape``; ``MeshError`` names what is wrong."""
        from deckrun.mesh.user_shape import read_user_shape

        shape = read_user_shape(path, name)
        self.add_user_shape(shape)
        return shape

    def add_user_shape(self, shape) -> None:
        """Define a ``UserShape`` under its name. Defining a name again with
        another shape is an error (particles of the old one may exist)."""
        old = self.user_shapes.get(shape.name)
        if old is not None and old.digest != shape.digest:
            raise DeckError(f"mesh read: the shape name '{shape.name}' is defined already "
                            f"(from '{old.source}'); give this mesh another name")
        if old is None:
            self.user_shapes[shape.name] = shape

    def set_friction(self, particle_particle: float, particle_wall: float) -> None:
        """Coulomb coefficients between particles and between particles and walls (-)."""
        self.friction = FrictionSettings(particle_particle, particle_wall)

    def set_solver(self, **settings) -> None:
        """Contact solver settings: keywords of :class:`SolverSettings` (which
        has the meaning and default of each); unnamed ones take their default."""
        self.solver_settings = SolverSettings(**settings)

    def set_thermo(self, every: int, columns: tuple[str, ...]) -> None:
        """Print and record the thermo columns every ``every`` steps."""
        self.thermo_settings = ThermoSettings(every, tuple(columns))

    def set_timestep(self, dt: float) -> None:
        """Time step h in s."""
        self.timestep = dt

    def set_gravity(self, gx: float, gy: float) -> None:
        """Body force per unit mass (m/s^2)."""
        self.gravity = (gx, gy)

    def add_dump(self, kind: str, every: int, path: Path) -> None:
        """Write a VTK series of ``kind`` (particles|contacts|walls) every N steps to ``path``."""
        self.dumps.append(DumpSpec(kind, every, Path(path)))

    def add_compute(self, id: str, style: str, every: int, path: Path | None,
                    options: Mapping | None = None) -> None:
        """Register compute ``id`` of ``style``, written to CSV ``path`` every N
        steps, evaluated with the style's ``options`` (defaults for the rest)."""
        self.computes[id] = ComputeSpec(id, style, every, path, dict(options or {}))

    # ------------------------------------------------------------ engine

    @property
    def scene(self):
        """The engine side (:class:`deckrun.study.scene.Scene`), created on first use."""
        if self._scene is None:
            from deckrun.study.scene import Scene
            self._scene = Scene(self)
        return self._scene

    def create_particles(self, count: int, shape: str, sides: int | None, diameter: float,
                         spread: tuple[float, float], material: str,
                         phi_init: float | None, mesh: str | None = None) -> None:
        """Place ``count`` particles (disk, regular polygon with ``sides``, or
        ``mesh``: the user shape named ``mesh``, see ``read_mesh``)
        of mean diameter ``diameter`` (m), diameters uniform in
        [spread[0], spread[1]] * diameter, randomly in a square box at packing
        fraction ``phi_init`` (None: 0.5, loosened in steps of 0.05 down to
        0.2 when the placement fails), of ``material``. They start rigid
        and become soft when the run needs them (after ``prepare jam``, or at
        the first ``run``)."""
        import numpy as np

        from deckrun.geometry import random_packing

        # without phi_init, start at 0.5 and loosen until the placement
        # succeeds (a few particles in a small box cannot reach 0.5)
        targets = [phi_init] if phi_init is not None else [0.5, 0.45, 0.4, 0.35, 0.3, 0.25, 0.2]
        unit_area = None
        if shape == "mesh":
            # circumcircles are placed: a user shape's area, not a disk's, sets phi
            unit_area = self.user_shape(mesh).area
        for k, phi in enumerate(targets):
            rng = np.random.default_rng(self.seed)
            try:
                packing = random_packing(count, shape="disk" if shape == "mesh" else shape,
                                         n_sides=sides or 0,
                                         mean_diameter=diameter, spread=tuple(spread),
                                         phi_target=phi, rng=rng, unit_area=unit_area)
                break
            except (ValueError, RuntimeError) as err:
                if k == len(targets) - 1:
                    raise DeckError(f"particles create: could not place {count} particles "
                                    f"at packing fraction {phi:g} ({err}); give a lower "
                                    f"phi_init") from None
        self.scene.add_packing(packing, material, mesh=mesh if shape == "mesh" else None)

    def user_shape(self, name: str):
        """The ``UserShape`` defined as ``name`` (DeckError when undefined)."""
        try:
            return self.user_shapes[name]
        except KeyError:
            raise DeckError(f"undefined mesh shape '{name}' (read it first with "
                            f"'mesh read FILE name {name}')") from None

    def read_particles(self, path: Path, material: str) -> None:
        """Read a packing (CSV of x, y, diameter, angle, shape per particle,
        plus the box; format in ``deckrun.geometry.packing_csv``)."""
        from deckrun.geometry import read_packing_csv

        self.scene.add_packing(read_packing_csv(path), material)

    def add_particle(self, shape: str, sides: int | None, x: float, y: float, diameter: float,
                     angle: float, material: str, rigid: bool | None,
                     velocity: tuple[float, float], mesh: str | None = None) -> None:
        """Add one particle at (x, y) m, circumdiameter m, angle rad, velocity m/s;
        rigid None: rigid when the material is ``rigid``; shape ``"mesh"``:
        the user shape named ``mesh`` (x, y its area centroid)."""
        if shape == "mesh":
            self.user_shape(mesh)
        self.scene.add_particle(shape, sides, x, y, diameter, angle, material, rigid, velocity,
                                mesh=mesh if shape == "mesh" else None)

    def add_box_walls(self) -> None:
        """Four frictionless walls around the particles' box (left, right, bottom, top)."""
        self.scene.add_box_walls()

    def add_wall(self, x1: float, y1: float, x2: float, y2: float,
                 velocity: tuple[float, float] | None, force: float | None) -> None:
        """A rigid line wall from (x1, y1) to (x2, y2) m, driven by a velocity
        (m/s) or a normal force (N/m), or fixed when neither is given. The
        particles are on its left, seen from (x1, y1) towards (x2, y2)."""
        self.scene.add_wall(x1, y1, x2, y2, velocity, force)

    def prepare_jam(self, stress: float, max_steps: int, ke_tol: float,
                    step: float | None = None) -> None:
        """Rigid isotropic compaction under wall stress ``stress`` (Pa) to the
        jammed state (kinetic energy per particle / (stress d^2) < ke_tol),
        then the particles become soft; records L0 and phi_0. ``step``: the
        rigid step as a fraction of <d> sqrt(rho/S) (None: the default)."""
        jam = self.scene.prepare_jam(stress, max_steps, ke_tol, step)
        print(f"jammed after {jam.steps} rigid steps: phi_0 = {jam.phi0:.4f}, "
              f"L0 = {jam.L0:.6g} m", file=self.stdout)

    def compress_isotropic(self, inertial: float | None, velocity: float | None) -> None:
        """Move the four walls inward: at v = I0 L0 / (<d> sqrt(rho / S)) for
        inertial number I0, or at ``velocity`` m/s."""
        self.scene.compress_isotropic(inertial, velocity)

    def run(self, steps: int) -> None:
        """Advance ``steps`` time steps."""
        self.scene.run(steps=steps)

    def run_until(self, condition: Condition, max_steps: int) -> None:
        """Advance until ``condition`` holds (checked every step) or
        ``max_steps`` steps have passed (then NumericalFailure)."""
        self.scene.run(condition=condition, max_steps=max_steps)

    def write_restart(self, path: Path) -> None:
        """Write everything needed to continue bit-for-bit to ``path``
        (format: ``deckrun.io.restart``, docs/restart.md)."""
        from deckrun.io.restart import write_restart
        write_restart(self, path)

    def read_restart(self, path: Path) -> None:
        """Restore the state written by ``write_restart`` (or a checkpoint)."""
        from deckrun.io.restart import read_restart
        read_restart(self, path)

    def set_checkpoints(self, every: int, path: Path, keep: int = 2, interpreter=None) -> None:
        """Write a checkpoint every ``every`` steps (0: only when stopped by a
        signal) to ``PATH_000012345.restart``, keeping the newest ``keep``
        (``deckrun.io.checkpoint``); ``interpreter`` locates them in the deck."""
        from deckrun.io.checkpoint import Checkpointer
        if self.checkpoint is None:
            self.checkpoint = Checkpointer(self, interpreter)
        elif interpreter is not None and self.checkpoint.interpreter is None:
            self.checkpoint.interpreter = interpreter
        self.checkpoint.configure(every, path, keep)

    def thermo_value(self, name: str) -> float:
        """Current value of thermo keyword ``name`` (used by expressions)."""
        scene = self.scene
        if scene.output is None:
            scene.make_reference()
        return scene.output.values([name])[name]
