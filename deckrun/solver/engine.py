"""The engine: a scene of rigid and soft bodies between walls, and its step.

:class:`Engine` holds the scene (bodies, walls, friction, gravity), the
contact state of the last step (reactions for the warm start, status,
gaps) and the accessors every reader uses; ``step`` hands the work to the
integrator style chosen by ``EngineSettings.integrator``
(:mod:`deckrun.solver.integrator`; the styles in
:mod:`deckrun.solver.integrators`). The styles step it through its public
stepping protocol, the "Stepping protocol" section below: ``save_state`` /
``restore_state``, ``detect``, ``build_problem``, ``warm_start``,
``contact_keys``, ``group_work``, ``take_pending_factorisation``,
``record_step``, ``rng_state``, ``h_current``. Settings live in
:mod:`deckrun.settings` (``EngineSettings``), result records in
:mod:`deckrun.solver.records`, the dof layout in :mod:`deckrun.solver.layout`.

Reactions are impulses over the step (``r = force * h``, N s/m); every
force this module reports is ``r / h`` (N/m per unit thickness).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from deckrun.solver.bodies import RIGID, SOFT, BodyStore, Wall
from deckrun.errors import NumericalFailure
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.partition import body_parts
from deckrun.solver.integrator_styles import integrator_class, integrator_names, make_integrator
from deckrun.solver.layout import _Layout  # noqa: F401  (tests import the layout from here)
from deckrun.solver.nlgs import ContactProblem
from deckrun.contact.pairs import PairForces, pair_forces_of
from deckrun.contact.snapshot import box_walls
from deckrun.solver.records import STATUS_NAMES, ContactForces, StepStats  # noqa: F401
from deckrun.settings import EngineSettings, SolverSettings as _DeckSolverSettings

#: the deck's default alert distance, in particle diameters
DEFAULT_ALERT_FRACTION = _DeckSolverSettings.__dataclass_fields__["alert"].default
#: the deck's default NLGS penetration test, in particle diameters
DEFAULT_PENETRATION_FRACTION = _DeckSolverSettings.__dataclass_fields__["penetration_tol"].default


class Engine:
    """A scene of rigid and soft particles between walls, stepped by NSCD.

    Quick use::

        eng = Engine(theta=0.5, tol=1e-4)          # EngineSettings fields
        eng.add_wall((-1, 0), (1, 0), normal=(0, 1))
        ids = eng.add_soft_group(mesh, material, "T3-ANP", centres, diameters)
        eng.set_gravity((0, -9.81))
        eng.set_friction(particle_particle=0.4, particle_wall=0.0)
        stats = eng.step(1e-4)                     # -> StepStats
        forces = eng.contact_forces()              # nodal, force on A (N/m)

    Scene: ``add_rigid_disk``, ``add_rigid_polygon``, ``add_soft_group``,
    ``add_wall`` (kinematic), ``add_force_wall``, ``add_box``,
    ``set_wall_velocity``, ``set_wall_force``, ``set_cell`` (a periodic
    cell), ``set_cell_rate``, ``set_gravity``,
    ``set_friction``, ``configure`` (solver settings), ``make_soft``
    (rigid -> soft with the rigid velocity field), ``reshape_rigid`` (a
    rigid body's outline replaced).
    State: ``time``, ``step_count``, ``cap_hits``, ``last_stats``, ``store``, ``cell``, ``snapshot``
    (the :class:`~deckrun.solver.bodies.BodyStore`), ``soft_positions``,
    ``soft_velocities``, ``soft_displacements``, ``rigid_pose``,
    ``rigid_velocity``, ``particle_summary``, ``kinetic_energy``,
    ``strain_energy``, ``contact_forces``, ``pair_forces``,
    ``body_contact_forces``, ``wall_forces``, ``wall_normal_forces``,
    ``bodies_within`` (bodies with a neighbour within a distance),
    ``max_speed``.
    Restart: ``solver_state`` / ``load_solver_state`` (plus ``store``).

    Global body indices are the creation order of particles (rigid or soft)
    and never change (``make_soft`` keeps them); wall indices are the
    creation order of walls.  Forces are per unit thickness (N/m).
    """

    def __init__(self, settings: EngineSettings | None = None, detector=None, **kw):
        self.store = BodyStore()
        self.settings = replace(settings or EngineSettings(), **kw)
        self.settings.validate()
        if detector is None:
            from deckrun.contact.detection import detect_contacts
            detector = detect_contacts
        self.detector = detector
        self.mu_pp = 0.0
        self.mu_pw = 0.0
        self.time = 0.0
        self.step_count = 0
        self.cap_hits = 0
        #: the step the integrator tries next (s; None: the one asked for)
        self.h_current = None
        #: the NLGS shuffle's xorshift64 state (1,) uint64, advanced by every solve
        self.rng_state = np.array([((int(self.settings.seed) * 0x9E3779B97F4A7C15) | 1)
                              % (1 << 64)], np.uint64)
        self._contacts = None
        self._r = np.zeros((0, 2))
        self._status = np.zeros(0, np.int8)
        self._gap_end = np.zeros(0)
        self._h_last = None
        self._keys = np.zeros(0, np.int64)
        #: the soft groups' work arrays kept between steps: (group, size) ->
        #: moreau_jean.GroupWork, rebuilt on demand (dropped when the bodies or settings change)
        self.group_work = {}
        # (group, size) -> FactorRecord state of a restart, rebuilt at the next step
        self._factor_pending = {}
        self._h_request = None        # the last step asked for, s
        self._body_force = None       # (nbody, 2) net contact force of the last step, N/m
        self.last_stats = None
        #: integrator styles used so far, by registry name: each keeps its
        #: settings and state when the run switches to another and back
        self.integrators = {}
        self.set_integrator(self.settings.integrator)

    # ------------------------------------------------------------ scene setup
    def configure(self, **kw):
        """Change solver settings (fields of :class:`~deckrun.settings.EngineSettings`)."""
        new = replace(self.settings, **kw)
        new.validate()
        # unchanged settings keep the work arrays and the factorisations a
        # quasi-static run keeps across steps: a run resumed from a
        # checkpoint configures the engine again, the run it continues did not
        if new != self.settings:
            self._forget_work()
        self.settings = new
        self.set_integrator(self.settings.integrator)

    @property
    def integrator(self):
        """The integrator style that steps the engine (``settings.integrator``)."""
        return self.integrators[self.settings.integrator]

    def configure_integrator(self, name, settings=None, **changes):
        """Give the integrator style registered as ``name``
        (:mod:`deckrun.solver.integrator`) ``settings`` (an instance of its
        ``Settings``; None: the ones it has, or its defaults) with the field
        ``changes`` over them, without stepping with it; returns the style.
        A style keeps its state when its settings change."""
        style = self.integrators.get(name)
        if style is None:
            style = make_integrator(name, settings)
            self.integrators[name] = style
        elif settings is not None:
            style.settings = settings
        if changes:
            style.settings = replace(style.settings, **changes)
        return style

    def set_integrator(self, name, settings=None, **changes):
        """Step with the style ``name`` from now on (settings as for
        :meth:`configure_integrator`); returns the style."""
        style = self.configure_integrator(name, settings, **changes)
        if self.settings.integrator != name:
            self.settings = replace(self.settings, integrator=name)
            self._forget_work()
        return style

    def set_gravity(self, g):
        """Gravity vector (2,), m/s^2."""
        self.store.gravity = np.asarray(g, float).reshape(2)

    def set_friction(self, particle_particle=0.0, particle_wall=0.0):
        """Coulomb coefficients between particles and between particles and walls."""
        if particle_particle < 0 or particle_wall < 0:
            raise ValueError("friction coefficients must be >= 0")
        self.mu_pp = float(particle_particle)
        self.mu_pw = float(particle_wall)

    def frictionless(self) -> bool:
        """No contact can carry friction: both Coulomb coefficients are 0."""
        return self.mu_pp == 0.0 and self.mu_pw == 0.0

    def add_rigid_disk(self, centre, radius, density, velocity=(0.0, 0.0), angular_velocity=0.0):
        """A rigid disk (radius m, density kg/m^3); returns its body index."""
        v = (float(velocity[0]), float(velocity[1]), float(angular_velocity))
        return self.store.add_rigid("disk", centre, 0.0, density, radius=radius, velocity=v)

    def add_rigid_polygon(self, centre, density, vertices=None, n_sides=None, diameter=None,
                          angle=0.0, velocity=(0.0, 0.0), angular_velocity=0.0):
        """A rigid polygon: either ``vertices (k, 2)`` (ccw, m, world frame at
        angle 0; the centre is their centroid and ``centre`` is ignored) or a
        regular ``n_sides``-gon of circumdiameter ``diameter`` (corner j at
        polar angle pi/2 + 2 pi j / k + angle, the mesh convention).
        Returns its body index."""
        v = (float(velocity[0]), float(velocity[1]), float(angular_velocity))
        if vertices is not None:
            verts = np.asarray(vertices, float)
            from deckrun.solver.bodies import polygon_area_centroid_inertia
            c = polygon_area_centroid_inertia(verts)[1]
            return self.store.add_rigid("polygon", c, 0.0, density, vertices=verts - c, velocity=v)
        th = 0.5 * np.pi + 2 * np.pi * np.arange(n_sides) / n_sides
        verts = 0.5 * diameter * np.column_stack([np.cos(th), np.sin(th)])
        return self.store.add_rigid("polygon", centre, angle, density, vertices=verts, velocity=v)

    def add_soft_group(self, mesh, material, formulation, centres, diameters, angles=None,
                       velocities=None):
        """B soft bodies sharing ``mesh`` (nodes at d = 1), placed at
        ``X = c + d R(a) nodes``; returns their body indices (B,)."""
        centres = np.asarray(centres, float).reshape(-1, 2)
        B = centres.shape[0]
        d = np.broadcast_to(np.asarray(diameters, float), (B,))
        a = np.zeros(B) if angles is None else np.broadcast_to(np.asarray(angles, float), (B,))
        vel = np.zeros((B, 2)) if velocities is None else np.asarray(velocities, float).reshape(B, 2)
        ids = [self.store.add_soft(mesh, material, formulation, centres[i], d[i], a[i], vel[i])
               for i in range(B)]
        self._forget_work()
        self._forget_warm_start()
        return np.array(ids, np.int64)

    def add_wall(self, a, b, normal, velocity=(0.0, 0.0)):
        """A kinematic wall (segment a-b, m; unit normal into the domain)
        moving at ``velocity`` (m/s); returns its wall index."""
        self.store.walls.append(Wall(a, b, normal, "velocity", np.asarray(velocity, float)))
        return len(self.store.walls) - 1

    def add_force_wall(self, a, b, normal, force, mass, velocity=0.0):
        """A force-driven wall: mass (kg/m) moving along its normal under
        ``force`` (N/m along the normal, positive pushes into the domain)."""
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
        self.store.walls.append(Wall(a, b, n, "force", velocity * n, float(force), float(mass)))
        return len(self.store.walls) - 1

    def add_box(self, xmin, ymin, xmax, ymax, overhang=None):
        """Four kinematic walls in the order of
        :data:`deckrun.contact.snapshot.BOX_WALLS` (left, right, bottom, top);
        returns their indices. ``overhang`` (m, default half the larger side)
        keeps the corners closed while the walls move."""
        o = 0.5 * max(xmax - xmin, ymax - ymin) if overhang is None else overhang
        wa, wb, wn = box_walls(xmin, ymin, xmax, ymax, o)
        return [self.add_wall(a, b, n) for a, b, n in zip(wa, wb, wn)]

    def set_cell(self, cell):
        """Make the scene periodic in ``cell`` (a
        :class:`~deckrun.solver.cell.PeriodicCell`; None: not periodic).
        Contacts across its edges are found through ghost images
        (:mod:`deckrun.solver.cell`); body positions stay unwrapped."""
        self.store.cell = cell
        self._forget_warm_start()

    @property
    def cell(self):
        """The periodic cell, or None (the scene is bounded by walls)."""
        return self.store.cell

    def set_cell_rate(self, rate1, rate2=None):
        """Prescribe the lattice vectors' rates da1/dt, da2/dt (2,) m/s
        (``rate2`` default zero)."""
        cell = self.store.cell
        if cell is None:
            raise ValueError("the scene has no periodic cell")
        cell.set_rates(rate1, np.zeros(2) if rate2 is None else rate2)

    def set_wall_velocity(self, w, velocity):
        """Prescribe a kinematic wall's velocity (2,), m/s."""
        wall = self.store.walls[w]
        wall.mode = "velocity"
        wall.velocity = np.asarray(velocity, float).reshape(2)

    def set_wall_force(self, w, force, mass=None):
        """Drive wall w by a force along its normal (N/m); mass kg/m."""
        wall = self.store.walls[w]
        if mass is not None:
            wall.mass = float(mass)
        if not wall.mass > 0:
            raise ValueError(f"wall {w} needs a mass > 0 to be force-driven")
        wall.mode = "force"
        wall.force = float(force)
        wall.velocity = wall.normal_speed * wall.normal

    def make_soft(self, ids, mesh, material, formulation="T3-ANP", angle_offset=0.0):
        """Turn rigid particles into soft ones: each becomes a member of the
        group of ``mesh`` placed at its centre, diameter and angle (+
        ``angle_offset``), with zero displacement and the rigid velocity
        field ``v = v_c + omega x (X - c)``. Body indices do not change."""
        st = self.store
        ids = np.atleast_1d(np.asarray(ids, np.int64))
        for g in ids:
            if st.kind[g] != RIGID:
                raise ValueError(f"body {g} is not rigid")
        locs = st.local[ids]
        r = st.rigid
        info = [(r.position[i].copy(), r.diameter[i], r.angle[i], r.velocity[i].copy()) for i in locs]
        r.remove(locs)
        st.reindex()
        for g, (c, d, a, v) in zip(ids, info):
            st.add_soft(mesh, material, formulation, c, d, a + angle_offset, v[:2], v[2], gid=int(g))
        st.reindex()
        self._forget_work()
        self._forget_warm_start()

    def reshape_rigid(self, ids, outlines):
        """Give the rigid bodies ``ids`` the polygon ``outlines[k]`` ((m, 2)
        m, ccw, in the body frame at the body's current angle) in place of
        their shape: the same position, angle, velocity and density; the
        mass and inertia of the polygon. Body indices do not change."""
        st = self.store
        r = st.rigid
        ids = np.atleast_1d(np.asarray(ids, np.int64))
        for g in ids:
            if st.kind[g] != RIGID:
                raise ValueError(f"body {g} is not rigid")
        info = [(r.position[i].copy(), r.angle[i], r.velocity[i].copy(), r.density[i])
                for i in st.local[ids]]
        r.remove(st.local[ids])
        for g, outline, (c, a, v, rho) in zip(ids, outlines, info):
            r.add(int(g), "polygon", c, a, rho, vertices=outline, velocity=v)
        st.reindex()
        self._forget_warm_start()

    def _forget_warm_start(self):
        """Drop the previous step's reactions as a warm start: contact keys
        index nodes by their local boundary number, which means another node
        once a rigid polygon's vertex k becomes a soft boundary (its corners
        are not nodes 0..k-1) or once the number of boundary nodes changes."""
        self._keys = np.zeros(0, np.int64)

    def forget_warm_start(self):
        """Start the next step's contact solve from zero impulses."""
        self._forget_warm_start()

    # ------------------------------------------------------------ accessors
    @property
    def nbody(self):
        return self.store.nbody

    def alert(self):
        """Detection alert distance, m: settings.alert, or the deck's default
        ``alert`` fraction of the smallest diameter."""
        if self.settings.alert is not None:
            return float(self.settings.alert)
        return DEFAULT_ALERT_FRACTION * self._smallest_diameter()

    def penetration_tol(self):
        """NLGS penetration test, m (None: not checked): settings.penetration_tol,
        or the deck's default fraction of the smallest diameter."""
        tol = self.settings.penetration_tol
        if tol is None:
            tol = DEFAULT_PENETRATION_FRACTION * self._smallest_diameter()
        return float(tol) if tol > 0 else None

    def _smallest_diameter(self):
        d = list(self.store.rigid.diameter) + [x for g in self.store.groups for x in g.diameter]
        return min(d) if d else 1.0

    def soft_positions(self, body):
        """Current node positions (n, 2) m of soft body ``body``."""
        g, i = self._soft(body)
        return g.X[i] + g.u[i]

    def soft_velocities(self, body):
        """Node velocities (n, 2) m/s of soft body ``body``."""
        g, i = self._soft(body)
        return g.v[i].copy()

    def soft_displacements(self, body):
        g, i = self._soft(body)
        return g.u[i].copy()

    def _soft(self, body):
        st = self.store
        if st.kind[body] != SOFT:
            raise ValueError(f"body {body} is not soft")
        return st.groups[st.group[body]], st.local[body]

    def rigid_pose(self, body):
        """(x, y, angle) of rigid body ``body`` (m, m, rad)."""
        st = self.store
        if st.kind[body] != RIGID:
            raise ValueError(f"body {body} is not rigid")
        i = st.local[body]
        return np.array([*st.rigid.position[i], st.rigid.angle[i]])

    def rigid_velocity(self, body):
        """(vx, vy, omega) of rigid body ``body``."""
        st = self.store
        i = st.local[body]
        return st.rigid.velocity[i].copy()

    def particle_summary(self):
        """Centroid (m), area (m^2), perimeter (m) and centre-of-mass velocity
        (m/s) of every particle, in global body order (see
        :class:`~deckrun.solver.bodies.ParticleSummary`)."""
        return self.store.particle_summary()

    def snapshot(self, alert=None):
        """The contact :class:`~deckrun.contact.snapshot.GeometrySnapshot` of
        the current configuration (alert in m, default :meth:`alert`)."""
        return self.store.snapshot(self.alert() if alert is None else alert)

    def bodies_within(self, distance):
        """Bodies (sorted int64 array of global indices) that have another
        body or a wall within ``distance`` m at the current configuration
        (the contact detection run with ``distance`` as its alert)."""
        if self.store.nbody == 0:
            return np.zeros(0, np.int64)
        if not np.isfinite(distance):
            raise NumericalFailure(f"the distance bodies can cover in a step is {distance} m "
                                   f"(a time step or a speed out of range)")
        contacts = self._detect_in_cell(self.store.snapshot(float(distance)))
        return np.unique(np.concatenate([contacts.body_a,
                                         contacts.body_b[contacts.body_b >= 0]])).astype(np.int64)

    def max_speed(self):
        """The largest speed of any point of a body or a wall, m/s (rigid
        bodies: |v_c| + |omega| d/2; soft bodies: their nodes; a periodic
        cell's images of neighbouring cells)."""
        st = self.store
        speeds = [0.0]
        if len(st.rigid):
            rv = st.rigid.velocity
            speeds.append(float(np.max(np.hypot(rv[:, 0], rv[:, 1])
                                       + np.abs(rv[:, 2]) * 0.5 * st.rigid.diameter)))
        speeds += [float(np.sqrt((g.v ** 2).sum(-1)).max()) for g in st.groups if len(g)]
        speeds += [float(np.hypot(*w.velocity)) for w in st.walls]
        if st.cell is not None:
            # a neighbour's image moves at i da1/dt + j da2/dt besides its own motion
            r1, r2 = st.cell.rate1, st.cell.rate2
            speeds += [float(np.hypot(*v)) for v in (r1, r2, r1 + r2, r1 - r2)]
        return max(speeds)

    def kinetic_energy(self):
        """Total kinetic energy, J/m."""
        st = self.store
        e = 0.5 * np.sum(st.rigid.mass * (st.rigid.velocity[:, :2] ** 2).sum(1))
        e += 0.5 * np.sum(st.rigid.inertia * st.rigid.velocity[:, 2] ** 2)
        for g in st.groups:
            e += 0.5 * np.sum(g.mass[..., None] * g.v ** 2)
        return float(e)

    def strain_energy(self):
        """Total stored strain energy of the soft bodies, J/m."""
        from deckrun.fem.assembly import strain_energy
        e = 0.0
        for g in self.store.groups:
            if len(g):
                e += float(np.sum(strain_energy(g.formulation, g.material, g.X, g.elements, g.u)))
        return e

    def contact_forces(self) -> ContactForces:
        """Nodal contacts of the last step with forces on A (N/m)."""
        c = self._contacts
        if c is None:
            return ContactForces.empty()
        h = self._h_last
        fn = self._r[:, 0] / h
        ft = self._r[:, 1] / h
        t = c.tangent
        force = fn[:, None] * c.normal + ft[:, None] * t
        return ContactForces(c.body_a.copy(), c.body_b.copy(), c.node_a.copy(), c.point.copy(),
                             c.normal.copy(), force, fn, ft, c.gap.copy(), self._gap_end.copy(),
                             self._status.copy(), c.image_shift.copy())

    def pair_forces(self) -> PairForces:
        """Forces per particle pair (and particle-wall pair), from the nodal
        contacts of the last step (:func:`deckrun.contact.pairs.pair_forces`:
        the one definition the dumps and the analysis share)."""
        return pair_forces_of(self.contact_forces())

    def body_contact_forces(self):
        """Net contact force on every particle, (nbody, 2) N/m, from the
        impulses actually applied to its dofs (H^T r / h)."""
        b = self._body_force
        return np.zeros((self.nbody, 2)) if b is None else b.copy()

    def _net_forces(self, lay, p, contacts, r, h):
        st = self.store
        out = np.zeros((st.nbody, 2))
        for gi, grp in enumerate(st.groups):
            if len(grp):
                out[grp.ids] = lay.group_dofs(gi, grp, p).reshape(len(grp), grp.nb, 2).sum(1) / h
        for i, g in enumerate(st.rigid.ids):
            o = lay.dof_off[lay.body_sbody[g]]
            out[g] = p[o:o + 2] / h
        return out

    def wall_forces(self):
        """Total force on each wall from the particles, (nw, 2) N/m."""
        cf = self.contact_forces()
        nw = len(self.store.walls)
        out = np.zeros((nw, 2))
        m = cf.body_b < 0
        np.add.at(out, -1 - cf.body_b[m], -cf.force[m])
        return out

    def wall_normal_forces(self):
        """Compressive normal force on each wall, (nw,) N/m: -F_wall . n_wall."""
        F = self.wall_forces()
        return np.array([-(F[w] @ wall.normal) for w, wall in enumerate(self.store.walls)])

    # ------------------------------------------------------------ restart
    def solver_state(self) -> dict:
        """Everything besides :attr:`store` needed to continue bit for bit
        (counters, adaptive step, RNG state, last contacts and reactions for
        the warm start, what the kept K_eff factorisations were built from:
        :mod:`deckrun.solver.factor_reuse`), as plain numpy arrays and numbers."""
        c = self._contacts
        contacts = None if c is None else {k: getattr(c, k).copy() for k in (
            "body_a", "body_b", "node_a", "seg_b", "xi_b", "point", "normal", "gap")
            + (("image", "image_shift") if c.periodic.any() else ())}
        return dict(time=self.time, step_count=self.step_count, cap_hits=self.cap_hits,
                    h_current=self.h_current, h_request=self._h_request,
                    integrators={name: style.state() for name, style in self.integrators.items()},
                    rng=self.rng_state.copy(), contacts=contacts,
                    r=self._r.copy(), status=self._status.copy(), gap_end=self._gap_end.copy(),
                    keys=self._keys.copy(), h_last=self._h_last, mu=(self.mu_pp, self.mu_pw),
                    gravity=self.store.gravity.copy(),
                    factorisations=self._factorisation_state())

    def load_solver_state(self, state: dict):
        """Restore what :meth:`solver_state` returned (the bodies and walls
        are restored separately, through :attr:`store`)."""
        from deckrun.contact.contact_set import ContactSet
        self.time = state["time"]
        self.step_count = state["step_count"]
        self.cap_hits = state["cap_hits"]
        self.h_current = state["h_current"]
        if state["h_request"] is not None:
            self._h_request = state["h_request"]
        styles = state.get("integrators")
        if styles is None:
            # restarts written before the styles held their state: the
            # engine-level keys of that layout, which each style reads itself
            styles = {name: integrator_class(name).state_from_flat(state)
                      for name in integrator_names()}
        for name, style_state in styles.items():
            if not style_state or name not in integrator_names():
                continue
            style = self.integrators.get(name)
            if style is None:
                style = self.integrators[name] = make_integrator(name)
            style.load_state(style_state)
        self.rng_state = np.array(state["rng"], np.uint64)
        cs = state["contacts"]
        self._contacts = None if cs is None else ContactSet(**cs)
        self._r = np.array(state["r"])
        self._status = np.array(state["status"])
        self._gap_end = np.array(state["gap_end"])
        self._keys = np.array(state["keys"])
        self._h_last = state["h_last"]
        self.mu_pp, self.mu_pw = state["mu"]
        self.store.gravity = np.array(state["gravity"])
        self._forget_work()
        # absent in restarts of deckrun before kept factorisations
        for rec in state.get("factorisations", []):
            rec = dict(rec)
            self._factor_pending[(int(rec.pop("group")), int(rec.pop("size")))] = rec

    # ------------------------------------------------------------ stepping protocol (the integrator styles use these)
    def step(self, h=None) -> StepStats:
        """Advance one step of (at most) ``h`` seconds; returns its stats.

        The integrator may take a smaller step (``stats.h``): with
        ``adaptive`` failures cut it and retry; without it any failure
        raises :class:`NumericalFailure` and leaves the state of the last
        good step untouched.
        """
        if h is None:
            if self.h_current is None:
                raise ValueError("give a time step h (s) for the first step")
            h = self.h_current if self.settings.adaptive else self._h_request
        if not h > 0:
            raise ValueError(f"time step must be > 0, got {h}")
        self._h_request = float(h)
        return self.integrator.advance(self, float(h))

    def take_pending_factorisation(self, key):
        """The restart record of the kept factorisations of ``key`` = (group,
        size), to rebuild at the first step after a resume (None: none);
        each record is handed out once."""
        return self._factor_pending.pop(key, None)

    def record_step(self, lay, contacts, r, status, gap_end, h, impulses, cap_hit):
        """An accepted step's contact state and clock: ``contacts`` with
        their impulses r (nc, 2) N s/m, status (nc,) int8, end-of-step gaps
        (nc,) m; the contact-space impulses (lay.vfree's shape) from which
        the bodies' net forces are read; the step h s; whether an NLGS
        solve hit its cap."""
        self._body_force = self._net_forces(lay, impulses, contacts, r, h)
        self._contacts = contacts
        self._r = r
        self._status = status
        self._gap_end = gap_end
        self._keys = self.contact_keys(contacts)
        self._h_last = h
        self.time += h
        self.step_count += 1
        if cap_hit:
            self.cap_hits += 1

    def _forget_work(self):
        """Drop the soft groups' work arrays and kept factorisations (the
        bodies or the settings changed)."""
        self.group_work.clear()
        self._factor_pending.clear()

    def _factorisation_state(self):
        """The kept K_eff factorisations of the soft groups as restart data:
        a list of ``{"group", "size"}`` plus :meth:`FactorRecord.state`
        (those not rebuilt yet since a restart included)."""
        out = dict(self._factor_pending)
        for (gi, size), gw in self.group_work.items():
            if gw.kept is not None and gi < len(self.store.groups) \
                    and len(self.store.groups[gi]) == size:
                out[(gi, size)] = gw.kept.state()
        return [dict(group=gi, size=size, **rec) for (gi, size), rec in sorted(out.items())]

    def save_state(self):
        """The state a failed step attempt goes back to (:meth:`restore_state`):
        bodies, walls, the last step's contact state, clock and counters."""
        st = self.store
        return dict(
            rigid=(st.rigid.position.copy(), st.rigid.angle.copy(), st.rigid.velocity.copy()),
            groups=[(g.u.copy(), g.v.copy(), None if g.f_int is None else g.f_int.copy())
                    for g in st.groups],
            walls=[(w.a.copy(), w.b.copy(), w.velocity.copy()) for w in st.walls],
            cell=None if st.cell is None else st.cell.copy(),
            contacts=(self._contacts, self._r, self._status, self._gap_end, self._keys, self._h_last),
            time=self.time, step=self.step_count, cap=self.cap_hits)

    def restore_state(self, sv):
        """Go back to a :meth:`save_state`."""
        st = self.store
        st.rigid.position, st.rigid.angle, st.rigid.velocity = sv["rigid"]
        for g, (u, v, f) in zip(st.groups, sv["groups"]):
            g.u, g.v, g.f_int = u, v, f
        for w, (a, b, v) in zip(st.walls, sv["walls"]):
            w.a, w.b, w.velocity = a, b, v
        st.cell = None if sv["cell"] is None else sv["cell"].copy()
        (self._contacts, self._r, self._status, self._gap_end, self._keys,
         self._h_last) = sv["contacts"]
        self.time, self.step_count, self.cap_hits = sv["time"], sv["step"], sv["cap"]

    def contact_keys(self, c):
        """(nc,) int64 keys identifying each contact of ContactSet ``c`` by its
        bodies and node, to carry reactions from one detection to the next."""
        nw = len(self.store.walls)
        M = self.store.nbody + nw + 1
        nverts = int(np.diff(self.store.rigid.vert_offsets).max(initial=0))
        nbmax = 1 + max([g.nb for g in self.store.groups] + [nverts, 1])
        return (c.body_a * M + (c.body_b + nw)) * (nbmax + 1) + (c.node_a + 1)

    def detect(self, alert, rp_m, ra_m, soft_xm, wall_shift, cell=None):
        """The ContactSet at the detection configuration: rigid positions
        rp_m (nr, 2) m and angles ra_m (nr,), soft node positions soft_xm
        (one (B, n, 2) array per group, m), wall shifts (nw, 2) m, the
        periodic cell there (a :class:`~deckrun.solver.cell.PeriodicCell`;
        None: the store's, if it has one), within ``alert`` m;
        NumericalFailure on an overlap beyond max_overlap."""
        snap = self.store.snapshot(alert, rp_m, ra_m, soft_xm, wall_shift)
        contacts = self._detect_in_cell(snap, cell)
        where = f"step {self.step_count + 1}, t = {self.time:.6g} s"
        contacts.raise_if_overlapping(where)
        if contacts.nc and self.settings.max_overlap is not None:
            d = self._diameters()
            da = d[contacts.body_a]
            db = np.where(contacts.body_b >= 0, d[np.maximum(contacts.body_b, 0)], np.inf)
            depth = -contacts.gap / np.minimum(da, db)
            k = int(np.argmax(depth))
            if depth[k] > self.settings.max_overlap:
                b = int(contacts.body_b[k])
                other = f"wall {-1 - b}" if b < 0 else f"body {b}"
                raise NumericalFailure(
                    f"body {int(contacts.body_a[k])} and {other} overlap by {-contacts.gap[k]:.4g} m "
                    f"({depth[k]:.3g} of the diameter > max_overlap = {self.settings.max_overlap:g}) "
                    f"at {where} (detection configuration q_n + (1 - theta) h v_n); reduce h "
                    "if the bodies were carried into each other by a long step, else separate "
                    "the particles")
        return contacts

    def _detect_in_cell(self, snap, cell=None):
        """The detector on ``snap``, through the ghost images of ``cell``
        (default the store's) when the scene is periodic."""
        cell = self.store.cell if cell is None else cell
        if cell is None:
            return self.detector(snap)
        from deckrun.solver.cell import detect_periodic
        return detect_periodic(self.detector, snap, cell)

    def _diameters(self):
        st = self.store
        d = np.zeros(st.nbody)
        d[st.rigid.ids] = st.rigid.diameter
        for grp in st.groups:
            d[grp.ids] = grp.diameter
        return d

    def build_problem(self, lay, contacts, rp_m, h, mu_pp, mu_pw, *, theta):
        """The NLGS problem of ``contacts`` (detected at q_m) for a step of h
        s moved with ``theta`` -- the step's, which every caller must give
        (the settings' theta is not the step's in a quasi-static run). The gap enters
        as ``gap_rate = g_m / (theta h)``, so that the end-of-step gap
        ``g_m + theta h u_n`` is what Signorini keeps >= 0: it must be the
        theta the step moves the bodies with (the quasi-static integrator
        steps with theta = 1 whatever the settings say; with the settings'
        0.5 a gap g closed to -g and a penetration -g was pushed out to +g
        -- a period-2 chatter of the contact nodes)."""
        st = self.store
        nc = contacts.nc
        sb = np.empty((nc, NK.MAX_ENTRIES), np.int64)
        ld = np.empty((nc, NK.MAX_ENTRIES), np.int64)
        cn = np.empty((nc, NK.MAX_ENTRIES))
        ct = np.empty((nc, NK.MAX_ENTRIES))
        ukn = np.empty(nc)
        ukt = np.empty(nc)
        nbody = st.nbody
        kind = st.kind.astype(np.int64)
        centre = np.zeros((nbody, 2))
        centre[st.rigid.ids] = rp_m
        nw = len(st.walls)
        wn = np.array([w.normal for w in st.walls]).reshape(nw, 2)
        wv = np.array([w.velocity for w in st.walls]).reshape(nw, 2)
        # an image contact's B moves with the cell besides its own motion:
        # a known velocity for a kinematic cell, the strain-rate dof's for a
        # pressure-driven one (lay.cell_sbody)
        image_velocity = (np.zeros((nc, 2)) if st.cell is None
                          else st.cell.image_velocity(contacts.image))
        cell_dof = (np.zeros((nc, 2)) if lay.cell_sbody < 0
                    else st.cell.dof_direction(contacts.image_shift))
        if nc:
            NK.contact_map(contacts.body_a, contacts.body_b, contacts.node_a, contacts.seg_b,
                                  contacts.xi_b, contacts.point, contacts.normal, contacts.gap,
                                  kind, lay.body_sbody, lay.body_nb, centre, lay.wall_sbody, wn, wv,
                                  np.ascontiguousarray(contacts.image_shift), image_velocity,
                                  int(lay.cell_sbody), cell_dof, sb, ld, cn, ct, ukn, ukt)
        mu = np.where(contacts.body_b < 0, mu_pw, mu_pp).astype(float)
        gap_rate = contacts.gap / (theta * h)
        if self.settings.recovery_speed is not None:
            gap_rate = np.maximum(gap_rate, -float(self.settings.recovery_speed))
        parts = self.settings.nlgs_parts
        # whether the problem is large enough to split is split_order's
        # decision (solver nlgs_split_min), made where the solve runs
        body_part = self._body_parts(lay, rp_m, parts) if parts > 1 else None
        return ContactProblem(sb, ld, cn, ct, ukn, ukt, gap_rate, mu, lay.nd, lay.dof_off,
                              lay.g_off, lay.G, lay.vfree, theta_h=theta * h,
                              body_part=body_part, nparts=parts,
                              split_min=self.settings.nlgs_split_min)

    def _body_parts(self, lay, rp_m, nparts):
        """Stripe of every solver body for the parallel sweeps
        (:func:`deckrun.solver.partition.body_parts`): soft bodies by their
        node centroid at the step start, rigid ones by their centre at
        q_m (rp_m, (nr, 2) m); force-driven walls and a pressure-driven
        cell are shared."""
        st = self.store
        centres = np.zeros((lay.ns, 2))
        shared = np.zeros(lay.ns, bool)
        for gi, grp in enumerate(st.groups):
            if len(grp):
                s0 = lay.group_sbody0[gi]
                centres[s0:s0 + len(grp)] = (grp.X + grp.u).mean(axis=1)
        nr = len(st.rigid)
        if nr:
            centres[lay.rigid_sbody0:lay.rigid_sbody0 + nr] = rp_m
        shared[lay.wall_sbody[lay.wall_sbody >= 0]] = True
        if lay.cell_sbody >= 0:
            shared[lay.cell_sbody] = True
        return body_parts(centres, shared, nparts)

    def warm_start(self, contacts, h):
        """(nc, 2) starting impulses of ``contacts`` for a step of h s: the
        last step's reactions of the contacts found again, rescaled by the
        step ratio; zero for new ones."""
        nc = contacts.nc
        r0 = np.zeros((nc, 2))
        if self._contacts is None or self._keys.size == 0 or nc == 0:
            return r0
        keys = self.contact_keys(contacts)
        order = np.argsort(self._keys)
        sk = self._keys[order]
        pos = np.searchsorted(sk, keys)
        pos = np.minimum(pos, sk.size - 1)
        hit = sk[pos] == keys
        r0[hit] = self._r[order[pos[hit]]] * (h / self._h_last)
        return r0
