"""The Simulation: the state of one run and every operation a deck command
needs — also the Python API (``deckrun.simulation.Simulation``).

Settings (units, seed, materials, mesh, friction, solver, thermo, timestep,
gravity, dumps, computes) are the dataclass fields of
:class:`deckrun.settings.RunSettings`, set by the ``set_*``/``add_*``
methods.  Engine operations (creating particles and walls, preparing,
compressing, running, restarts) are delegated to the Scene
(``deckrun.driver.scene``), which is built from those settings and knows
nothing of the Simulation.  Nothing here parses deck text: arguments arrive
typed and validated.

Units are SI throughout (2D plane strain: forces per unit thickness, N/m;
stresses Pa; density kg/m^3).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from deckrun.errors import DeckError, NumericalFailure
from deckrun.driver.protocol import (JAM_ANDERSON, JAM_INERTIAL_TOL, JAM_PHI_TOL,
                                     JAM_SETTLE_STEPS, JAM_WINDOW)
# the settings dataclasses live in deckrun.settings; the names stay importable here
from deckrun.settings import (  # noqa: F401
    DEFAULT_THERMO_COLUMNS, FIDELITY_PRESETS, THERMO_DESCRIPTIONS, THERMO_KEYWORDS, ComputeSpec,
    Condition, DumpSpec, FrictionSettings, MaterialSpec, MeshSettings, RunSettings,
    SolverSettings, ThermoSettings)


@dataclass
class Simulation(RunSettings):
    """State and operations of one run: the settings (the fields of
    :class:`~deckrun.settings.RunSettings`, set by the ``set_*``/``add_*``
    methods) and the Scene built from them on first use.
    """

    _scene: object = field(default=None, repr=False)
    #: periodic / on-signal checkpoints (deckrun.io.checkpoint.Checkpointer), None: none
    checkpoint: object = field(default=None, repr=False)
    #: the run's share of the cores, read after each step
    #: (deckrun.driver.thread_share.ThreadShare), None: numba's own count
    thread_share: object = field(default=None, repr=False)
    #: steps already done of the next run (set by resume_run, taken by run / run_until)
    _resumed_steps: int = field(default=0, repr=False)
    #: and its progress (a checkpoint's ProgressHistory, or None)
    _resumed_progress: object = field(default=None, repr=False)
    #: particles create requests not placed yet (deckrun.geometry.create_batch), and
    #: the seed at the first of them
    _pending_creates: list = field(default_factory=list, repr=False)
    _pending_seed: int = field(default=0, repr=False)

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

    def set_mesh(self, triangles: int | None = None, formulation: str | None = None,
                 min_angle: float | None = None, boundary: int | None = None) -> None:
        """Reference mesh: target triangles per particle, element formulation
        T3|T3-ANP|T6|T6-ANP, min angle (deg), boundary nodes of a graded mesh (None:
        uniform). A value left None takes the ``fidelity`` preset's, else the
        default (MeshSettings)."""
        given = dict(triangles=triangles, formulation=formulation, min_angle=min_angle,
                     boundary=boundary)
        self.mesh_given = {k: v for k, v in given.items() if v is not None}

    def set_fidelity(self, name: str) -> None:
        """Fidelity preset ``name`` (FIDELITY_PRESETS: fast, paper, accurate):
        the values the mesh and solver knobs take where the deck's ``mesh`` /
        ``solver`` lines name none, before or after this call."""
        if name not in FIDELITY_PRESETS:
            raise DeckError(f"fidelity: unknown preset '{name}' "
                            f"(one of {', '.join(FIDELITY_PRESETS)})")
        self.fidelity = name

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
        """Contact solver settings: keywords of :class:`SolverSettings` and of
        the integrator styles' settings (each declares the meaning and
        default of its own); unnamed ones take the ``fidelity`` preset's
        value, else their default."""
        from deckrun.solver.integrator_styles import settings_fields

        known = set(SolverSettings.__dataclass_fields__) | {f.name for _, f in settings_fields()}
        unknown = set(settings) - known
        if unknown:
            raise TypeError(f"set_solver: unknown settings {sorted(unknown)}")
        self.solver_given = dict(settings)

    def set_thermo(self, every: int, columns: tuple[str, ...]) -> None:
        """Print and record the thermo columns every ``every`` steps."""
        self.thermo_settings = ThermoSettings(every, tuple(columns))

    def set_timestep(self, dt: float) -> None:
        """Time step h in s."""
        self.timestep = dt

    def set_gravity(self, gx: float, gy: float) -> None:
        """Body force per unit mass (m/s^2)."""
        self.gravity = (gx, gy)

    def add_dump(self, kind: str, every: int, path: Path, end: bool = True,
                 at: tuple | None = None, images: bool = False) -> None:
        """Write a VTK series of ``kind`` (a dump style of ``deckrun.driver.dumps``:
        particles|contacts|walls) every N steps to ``path``, and (``end``)
        the state at the end of every run and the last good state on a failure;
        ``at`` = (thermo keyword, levels): also the first step of each run at
        which that quantity reaches each level; ``images``: particles in a
        periodic cell, also the copies across its edges."""
        from deckrun.driver.dumps import dump_style_names

        if kind not in dump_style_names():
            raise DeckError(f"unknown dump kind '{kind}' (known: {', '.join(dump_style_names())})")
        if images and kind != "particles":
            raise DeckError(f"dump {kind}: 'images' is for particle dumps")
        if at is not None:
            at = (str(at[0]), tuple(float(v) for v in at[1]))
        self.dumps.append(DumpSpec(kind, every, Path(path), end=end, at=at, images=bool(images)))

    def add_compute(self, id: str, style: str, every: int, path: Path | None,
                    options: Mapping | None = None) -> None:
        """Register compute ``id`` of ``style``, written to CSV ``path`` every N
        steps, evaluated with the style's ``options`` (defaults for the rest)."""
        self.computes[id] = ComputeSpec(id, style, every, path, dict(options or {}))

    # ------------------------------------------------------------ engine

    @property
    def scene(self):
        """The engine side (:class:`deckrun.driver.scene.Scene`), created on first use."""
        if self._scene is None:
            from deckrun.driver.scene import Scene
            self.adopt_scene(Scene(self))
        if self._pending_creates:
            self.place_pending_particles()
        return self._scene

    @property
    def current_scene(self):
        """The Scene if one exists (None before the first engine operation;
        particles asked for by ``create_particles`` are not placed by
        asking)."""
        return self._scene

    def adopt_scene(self, scene) -> None:
        """Make ``scene`` (built from this Simulation's settings, or restored
        from a restart; None: none) the one this Simulation runs, with the
        checkpoints called after each of its steps."""
        self._scene = scene
        if scene is not None:
            scene.after_step = self._after_step

    def _after_step(self, scene, done: int, total) -> None:
        if self.thread_share is not None:      # a sweep's cores, shared out anew
            self.thread_share.poll()
        if self.checkpoint is not None:        # restart every N, Ctrl-C
            self.checkpoint.after_step(scene, done, total)

    def create_particles(self, count: int, shape: str, sides: int | None, diameter: float,
                         spread: tuple[float, float] = (1.0, 1.0), material: str = "",
                         phi_init: float | None = None, mesh: str | None = None,
                         sizes=None, rigid_fraction: tuple | None = None,
                         error_at=None) -> None:
        """Ask for ``count`` particles (disk, regular polygon with ``sides``, or
        ``mesh``: the user shape named ``mesh``, see ``read_mesh``) of
        ``material``, placed at random without overlap.

        ``sizes``: their :class:`~deckrun.geometry.size_distribution.SizeDistribution`
        relative to ``diameter`` (m); None: uniform in [spread[0],
        spread[1]] * diameter. ``rigid_fraction`` (F, material name):
        round(F count) of them, at random, get that rigid material instead.
        The particles of consecutive calls are placed together when the
        scene is next needed, in one box at the batch's packing fraction
        (the lowest ``phi_init`` given; None: 0.5, loosened in steps of 0.05
        down to 0.2 when the placement fails), none overlapping another
        (``deckrun.geometry.create_batch``). They start rigid and become
        soft when the run needs them: all of them after ``prepare jam``;
        otherwise each at its first contact (``solver soften contact``, the
        default) or all at the first ``run`` (``soften start``); particles
        of a ``rigid`` material stay rigid and are never meshed.
        ``error_at(message) -> DeckError``: the error of a placement that
        fails, at the deck line that asked (None: a plain DeckError)."""
        from deckrun.geometry.create_batch import CreateRequest
        from deckrun.geometry.size_distribution import spread as uniform_spread

        for name in (material,) + (() if rigid_fraction is None else (rigid_fraction[1],)):
            if name not in self.materials:
                raise DeckError(f"particles create: material '{name}' is not defined "
                                f"(define it with 'material')")
        if rigid_fraction is not None:
            fraction, rigid_material = rigid_fraction
            if self.materials[rigid_material].model != "rigid":
                raise DeckError(f"particles create: rigid_fraction takes a rigid material; "
                                f"'{rigid_material}' is {self.materials[rigid_material].model}")
            rigid_fraction = (float(fraction), str(rigid_material))
        unit_area = None
        if shape == "mesh":
            # circumcircles are placed: a user shape's area, not a disk's, sets phi
            unit_area = self.user_shape(mesh).area
        if sizes is None:
            sizes = uniform_spread(*spread)
        if not self._pending_creates:
            self._pending_seed = self.seed
        self._pending_creates.append(CreateRequest(
            int(count), shape, float(diameter), sizes, material, sides=int(sides or 0),
            phi_init=phi_init, mesh=mesh or "", unit_area=unit_area,
            rigid_fraction=rigid_fraction, error_at=error_at))

    def place_pending_particles(self) -> None:
        """Place the particles asked for by the ``create_particles`` calls
        since the last placement (nothing when there are none); called
        whenever the Scene is needed."""
        import numpy as np

        from deckrun.geometry.create_batch import batch_phi_tries, place_batch

        if not self._pending_creates:
            return
        requests, self._pending_creates = self._pending_creates, []
        scene = self.scene
        below = scene.box if scene.particles else None
        tries = batch_phi_tries(requests)
        count = sum(r.count for r in requests)
        for k, phi in enumerate(tries):
            rng = np.random.default_rng(self._pending_seed)
            try:
                packing, materials = place_batch(requests, rng, phi, below)
                break
            except (ValueError, RuntimeError) as err:
                if k == len(tries) - 1:
                    message = (f"particles create: could not place {count} particles "
                               f"at packing fraction {phi:g} ({err}); give a lower phi_init")
                    # the line that set the batch's phi_init, else the last one
                    where = min((r for r in requests if r.phi_init is not None),
                                key=lambda r: r.phi_init, default=requests[-1])
                    raise (where.error_at(message) if where.error_at is not None
                           else DeckError(message)) from None
        scene.add_packing(packing, requests[0].material, materials=materials)

    def read_particles(self, path: Path, material: str) -> None:
        """Read a packing (CSV of x, y, diameter, angle, shape per particle,
        plus the box; format in ``deckrun.geometry.packing_csv``). A row of
        shape ``mesh NAME`` is the user shape NAME (``read_mesh``), placed
        as ``add_particle`` places it; an undefined NAME is a DeckError at
        its row."""
        from deckrun.geometry import read_packing_csv

        self.scene.add_packing(read_packing_csv(path, mesh_names=self.user_shapes), material)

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

    def add_periodic_cell(self) -> None:
        """Make the particles' box a biperiodic cell (no walls)."""
        self.scene.add_periodic_cell()

    def add_wall(self, x1: float, y1: float, x2: float, y2: float,
                 velocity: tuple[float, float] | None, force: float | None) -> None:
        """A rigid line wall from (x1, y1) to (x2, y2) m, driven by a velocity
        (m/s) or a normal force (N/m), or fixed when neither is given. The
        particles are on its left, seen from (x1, y1) towards (x2, y2)."""
        self.scene.add_wall(x1, y1, x2, y2, velocity, force)

    def prepare_jam(self, stress: float, max_steps: int, ke_tol: float,
                    step: float | None = None, anderson: int = JAM_ANDERSON,
                    inertial_tol: float = JAM_INERTIAL_TOL,
                    settle_steps: int = JAM_SETTLE_STEPS, window: int = JAM_WINDOW,
                    phi_tol: float = JAM_PHI_TOL) -> None:
        """Rigid isotropic compaction under wall stress ``stress`` (Pa) to the
        jammed state, then the particles become soft; records L0 and phi_0.
        ``step``: the rigid step as a fraction of <d> sqrt(rho/S) (None: the
        default); ``anderson``: the preparation's NLGS Anderson memory (0:
        plain). Jammed once the kinetic energy per particle / (stress d^2)
        is below ke_tol and the walls' inertial number below
        ``inertial_tol`` for ``settle_steps`` steps, or once the mean
        packing fraction changed by less than ``phi_tol`` over ``window``
        steps (:class:`deckrun.settings.JamCriterion`). Neither within
        ``max_steps`` steps (or any other NumericalFailure of the
        preparation): the state it stopped in is dumped (``last_good_*.vtu``)
        and written as ``last_good.restart`` in the output folder (read it
        back to go on from there), then the error goes up, naming both."""
        try:
            jam = self.scene.prepare_jam(stress, max_steps, ke_tol, step, anderson, inertial_tol,
                                         settle_steps, window, phi_tol)
        except NumericalFailure as err:
            path = self._write_last_good_restart()
            raise type(err)(f"{err} [restart written to {path}]") from None
        how = "" if jam.criterion != "stationary" else \
            f" (mean packing fraction stationary over {window} steps)"
        print(f"jammed after {jam.steps} rigid steps: phi_0 = {jam.phi0:.4f}, "
              f"L0 = {jam.L0:.6g} m{how}", file=self.stdout)

    def _write_last_good_restart(self) -> str:
        """``last_good.restart`` in the output folder, the state as it is
        (a preparation that stopped); returns its path, or why it could not
        be written (the error being reported matters more)."""
        path = Path(self.output_dir) / "last_good.restart"
        try:
            self.write_restart(path)
        except Exception as exc:
            return f"(could not write: {exc})"
        return str(path)

    def compress_isotropic(self, inertial: float | None, velocity: float | None) -> None:
        """Move the four walls inward: at v = I0 L0 / (<d> sqrt(rho / S)) for
        inertial number I0, or at ``velocity`` m/s."""
        self.scene.compress_isotropic(inertial, velocity)

    def shear_biaxial(self, inertial: float | None, velocity: float | None,
                      lateral_stress: float | None = None, window: float | None = None,
                      qp_tol: float | None = None, phi_tol: float | None = None) -> None:
        """Biaxial shear: the bottom and top walls approach, each at v = I0 H0
        / (2 <d> sqrt(rho / sigma_3)) for the inertial number I0 of the axial
        strain rate, or at ``velocity`` m/s; the right wall is driven by
        sigma_3 x the current box height, the left one fixed. sigma_3 =
        ``lateral_stress`` Pa (None: the wall pressure when the shear starts,
        else the preparation stress). ``window`` (axial strain), ``qp_tol``,
        ``phi_tol``: the residual-state test (None: its defaults,
        ``deckrun.driver.shear``)."""
        self.scene.shear_biaxial(inertial, velocity, lateral_stress, window, qp_tol, phi_tol)

    def shear_simple(self, inertial: float | None, velocity: float | None,
                     pressure: float | None = None, window: float | None = None,
                     qp_tol: float | None = None, phi_tol: float | None = None) -> None:
        """Simple shear of the periodic cell at constant normal stress: a2
        tilts at the shear rate gamma_dot = I0 / (<d> sqrt(rho / p)) (or
        its top edge moves at ``velocity`` m/s), the cell's height is
        driven by ``pressure`` Pa (None: the cell's P when the shear starts,
        else the preparation stress). ``window`` (shear strain), ``qp_tol``
        (of tau/p), ``phi_tol``: the residual-state test (None: its defaults)."""
        self.scene.shear_simple(inertial, velocity, pressure, window, qp_tol, phi_tol)

    def run(self, steps: int) -> None:
        """Advance ``steps`` time steps (fewer after :meth:`resume_run`)."""
        done, progress = self._take_resumed_steps()
        self.scene.run(steps=steps - done, steps_before=done, resumed_progress=progress)

    def run_until(self, condition: Condition, max_steps: int) -> None:
        """Advance until ``condition`` holds (checked every step) or
        ``max_steps`` steps have passed (then NumericalFailure; fewer after
        :meth:`resume_run`)."""
        done, progress = self._take_resumed_steps()
        self.scene.run(condition=condition, max_steps=max_steps - done, steps_before=done,
                       resumed_progress=progress)

    def resume_run(self, steps_done: int, progress=None) -> None:
        """The next :meth:`run` / :meth:`run_until` continues one that
        stopped after ``steps_done`` of its steps (``deckrun --resume`` from
        a checkpoint inside a ``run``): it takes only the steps left, and
        its progress bar goes on from ``progress`` (the checkpoint's
        :class:`~deckrun.driver.eta.ProgressHistory`; None: from the
        steps done alone)."""
        self._resumed_steps = int(steps_done)
        self._resumed_progress = progress

    def _take_resumed_steps(self):
        """(steps done, ProgressHistory or None) of the run being resumed, once."""
        done, self._resumed_steps = self._resumed_steps, 0
        progress, self._resumed_progress = self._resumed_progress, None
        return done, progress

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

    def state(self):
        """The current state as numpy arrays (:class:`deckrun.driver.state.State`:
        particle centres, velocities, diameters, areas, the mesh nodes of
        each soft particle, the contacts of the last step, the walls, and
        the values of the ``thermo`` columns now). Particles of pending
        ``particles create`` lines are placed first (as the next engine
        command would place them, so the answer is the same); nothing else
        changes. Before any engine command it is the state of an empty
        scene."""
        from deckrun.driver.state import empty_state, scene_state

        self.place_pending_particles()
        scene = self.current_scene
        if scene is None:
            return empty_state()
        return scene_state(scene, self.thermo_settings.columns)

    def thermo_values(self, names=None) -> dict:
        """Thermo keyword -> value now for ``names`` (None: every keyword,
        ``THERMO_KEYWORDS``); NaN where undefined. Places pending particles
        and changes nothing else (see :meth:`state`)."""
        names = THERMO_KEYWORDS if names is None else tuple(names)
        self.place_pending_particles()
        scene = self.current_scene
        if scene is None or not scene.particles:
            return {n: float("nan") for n in names}
        _, output = scene.reference_now()
        return {k: v if isinstance(v, int) else float(v)
                for k, v in output.values(names).items()}

    def thermo_value(self, name: str) -> float:
        """Current value of thermo keyword ``name`` (used by expressions)."""
        scene = self.scene
        if scene.output is None or len(scene.ref.diameter) != len(scene.particles):
            # no run yet, or particles added since the last one (as a run does)
            scene.make_reference()
        return scene.output.values([name])[name]
