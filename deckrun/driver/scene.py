"""The run driver: particles, walls, the loading protocol and the run loop,
built from a run's (already validated) settings.

A :class:`Scene` owns one :class:`~deckrun.solver.engine.Engine`, the list
of particles it was given, the analysis reference state and the outputs.
It reads a :class:`~deckrun.settings.RunSettings` and nothing else of the
caller; ``Simulation`` methods delegate here, so that the Python API and the
deck do exactly the same thing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deckrun.analysis.network import bearing_particle_pairs
from deckrun.errors import DeckError, NumericalFailure
from deckrun.driver import observe, protocol, terminal
from deckrun.driver.outputs import Progress, RunOutput
from deckrun.driver.terminal import StatusLine
from deckrun.solver.integrator_styles import integrator_names, resolve, settings_for
from deckrun.solver.records import StepStats

#: NLGS norm names of restarts written before the engine used the deck's words
_LEGACY_NORMS = {"Quad": "quad", "Maxm": "maxm", "QM/16": "qm16"}
#: rigid preparation step, as a fraction of the confinement time <d> sqrt(rho/S)
RIGID_STEP_FRACTION = 0.02


def _step_stats(values):
    """A StepStats holding ``values`` (restart files store its attributes;
    attributes this version does not know are kept too)."""
    stats = StepStats()
    stats.__dict__.update(values)
    return stats


@dataclass
class Particle:
    """One particle as the user described it: shape "disk"|"polygon"|"mesh",
    n_sides (0 for disks and meshes), circumdiameter (m), angle (rad),
    material name, rigid (stays rigid for the whole run), mesh (the user
    shape's name for shape "mesh", see ``Simulation.read_mesh``)."""

    shape: str
    n_sides: int
    diameter: float
    angle: float
    material: str
    rigid: bool
    mesh: str = ""


class JamProgress:
    """Progress of ``prepare jam`` on stderr: the step, the scaled kinetic
    energy and the walls' inertial number against their thresholds. On a
    terminal, one line redrawn in place every second
    (:class:`deckrun.driver.terminal.StatusLine`: no leftover characters, cut
    to the terminal's width); to a file or pipe, a plain line every 10 s.
    ``width``: the terminal's columns (default: asked from the stream)."""

    def __init__(self, stream, ke_tol, inertial_tol, width=None):
        import sys

        self.stream = stream if stream is not None else sys.stderr
        self.line = StatusLine(self.stream, width)
        self.tty = self.line.tty
        self.ke_tol, self.inertial_tol = ke_tol, inertial_tol
        self.every_s = 1.0 if self.tty else 10.0
        self.t0 = self.t_last = time.perf_counter()

    def text(self, k, stats, kinetic, inertial, elapsed, state=None):
        """The line of step k. With the loop's ``state``
        (:class:`deckrun.driver.protocol.JamState`) it also says how far each
        test is: the values shown are one step's, and the quiet test needs
        settle_steps of them in a row, the stationary one a whole window."""
        line = (f"prepare jam: step {k}, {elapsed:.0f} s, kinetic {kinetic:.2e} "
                f"(jammed below {self.ke_tol:g}), wall I {inertial:.2e} (below "
                f"{self.inertial_tol:g})")
        if state is not None:
            drift = "-" if math.isnan(state.drift) else f"{state.drift:.1e}"
            line += (f", quiet {state.quiet} of {state.settle_steps} steps (longest "
                     f"{state.longest_quiet}), phi drift {drift} (below {state.phi_tol:g})")
        return line + f", NLGS sweeps {stats.sweeps}"

    def __call__(self, k, stats, kinetic, inertial, state=None):
        now = time.perf_counter()
        if now - self.t_last < self.every_s:
            return
        self.t_last = now
        line = self.text(k, stats, kinetic, inertial, now - self.t0, state)
        if self.tty:
            self.line.draw(line)
        else:
            self.stream.write(line + "\n")
            self.stream.flush()

    def close(self):
        """Blank the line (terminal) before what follows the preparation."""
        self.line.clear()


class Scene:
    """Engine, particles and outputs of one run (see module docstring)."""

    def __init__(self, settings):
        """``settings``: the run's :class:`~deckrun.settings.RunSettings`
        (read when each operation runs, so later setting commands apply)."""
        from deckrun.solver.engine import Engine

        self.settings = settings
        self.engine = Engine(seed=int(settings.seed))
        #: called as ``after_step(scene, steps_done, steps_total)`` after
        #: every step of a run (the Simulation's checkpoints), None: nothing
        self.after_step = None
        self.particles: list[Particle] = []
        self.box = None               # (xmin, xmax, ymin, ymax) of created packings, m
        self.box_walls = None         # engine wall indices left, right, bottom, top
        self.jam = None               # protocol.JamResult once prepared
        self.jam_loop = None          # protocol.JamState while prepare jam runs
        self.run_progress = None      # the running run's Progress (checkpoints store it)
        self.stress = None            # preparation stress S, Pa
        self.ref = None
        self.output = None
        self.configured = False
        self.jam_Z = None             # Z of the rigid jammed network (before softening)
        self.jam_Z_pp = None          # its particle-particle coordination Z_pp
        self.jam_Z_Nc = None          # and its 2 N_c / N_p
        # inward speed of the strain-driven walls (`compress`: all four, `shear`:
        # the axial two), m/s, and the loading's inertial number I0 (given or
        # implied): what the integrator styles' ``suits`` and step size read
        self.compression_speed = None
        self.compression_inertial = None
        self.shear = None             # deckrun.driver.shear.BiaxialShear while shearing

    # ------------------------------------------------------------ restart
    #: attributes that are not state: the settings (stored by the restart
    #: writer on their own), the engine (stored through its store and
    #: solver_state), open outputs and the step hook
    _NOT_STATE = ("settings", "engine", "output", "after_step", "run_progress")

    def __getstate__(self):
        """The Scene as data (restart files, ``deckrun.io.restart``; also pickle).

        ``{"attributes": every Scene field but settings/engine/output/after_step,
        "engine": {"settings": the engine's EngineSettings by field,
        "store": the BodyStore, "solver_state": engine.solver_state()},
        "output": None or {"history": (phi, P) lists, "last_output_step",
        "thermo_started"}}``. Nothing is copied or changed: the values are
        the live objects, which the restart writer stores.
        """
        import dataclasses

        engine = self.engine
        out = self.output
        return {
            "attributes": {k: v for k, v in self.__dict__.items() if k not in self._NOT_STATE},
            "engine": {"settings": {f.name: getattr(engine.settings, f.name)
                                    for f in dataclasses.fields(engine.settings)},
                       "store": engine.store,
                       "solver_state": engine.solver_state(),
                       # the last step's stats: the next thermo row's dt and NLGS columns
                       "last_stats": None if engine.last_stats is None
                       else dict(vars(engine.last_stats))},
            "output": None if out is None else out.output_state(),
        }

    def __setstate__(self, state):
        """Rebuild from :meth:`__getstate__`'s dict: a new Engine with the
        stored settings (fields this version does not know are ignored),
        body store and solver state. ``attach`` then binds the settings."""
        import dataclasses

        from deckrun.solver.engine import Engine

        self.jam_loop = None          # restarts written before it was a field
        self.run_progress = None
        self.jam_Z_pp = None
        self.jam_Z_Nc = None
        self.shear = None
        self.__dict__.update(state["attributes"])
        self.settings = None
        self.after_step = None
        self.output = None
        saved = state["engine"]
        engine = Engine()
        known = {f.name for f in dataclasses.fields(engine.settings)}
        settings = {k: v for k, v in saved["settings"].items() if k in known}
        if "norm" in settings:
            settings["norm"] = _LEGACY_NORMS.get(settings["norm"], settings["norm"])
        engine.configure(**settings)
        engine.store = saved["store"]
        engine.load_solver_state(saved["solver_state"])
        stats = saved.get("last_stats")
        if stats is not None:
            engine.last_stats = _step_stats(stats)
        self.engine = engine
        self._restored_output = state.get("output")

    def _share_restored_meshes(self):
        """Give each restored soft group the process's own reference mesh
        when it holds the same arrays (particles added later join their
        group, as in the run that wrote the restart: groups are matched by
        mesh identity). Only meshes already in memory or in the disk cache
        are looked up; no mesh is generated here."""
        from deckrun.mesh import cache

        m = self.settings.mesh_settings
        for grp in self.engine.store.groups:
            mesh = grp.mesh
            if mesh.shape == "mesh":      # user shapes: rebuilt from settings.user_shapes
                continue
            shape = "disk" if mesh.shape == "disk" else "polygon"
            args = (shape, mesh.n_sides or 5, m.triangles, mesh.element_type)
            try:
                key = cache.mesh_key(*args, min_angle=m.min_angle, boundary_nodes=m.boundary)
                if key not in cache._memory and not (cache.cache_dir() / f"{key}.npz").exists():
                    continue
                own = cache.reference_mesh(*args, min_angle=m.min_angle, boundary_nodes=m.boundary)
            except Exception:          # another mesh layout: keep the restored arrays
                continue
            if own is not mesh and own.element_type == mesh.element_type and all(
                    np.array_equal(getattr(own, a), getattr(mesh, a))
                    for a in ("nodes", "elements", "boundary", "corners")):
                old = {id(v): k for k, v in vars(mesh).items()}
                for name, value in list(vars(grp).items()):
                    if id(value) in old and value is getattr(mesh, old[id(value)]):
                        setattr(grp, name, getattr(own, old[id(value)]))   # shared arrays stay shared
                grp.mesh = own

    def attach(self, settings, resume=None):
        """Bind a restored Scene to the run's settings and reopen its outputs.

        ``read_restart`` (``resume`` None): thermo.csv is appended to, after
        dropping its rows later than the restart's step; dump series (.pvd)
        and scalar compute CSVs of the restored settings continue, cut back
        to the restart's time and step. ``deckrun --resume`` (``resume``:
        the checkpoint's position, see ``deckrun.io.checkpoint``): the
        append-only CSVs are cut back to their exact size at the checkpoint
        and the output state (last output step, thermo started) is the
        checkpoint's, so the continued run writes what the uninterrupted
        one would have (:meth:`RunOutput.resume`).
        """
        self.settings = settings
        saved = self.__dict__.pop("_restored_output", None)
        self._share_restored_meshes()
        if self.ref is None:
            return
        self.output = RunOutput(settings, self.engine, self.ref, stream=settings.stdout)
        self.output.resume(saved, None if resume is None else (resume.get("file_sizes") or {}))

    # ------------------------------------------------------------ settings
    def material(self, name):
        from deckrun.fem.material import Material

        spec = self.settings.materials.get(name)
        if spec is None:
            raise DeckError(f"material '{name}' is not defined (define it with 'material')")
        return Material(spec.model, spec.E, spec.nu, spec.density)

    def mean_diameter(self):
        return float(np.mean([p.diameter for p in self.particles])) if self.particles else 1.0

    def configure(self):
        """Push the run's solver, friction and gravity settings into the
        engine, and each integrator style's settings into its style."""
        s = self.settings.solver_settings
        try:
            self.engine.configure(**s.engine_values(self.mean_diameter()),
                                  seed=int(self.settings.seed), integrator=self.integrator_name())
            for name in integrator_names():
                self.engine.configure_integrator(name, settings_for(name, self.settings.solver_given))
        except ValueError as err:
            raise DeckError(f"solver: {err}") from None
        f = self.settings.friction
        self.engine.set_friction(f.particle_particle, f.particle_wall)
        self.engine.set_gravity(self.settings.gravity)
        self.configured = True

    def integrator_name(self):
        """The integrator style for the next run: the ``solver integrator``
        setting, ``auto`` resolved by the styles' ``suits``
        (:func:`deckrun.solver.integrator.resolve`)."""
        return resolve(self.settings.solver_settings.integrator, self)

    def box_side(self):
        """The smaller side of the box walls' current box, or the periodic
        cell's smaller width, m (None: neither)."""
        if self.engine.cell is not None:
            return float(self.engine.cell.heights.min())
        if self.box_walls is None:
            return None
        box = protocol.box_of(self.engine, self.box_walls)
        return float(min(box[1] - box[0], box[3] - box[2]))

    # ------------------------------------------------------------ particles
    def _add_rigid(self, p: Particle, centre, velocity=(0.0, 0.0)):
        rho = self.settings.materials[p.material].density
        if p.shape == "disk":
            gid = self.engine.add_rigid_disk(centre, 0.5 * p.diameter, rho, velocity=velocity)
        elif p.shape == "mesh":
            # the grain's outline in its own frame at angle p.angle, so that
            # make_soft places the mesh (centroid, circumdiameter, angle) on it
            outline = p.diameter * self.settings.user_shape(p.mesh).boundary_points
            gid = self.engine.store.add_rigid("polygon", centre, p.angle, rho, vertices=outline,
                                              velocity=(velocity[0], velocity[1], 0.0))
        else:
            gid = self.engine.add_rigid_polygon(centre, rho, n_sides=p.n_sides,
                                                diameter=p.diameter, angle=p.angle,
                                                velocity=velocity)
        self.particles.append(p)
        return gid

    def _grow_box(self, box):
        """Extend the scene's box (xmin, xmax, ymin, ymax), m, to cover ``box``."""
        b = np.asarray(box, float)
        if self.box is None:
            self.box = b
        else:
            self.box = np.concatenate([np.minimum(self.box[[0, 2]], b[[0, 2]]),
                                       np.maximum(self.box[[1, 3]], b[[1, 3]])])[[0, 2, 1, 3]]

    def add_packing(self, packing, material, mesh=None, materials=None):
        """Add every particle of a geometry.Packing as a rigid body (they
        become soft when the run needs them soft, unless their material is
        ``rigid``: then they stay rigid, never meshed); ``mesh``: every
        particle is the user shape of that name (the packing placed its
        circumcircles), else each of the packing's ``meshes`` that is not
        empty; ``materials``: each particle's material name (None: all
        ``material``)."""
        if materials is None:
            materials = (material,) * packing.n
        for name in dict.fromkeys(materials):
            self.material(name)        # fails early on an unknown material
        rigid = {name: self.settings.materials[name].model == "rigid"
                 for name in dict.fromkeys(materials)}
        for c, d, a, ns, name, mat in zip(packing.centres, packing.diameters, packing.angles,
                                          packing.n_sides, packing.meshes, materials):
            name = mesh or name
            shape = "mesh" if name else "disk" if ns == 0 else "polygon"
            self._add_rigid(Particle(shape, int(ns), float(d), float(a), mat, rigid[mat],
                                     name), c)
        self._grow_box(packing.box)

    def add_particle(self, shape, n_sides, x, y, diameter, angle, material, rigid, velocity,
                     mesh=None):
        """One particle at (x, y); a soft one is meshed now with ``soften
        start``, at its first contact with ``soften contact``."""
        self.material(material)
        model_rigid = self.settings.materials[material].model == "rigid"
        rigid = model_rigid if rigid is None else bool(rigid)
        if not rigid and model_rigid:
            raise DeckError(f"particle add: material '{material}' is rigid; give a "
                            f"linear or neohookean material for a soft particle")
        p = Particle(shape, int(n_sides or 0), float(diameter), float(angle), material, rigid,
                     mesh or "")
        gid = self._add_rigid(p, (x, y), velocity)
        r = 0.5 * p.diameter          # `walls box` then encloses every particle added so far
        self._grow_box((x - r, x + r, y - r, y + r))
        if not rigid and self.settings.solver_settings.soften == "start":
            self._soften([gid])
        return gid

    def mesh_for(self, p: Particle):
        from deckrun.fem.formulations import formulation
        from deckrun.mesh import reference_mesh

        m = self.settings.mesh_settings
        element = formulation(m.formulation).mesh_element_type
        if p.shape == "mesh":
            from deckrun.mesh.user_shape import user_reference_mesh
            return user_reference_mesh(self.settings.user_shape(p.mesh), element)
        return reference_mesh("disk" if p.shape == "disk" else "polygon", p.n_sides or 5,
                              n_elements=m.triangles, element_type=element, min_angle=m.min_angle,
                              boundary_nodes=m.boundary)

    def _soften(self, ids):
        """Turn the rigid particles ``ids`` into soft bodies (mesh + material).
        Their reference areas become the meshed ones (a meshed disk is a
        polygon, slightly smaller than the rigid disk)."""
        groups = {}
        for gid in ids:
            p = self.particles[gid]
            groups.setdefault((p.shape, p.n_sides, p.mesh, p.material), []).append(gid)
        for (shape, n_sides, _, material), members in groups.items():
            mesh = self.mesh_for(self.particles[members[0]])
            self.engine.make_soft(members, mesh, self.material(material),
                                  self.settings.mesh_settings.formulation)
        self._reference_areas_of(ids)

    def _reference_areas_of(self, ids):
        """The particles ``ids`` changed shape: their reference (undeformed)
        areas become their current ones (nothing before the reference exists)."""
        if self.ref is not None and len(self.ref.area_initial) == self.engine.nbody:
            ids = np.asarray(ids, np.int64)
            self.ref.area_initial[ids] = self.engine.particle_summary().area[ids]

    def pending_soft(self):
        """Particles that will be soft but are still rigid (global indices)."""
        from deckrun.solver.bodies import RIGID

        kind = self.engine.store.kind
        return [g for g, p in enumerate(self.particles) if not p.rigid and kind[g] == RIGID]

    def _disks_as_their_meshes(self):
        """A disk that will turn soft moves, until then, as the rigid polygon
        of its mesh boundary (a meshed disk is a polygon, 0.7 % smaller than
        the circle at 92 triangles): the contacts it makes before and after
        it softens see one shape, and its area does not change when it
        does. Used by ``soften contact`` and by ``prepare jam``."""
        st = self.engine.store
        ids = [g for g in self.pending_soft() if self.particles[g].shape == "disk"
               and st.rigid.shape[st.local[g]] == 0]
        outlines = []
        for g in ids:
            mesh = self.mesh_for(self.particles[g])
            outlines.append(self.particles[g].diameter * np.asarray(mesh.nodes)[mesh.boundary])
        if ids:
            self.engine.reshape_rigid(ids, outlines)
            self._reference_areas_of(ids)

    def soften_touched(self, h):
        """``solver soften contact``: make soft, before a step of h seconds,
        the pending particles that another body or a wall can reach in it:
        within the alert distance plus twice the distance the fastest point
        of the scene covers in h. Returns how many are still pending."""
        pending = self.pending_soft()
        if not pending:
            return 0
        reach = self.engine.alert() + 2.0 * h * self.engine.max_speed()
        near = np.intersect1d(pending, self.engine.bodies_within(reach))
        if near.size:
            self._soften(near.tolist())
        return len(pending) - int(near.size)

    def soften_all(self):
        """Make every particle that is not declared rigid soft (once)."""
        ids = self.pending_soft()
        if ids:
            self._soften(ids)

    # ------------------------------------------------------------ walls
    def add_box_walls(self):
        if self.box is None:
            raise DeckError("walls box: no particles yet; create particles first (they define the box)")
        if self.engine.cell is not None:
            raise DeckError("walls box: the scene is a periodic cell ('walls periodic'); "
                            "a cell has no walls")
        if self.box_walls is not None:
            raise DeckError("walls box: the box walls exist already")
        self.box_walls = protocol.make_box(self.engine, self.box)

    def add_periodic_cell(self):
        """``walls periodic``: the box the particles were created in (the one
        ``walls box`` would use) becomes a biperiodic cell
        (:mod:`deckrun.solver.cell`)."""
        from deckrun.solver.cell import PeriodicCell

        if self.box is None:
            raise DeckError("walls periodic: no particles yet; create particles first "
                            "(they define the cell)")
        if self.engine.cell is not None:
            raise DeckError("walls periodic: the periodic cell exists already")
        if self.box_walls is not None or self.engine.store.walls:
            raise DeckError("walls periodic: the scene has walls already ('walls box' or "
                            "'wall add'); a periodic cell has none")
        xmin, xmax, ymin, ymax = map(float, self.box)
        cell = PeriodicCell.box(xmin, ymin, xmax, ymax)
        d_max = max(p.diameter for p in self.particles)
        why = cell.size_problem(d_max)
        if why is not None:
            raise DeckError(f"walls periodic: {why}")
        self.engine.set_cell(cell)

    def add_wall(self, x1, y1, x2, y2, velocity, force):
        if self.engine.cell is not None:
            raise DeckError("wall add: the scene is a periodic cell ('walls periodic'); "
                            "a cell has no walls")
        a, b = np.array([x1, y1], float), np.array([x2, y2], float)
        e = b - a
        length = float(np.hypot(*e))
        if length == 0:
            raise DeckError("wall add: the two end points coincide")
        # the normal points to the left of a -> b (bodies are on that side)
        normal = np.array([-e[1], e[0]]) / length
        if force is not None:
            rho = max((m.density for m in self.settings.materials.values()), default=1000.0)
            mass = rho * length * self.mean_diameter()
            return self.engine.add_force_wall(a, b, normal, force, mass)
        return self.engine.add_wall(a, b, normal, velocity or (0.0, 0.0))

    # ------------------------------------------------------------ reference
    def soft_E(self):
        """E (Pa) that PE = P/E refers to: the first soft particle's material,
        else (an all-rigid scene) the first particle's material's E."""
        specs = [self.settings.materials[p.material] for p in self.particles]
        for spec in specs:
            if spec.model != "rigid":
                return float(spec.E)
        return float(specs[0].E) if specs else float("nan")

    def _new_reference(self, phi_jam=float("nan")):
        """The analysis reference of the current state (areas and centres now)."""
        summary = self.engine.particle_summary()
        return observe.Reference(
            diameter=np.array([p.diameter for p in self.particles]),
            n_sides=np.array([p.n_sides for p in self.particles], np.int64),
            rigid=self.rigid_flags(),
            area_initial=summary.area.copy(), centre_jam=summary.centroid.copy(),
            phi_jam=phi_jam, E=self.soft_E(), box_walls=self.box_walls,
            box_shear=(np.full(4, np.nan) if self.shear is None or self.shear.box0 is None
                       else self.shear.box0.copy()),
            cell_lattice_jam=(np.full((2, 2), np.nan) if self.engine.cell is None
                              else self.engine.cell.lattice))

    def rigid_flags(self):
        """(N,) bool: the particles rigid for the whole run; empty when none is
        (the analysis Reference's ``rigid``)."""
        flags = np.array([p.rigid for p in self.particles], bool).reshape(-1)
        return flags if flags.any() else np.zeros(0, bool)

    def make_reference(self, phi_jam=float("nan")):
        self.ref = self._new_reference(phi_jam)
        self.output = RunOutput(self.settings, self.engine, self.ref, stream=self.settings.stdout)

    def reference_now(self):
        """(Reference, RunOutput) that measure the current state: the run's
        own when they cover every particle, else ones made for this call
        only and not kept (a later run still takes its reference when it
        starts, as it would had nobody asked)."""
        if self.ref is not None and self.output is not None \
                and len(self.ref.diameter) == len(self.particles):
            return self.ref, self.output
        ref = self._new_reference()
        output = RunOutput(self.settings, self.engine, ref, stream=self.settings.stdout)
        output.last_stats = self.engine.last_stats
        return ref, output

    # ------------------------------------------------------------ protocol
    def default_timestep(self, soft, rigid_fraction=None):
        """Default step (s) when the deck sets none.

        Rigid stage: ``rigid_fraction`` (default RIGID_STEP_FRACTION) of the
        confinement time <d> sqrt(rho/S).
        Soft stage: the shear-wave transit time of one element of the
        particle with the smallest ones, min_p d_p / (sqrt(n_e,p) c_s),
        c_s = sqrt(mu/rho), n_e,p the elements of p's mesh (``mesh
        triangles``, or a user shape's own count); for a graded mesh
        (``mesh ... boundary M``) shrunk to its boundary spacing where that
        is finer than the uniform element size
        (``gmsh_mesher.graded_size_ratio``).
        Measured on the regression scenes (16 soft disks, nu = 0.495,
        I = 1e-2): with theta = 0.5, four times this step lets undamped
        high-frequency modes grow (node speeds 450 x the wall speed) until
        an element's tangent loses definiteness; theta >= 0.6 runs at four
        times this step. ``timestep`` overrides it (docs/speed_accuracy.md).
        """
        d = np.array([p.diameter for p in self.particles]) if self.particles else np.ones(1)
        rho = max((self.settings.materials[p.material].density for p in self.particles), default=1000.0)
        if soft:
            E = self.soft_E()
            nu = next((self.settings.materials[p.material].nu for p in self.particles
                       if self.settings.materials[p.material].model != "rigid"), 0.3)
            c_s = math.sqrt(E / (2 * (1 + nu)) / rho)
            # elements per particle: the mesh setting, or a user shape's own count
            n_e = np.array([len(self.settings.user_shape(p.mesh).triangles) if p.shape == "mesh"
                            else self.settings.mesh_settings.triangles for p in self.particles]
                           or [self.settings.mesh_settings.triangles])
            h = min(d[n_e == n].min() / (math.sqrt(n) * c_s) for n in np.unique(n_e))
            graded = self.settings.mesh_settings.boundary
            if graded is not None:
                from deckrun.mesh.gmsh_mesher import graded_size_ratio
                shapes = {("disk", 0) if p.shape == "disk" else ("polygon", p.n_sides or 5)
                          for p in self.particles if p.shape != "mesh"}
                h *= min((graded_size_ratio(shape, sides, self.settings.mesh_settings.triangles,
                                            graded) for shape, sides in shapes), default=1.0)
            # mid-side nodes halve the node spacing (the declaration's factor)
            from deckrun.fem.formulations import formulation
            return float(h * formulation(self.settings.mesh_settings.formulation).node_spacing_factor)
        stress = self.stress or 1.0
        fraction = RIGID_STEP_FRACTION if rigid_fraction is None else rigid_fraction
        return float(fraction * d.mean() * math.sqrt(rho / stress))

    def prepare_jam(self, stress, max_steps, ke_tol, step=None, anderson=protocol.JAM_ANDERSON,
                    inertial_tol=protocol.JAM_INERTIAL_TOL, settle_steps=protocol.JAM_SETTLE_STEPS,
                    window=protocol.JAM_WINDOW, phi_tol=protocol.JAM_PHI_TOL):
        """``prepare jam`` (:func:`deckrun.driver.protocol.jam`), then the
        particles become soft. After each step that does not end it the
        loop's state is :attr:`jam_loop` and :attr:`after_step` is called
        (checkpoints: ``restart every N``, a stop on a signal). A Scene
        restored from a checkpoint written inside this same preparation
        (the same parameters) goes on from that step. A preparation stopped
        by a NumericalFailure (:class:`~deckrun.errors.NotJammed` after
        ``max_steps``, a failed step) dumps the state it stopped in
        (:meth:`write_last_good`) before the error goes up."""
        if self.box_walls is None and self.engine.cell is None:
            raise DeckError("prepare jam: needs the box walls ('walls box') or a periodic "
                            "cell ('walls periodic') first")
        if not self.configured:
            self.configure()
        self.stress = float(stress)
        rho = float(np.mean([self.settings.materials[p.material].density for p in self.particles]))
        h = self.settings.timestep or self.default_timestep(soft=False, rigid_fraction=step)
        # disks that turn soft after the jam are jammed as the rigid polygons
        # of their mesh boundaries: jammed as circles, they shrank into their
        # inscribed polygons when softened and the network unloaded (N = 100
        # disks, mu = 0: P fell from S to 3e-3 S, and the packing needed
        # delta phi = 0.014 of compaction to carry S again)
        # (a no-op on resume: they were reshaped before the checkpoint)
        self._disks_as_their_meshes()
        # the rigid preparation is dynamics (free flight, impacts): Moreau-Jean
        self.engine.configure(integrator="moreau_jean")
        resume = self._jam_to_resume(self.stress, h, max_steps, ke_tol, anderson, inertial_tol,
                                     settle_steps, window, phi_tol)
        report = JamProgress(None, ke_tol, inertial_tol)

        def after_step(state):
            self.jam_loop = state
            if self.after_step is not None:      # checkpoints: restart every N, a signal
                self.after_step(self, state.steps, state.max_steps)

        try:
            with terminal.stepping():
                self.jam = protocol.jam(self.engine, self.box_walls, self.stress, h,
                                        self.mean_diameter(), rho, max_steps=max_steps,
                                        ke_tol=ke_tol, inertial_tol=inertial_tol,
                                        settle_steps=settle_steps, on_step=report,
                                        anderson=anderson, after_step=after_step, resume=resume,
                                        window=window, phi_tol=phi_tol)
        except NumericalFailure as err:
            report.close()
            path = self.write_last_good()
            raise type(err)(f"{err} [last good state written to {path}]") from None
        finally:
            report.close()
            self.jam_loop = None
        # Z_0 of the rigid jammed network, before the particles soften, and
        # its particle pairs (the contacts that can persist from jamming)
        self.make_reference()
        ctx = self.output.context()
        jammed = self.output.values(["Z", "Z_pp", "Z_Nc"], ctx)
        self.jam_Z, self.jam_Z_pp, self.jam_Z_Nc = jammed["Z"], jammed["Z_pp"], jammed["Z_Nc"]
        jam_pairs = bearing_particle_pairs(ctx.network)
        # the soft stage starts at rest, from the jammed configuration
        self.engine.store.rigid.velocity[:] = 0.0
        self.soften_all()
        # phi_0 on the particles as they will be measured from now on (their
        # meshes: the shapes they were jammed with)
        self.make_reference()
        box = self.jam.box
        self.jam.phi0 = float(self.ref.area_initial.sum() / ((box[1] - box[0]) * (box[3] - box[2])))
        self.ref.phi_jam = self.jam.phi0
        self.ref.set_jam_pairs(jam_pairs)
        return self.jam

    def _jam_to_resume(self, stress, h, max_steps, ke_tol, anderson, inertial_tol, settle_steps,
                       window=protocol.JAM_WINDOW, phi_tol=protocol.JAM_PHI_TOL):
        """The restored loop state of this very preparation (None: start it).
        A restored state of another preparation (``read_restart`` of a
        checkpoint written inside one, then another ``prepare jam``) is
        dropped, and the engine settings it held for the end are put back."""
        saved = getattr(self, "jam_loop", None)
        self.jam_loop = None
        if saved is None:
            return None
        wanted = protocol.JamState(float(stress), float(h), int(max_steps), float(ke_tol),
                                   float(inertial_tol), int(settle_steps), int(anderson),
                                   int(window), float(phi_tol))
        if saved.same_preparation(wanted):
            return saved
        if saved.restore:
            self.engine.configure(**saved.restore)
        return None

    def compress_isotropic(self, inertial, velocity):
        if self.box_walls is None and self.engine.cell is None:
            raise DeckError("compress isotropic: needs the box walls ('walls box') or a "
                            "periodic cell ('walls periodic') first")
        if velocity is None:
            if self.jam is None:
                raise DeckError("compress isotropic inertial: needs 'prepare jam' first "
                                "(the formula uses L0 and the preparation stress)")
            rho = float(np.mean([self.settings.materials[p.material].density for p in self.particles]))
            velocity = protocol.compression_velocity(inertial, self.jam.L0, self.mean_diameter(),
                                                     rho, self.stress)
        elif self.jam is not None:
            rho = float(np.mean([self.settings.materials[p.material].density for p in self.particles]))
            inertial = velocity * self.mean_diameter() * math.sqrt(rho / self.stress) / self.jam.L0
        self.compression_speed = float(velocity)
        self.compression_inertial = None if inertial is None else float(inertial)
        self.shear = None
        if self.ref is not None:
            self.ref.box_shear = np.full(4, np.nan)
        if self.engine.cell is not None:
            protocol.set_cell_compression(self.engine, float(velocity))
        else:
            protocol.set_compression(self.engine, self.box_walls, float(velocity))

    def mean_density(self):
        """The particles' mean material density, kg/m^3."""
        return float(np.mean([self.settings.materials[p.material].density for p in self.particles]))

    def _stress_to_hold(self, command, given, keyword, what):
        """The stress Pa a shear holds: ``given``, else the pressure P now,
        else the preparation stress; DeckError (naming ``command`` and its
        ``keyword``) without particles, or without ``given`` before
        ``prepare jam``."""
        if not self.particles:
            raise DeckError(f"{command}: there are no particles to shear")
        if given is None:
            if self.jam is None:
                raise DeckError(f"{command}: needs 'prepare jam' first, or a {keyword} ({what})")
            _, output = self.reference_now()
            p_now = output.values(["P"])["P"]
            given = p_now if math.isfinite(p_now) and p_now > 0 else self.stress
        return float(given)

    def shear_simple(self, inertial=None, velocity=None, pressure=None, window=None,
                     qp_tol=None, phi_tol=None):
        """``shear simple``: the periodic cell's a2 tilts at the shear rate
        gamma_dot = I0 / (<d> sqrt(rho / p)) (``inertial`` I0) or at the
        tilt speed ``velocity`` m/s (gamma_dot = V / L_y), a1 fixed, while
        the cell's height is a dof driven by the normal stress p (the
        y-only pressure-driven cell, :meth:`PeriodicCell.set_pressure`,
        with the inertia rho <d> L_y A: a force-driven wall of one row of
        particles would give L_y the same acceleration). p = ``pressure``
        Pa, else the cell's P now, else the preparation stress. The shear
        strain (thermo ``gamma_s``) starts at 0 here; the quasi-static
        integrator sees the tilt speed as twice a wall speed, so its step
        moves a2 by ``strain_step`` of the cell's height. ``window`` (shear
        strain), ``qp_tol`` (of tau/p), ``phi_tol``: the residual-state
        test after each run (None: the defaults of :mod:`deckrun.driver.shear`),
        on gamma_s, tau_p and phi recorded at every thermo row
        (:class:`deckrun.driver.shear.SimpleShear`)."""
        from deckrun.driver import shear as shear_protocol

        cell = self.engine.cell
        if cell is None:
            raise DeckError("shear simple: needs a periodic cell ('walls periodic') first "
                            "(between walls, 'shear biaxial')")
        pressure = self._stress_to_hold("shear simple", pressure, "pressure",
                                        "the normal stress to hold")
        if not self.configured:
            self.configure()
        d, rho = self.mean_diameter(), self.mean_density()
        t_inertial = d * math.sqrt(rho / pressure)
        height = float(cell.a2[1])
        if velocity is None:
            velocity = inertial * height / t_inertial
        else:
            inertial = velocity / height * t_inertial
        cell.shear_strain = 0.0
        cell.set_pressure(pressure, rho * d * height * cell.area, axes="y",
                          drive1=(0.0, 0.0), drive2=(float(velocity), 0.0))
        self.shear = shear_protocol.SimpleShear(float(pressure), float(velocity), float(inertial),
                                                **self._residual_test(window, qp_tol, phi_tol))
        self.compression_speed = 0.5 * float(velocity)
        self.compression_inertial = float(inertial)

    def shear_biaxial(self, inertial=None, velocity=None, lateral_stress=None,
                      window=None, qp_tol=None, phi_tol=None):
        """``shear biaxial``: the axial walls (bottom, top) approach at a
        speed v each set by ``inertial`` I0 (the axial strain rate's
        inertial number, v = I0 H0 / (2 <d> sqrt(rho / sigma_3))) or given
        as ``velocity`` m/s, the right wall driven by sigma_3 H, the left
        one fixed (:class:`deckrun.driver.shear.BiaxialShear`). sigma_3 =
        ``lateral_stress`` Pa, else the wall pressure P now, else the
        preparation stress. ``window``, ``qp_tol``, ``phi_tol``: the
        residual-state test (None: the defaults of
        :mod:`deckrun.driver.shear`)."""
        from deckrun.driver import shear as shear_protocol

        if self.box_walls is None:
            raise DeckError("shear biaxial: needs the box walls ('walls box') first"
                            + (" (a periodic cell has no walls to shear it)"
                               if self.engine.cell is not None else ""))
        lateral_stress = self._stress_to_hold("shear biaxial", lateral_stress, "lateral_stress",
                                              "the confinement to hold")
        if not self.configured:
            self.configure()
        box = protocol.box_of(self.engine, self.box_walls)
        height = float(box[3] - box[2])
        d, rho = self.mean_diameter(), self.mean_density()
        t_inertial = d * math.sqrt(rho / lateral_stress)
        if velocity is None:
            velocity = inertial * height / (2.0 * t_inertial)
        else:
            inertial = 2.0 * velocity * t_inertial / height
        test = self._residual_test(window, qp_tol, phi_tol)
        # the force-driven wall's mass: one column of particles (rho H <d>), as
        # the preparation's walls
        self.shear = shear_protocol.BiaxialShear(lateral_stress, float(velocity), float(inertial),
                                                 rho * height * d, box.copy(), **test)
        self.shear.start(self.engine, self.box_walls)
        self.compression_speed = float(velocity)
        self.compression_inertial = float(inertial)
        if self.ref is not None:
            self.ref.box_shear = box.copy()

    @staticmethod
    def _residual_test(window, qp_tol, phi_tol) -> dict:
        """The residual-state test's settings, None taking the defaults of
        :mod:`deckrun.driver.shear`."""
        from deckrun.driver import shear as shear_protocol

        defaults = dict(window=shear_protocol.RESIDUAL_WINDOW, qp_tol=shear_protocol.RESIDUAL_QP_TOL,
                        phi_tol=shear_protocol.RESIDUAL_PHI_TOL)
        given = dict(window=window, qp_tol=qp_tol, phi_tol=phi_tol)
        return {k: defaults[k] if v is None else float(v) for k, v in given.items()}

    def report_shear(self):
        """The residual-state line after a run that sheared (on the thermo
        stream), and run.json rewritten with it."""
        state = self.shear.residual()
        if state.reached:
            line = (f"shear: residual state over {state.strain} {state.eps_a_start:.4f} .. "
                    f"{state.eps_a_end:.4f}: {state.ratio} = {state.q_p.mean:.4f} +- "
                    f"{state.q_p.std:.4f} (trend {state.q_p.trend:+.4f}), phi = "
                    f"{state.phi.mean:.4f} +- {state.phi.std:.4f} (trend {state.phi.trend:+.4f})")
        elif math.isfinite(state.eps_a_end):
            line = (f"shear: no residual state yet at {state.strain} = {state.eps_a_end:.4f}: "
                    f"{state.reason}")
        else:
            line = "shear: no residual state yet: no steps"
        stream = self.settings.stdout
        if stream is None:
            import sys
            stream = sys.stdout
        print(line, file=stream)
        self.write_run_info()

    # ------------------------------------------------------------ running
    def _prepare_run(self):
        # settings may change between runs (gravity, friction, solver)
        self.configure()
        if self.settings.solver_settings.soften == "start":
            self.soften_all()
        else:
            self._disks_as_their_meshes()
        if self.ref is None or len(self.ref.diameter) != len(self.particles):
            self.make_reference()
        # the step of the particles as they will be: soft ones still rigid
        # (``soften contact``) turn soft within this run
        soft = any(not p.rigid for p in self.particles)
        return self.settings.timestep or self.default_timestep(soft=soft)

    def write_run_info(self):
        """``run.json`` in the output folder: what the plots and a later reader
        need to know about the run (shape, friction, E, jamming state, deck,
        variables, seed, versions), written atomically."""
        import json
        import platform

        import numba

        from deckrun import __version__
        from deckrun.io.atomic import atomic_open

        shapes = {p.shape for p in self.particles}
        sides = {p.n_sides for p in self.particles}
        info = dict(self.settings.run_info)
        info.update(
            shape=shapes.pop() if len(shapes) == 1 else "mixed",
            n_sides=sides.pop() if len(sides) == 1 else None,
            n_particles=len(self.particles), mu=self.settings.friction.particle_particle,
            mu_wall=self.settings.friction.particle_wall, E=self.soft_E(),
            phi_jam=None if self.jam is None else self.jam.phi0,
            Z_jam=None if self.jam is None else self.jam_Z,
            Z_pp_jam=None if self.jam is None else self.jam_Z_pp,
            Z_Nc_jam=None if self.jam is None else self.jam_Z_Nc,
            L0=None if self.jam is None else self.jam.L0,
            stress=self.stress, compression_speed=self.compression_speed,
            integrator=self.engine.integrator.name, strain_step=None,
            seed=self.settings.seed, formulation=self.settings.mesh_settings.formulation,
            triangles=self.settings.mesh_settings.triangles,
            fidelity=self.settings.fidelity, nlgs_tol=self.settings.solver_settings.tol,
            nlgs_anderson=self.settings.solver_settings.anderson,
            jam_nlgs_anderson=None if self.jam is None else self.jam.anderson,
            versions={"deckrun": __version__, "numpy": np.__version__, "numba": numba.__version__,
                      "python": platform.python_version()})
        info.update(self.engine.integrator.run_info(self))
        info["shear"] = None if self.shear is None else self.shear.run_info()
        path = Path(self.settings.output_dir) / "run.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(path) as handle:
            json.dump(info, handle, indent=2, default=float)

    def run(self, steps=None, condition=None, max_steps=None, deadline=None, steps_before=0,
            resumed_progress=None):
        """Advance ``steps`` steps, or until ``condition`` holds (at most
        ``max_steps``), or until the wall clock (``time.perf_counter``)
        passes ``deadline`` (benchmarks; ends the run normally). The end
        state goes to the thermo table, the computes and every dump (but
        those with ``end no``), unless one already wrote that step. On a
        numerical failure the last good state is dumped (every dump
        series, but those with ``end no``, plus ``last_good`` particles)
        before the error goes up. ``steps_before``, ``resumed_progress``: a
        run resumed inside (``deckrun --resume``) had done that many steps,
        and its progress bar goes on from ``resumed_progress`` (the checkpoint's
        :class:`~deckrun.driver.eta.ProgressHistory`, or None)."""
        h_run = self._prepare_run()
        integrator = self.engine.integrator
        integrator.before_run(self)
        self.write_run_info()
        out = self.output
        total = steps if steps is not None else max_steps
        progress = Progress(condition.text if condition is not None else "", total,
                            resumed=resumed_progress, steps_before=steps_before)
        self.run_progress = progress
        names = sorted(condition.names) if condition is not None else []
        soften_on_contact = self.settings.solver_settings.soften == "contact"
        done = 0
        with terminal.stepping():
            # like LAMMPS, every run prints (and dumps) its starting state
            out.after_step(self.engine.last_stats, 0, force=True)
            try:
                while done < total:
                    if deadline is not None and time.perf_counter() > deadline:
                        break
                    h = integrator.step_size(self, h_run)
                    if soften_on_contact:
                        # once every particle is soft, nothing is looked at again
                        soften_on_contact = self.soften_touched(h) > 0
                    if self.shear is not None:
                        self.shear.before_step(self.engine, self.box_walls)
                    stats = self.engine.step(h)
                    done += 1
                    vals = out.after_step(stats, done, progress)
                    if self.shear is not None:
                        self.shear.after_step(self.engine, self.box_walls, vals, out.values)
                    if condition is not None:
                        cvals = vals if vals is not None and all(n in vals for n in names) \
                            else out.values(names)
                        progress.update(done, cvals)
                        if condition.holds(cvals):
                            break
                    else:
                        progress.update(done, {})
                    if self.after_step is not None:      # checkpoints: restart every N, Ctrl-C
                        self.after_step(self, done, total)
                else:
                    if condition is not None and (deadline is None or time.perf_counter() <= deadline):
                        raise NumericalFailure(
                            f"run until {condition.text}: not reached after {max_steps} steps "
                            f"(raise max_steps, or check the loading)")
            except NumericalFailure as err:
                progress.close()
                path = self.write_last_good()
                raise NumericalFailure(f"{err} [last good state written to {path}]") from None
            finally:
                # whatever ends the run (its end, an error, a stop), the
                # terminal's next line starts clean and no bar is redrawn
                progress.close()
                self.run_progress = None
            end_row = out.after_step(self.engine.last_stats, done, force=True, end=True)
            if self.shear is not None and done:
                self.shear.at_run_end(end_row, out.values)
        if self.shear is not None:
            self.report_shear()

    def write_last_good(self):
        """Dump the current (last good) state as ``last_good_*.vtu`` and into
        every dump series that takes the end state (``RunOutput.dump_end``);
        returns the ``last_good`` file's path. Before the first run or
        preparation ended (a ``prepare jam`` that failed) the outputs are
        opened on the current state first."""
        from deckrun.settings import DumpSpec

        if self.output is None:
            self.make_reference()
        self.output.dump_end(keep_going=True)
        try:
            return self.output.dump(DumpSpec("particles", 1, self.settings.output_dir / "last_good"))
        except Exception as exc:     # the error being reported matters more
            return f"(could not write: {exc})"
