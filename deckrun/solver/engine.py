"""The engine: bodies + walls + contact detection + Moreau-Jean NSCD steps.

One step (DESIGN.md §3, "One step, in order"), theta in [0.5, 1]:

1. detection at ``q_m = q_n + (1 - theta) h v_n`` (bodies and walls);
2. Newton on every soft body around the contact solve: at iterate v^k,
   ``R(v) = M (v - v_n) - h[(1 - theta)(F_ext - f_n) + theta (F_ext - f(q(v)))]``
   (f = dW/du the internal force), ``q(v) = q_n + h[(1 - theta) v_n + theta v]``,
   ``K_eff = M + (theta h)^2 K_t``, ``v_free = v^k - K_eff^-1 R(v^k)``,
   boundary compliance ``G_b = (K_eff^-1)_bb``; rigid bodies ``K_eff = M``,
   force-driven walls a 1-dof mass along their normal;
3.-4. NLGS on ``u = u_free + W r`` (see :mod:`deckrun.solver.nlgs`);
5. ``v^{k+1} = v_free + K_eff^-1 H^T r``; converged when the relative
   residual ``|R(v^{k+1}) - H^T r|_inf / |scale|_inf <= newton_tol``
   (scale: momentum M v, internal, external and contact impulses of the body);
   re-detect at ``q_m`` with a larger alert when ``theta h |v|`` exceeds
   the alert distance (a contact farther than alert could close).
   Then ``q_{n+1} = q_n + h[(1 - theta) v_n + theta v_{n+1}]``.

Reactions are impulses over the step (``r = force * h``, N s/m); every
force this module reports is ``r / h`` (N/m per unit thickness).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from deckrun.bodies import RIGID, SOFT, BodyStore, Wall, rotation
from deckrun.errors import NumericalFailure
from deckrun.solver import condensation_kernels as CK
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.nlgs import ContactProblem, NORMS, solve_nlgs
from deckrun.solver.rotation_stabilisation import FollowerRotation

STATUS_NAMES = ("open", "stick", "slip")


@dataclass
class SolverSettings:
    """Settings of the time stepper and the contact solver.

    theta : Moreau-Jean parameter in [0.5, 1].
    tol : NLGS tolerance on ``norm`` ("Quad", "Maxm", "QM/16").
    max_sweeps : NLGS sweep cap per solve (hits are reported in the stats).
    check_every : sweeps between convergence checks.
    relax : NLGS relaxation omega in (0, 2).
    newton_tol, newton_max : soft-body Newton relative residual tolerance
        and iteration cap.
    detect_every : steps between detections (only 1 is supported).
    alert : detection alert distance, m (None: 0.05 x the smallest
        particle diameter).
    adaptive : redo a failed step at h / sqrt 2, grow h by sqrt 2 after
        ``grow_after`` good steps up to the requested h; ``h_min`` (s)
        stops the cutting (default requested h / 1000).
    cap_is_failure : with ``adaptive``, a sweep-cap hit also cuts the step.
    scramble, seed : shuffle the contact order every sweep (seeded).
    max_overlap : a detected penetration deeper than this fraction of the
        smaller particle diameter raises NumericalFailure naming the pair
        (the exact Signorini condition would remove it within one step at a
        speed overlap / (theta h)).
    recovery_speed : m/s or None; when set, penetrations are removed at
        most at this speed (gap term clipped to -recovery_speed), a gentle
        separation of initially overlapping particles.
    """

    theta: float = 0.5
    tol: float = 1e-4
    norm: str = "Quad"
    max_sweeps: int = 2000
    check_every: int = 10
    relax: float = 1.0
    newton_tol: float = 1e-4
    newton_max: int = 20
    detect_every: int = 1
    alert: float | None = None
    adaptive: bool = False
    grow_after: int = 10
    h_min: float | None = None
    cap_is_failure: bool = True
    scramble: bool = True
    seed: int = 2026
    max_overlap: float = 0.02
    recovery_speed: float | None = None
    follower_trigger: float = -0.5

    def validate(self):
        if not 0.5 <= self.theta <= 1.0:
            raise ValueError(f"theta must be in [0.5, 1], got {self.theta}")
        if self.norm not in NORMS:
            raise ValueError(f"norm must be one of {', '.join(NORMS)}, got {self.norm!r}")
        if not 0.0 < self.relax < 2.0:
            raise ValueError(f"relax must be in (0, 2), got {self.relax}")
        if self.tol <= 0 or self.max_sweeps < 1 or self.check_every < 1 or self.newton_max < 1:
            raise ValueError("tol > 0, max_sweeps >= 1, check_every >= 1, newton_max >= 1 needed")
        if self.detect_every != 1:
            raise ValueError("detect_every other than 1 is not supported yet")


@dataclass
class StepStats:
    """What one step did.

    step, time (s, after the step), h (s, the step actually taken);
    sweeps (NLGS sweeps summed over Newton iterations), sweeps_last (of the
    final solve), error (final NLGS error in the chosen norm), converged
    (final NLGS met tol), cap_hit (some NLGS solve in this step hit
    max_sweeps), newton_iterations, newton_error (final relative residual);
    n_contacts (nodal contacts detected), n_active (carrying load),
    n_stick, n_slip; redetections; retries (adaptive cuts before success);
    tangential_updates (local updates that changed a tangential impulse,
    0 when mu = 0); bodies_factored (soft-body K_eff factorisations, summed
    over Newton iterations: bodies already converged keep theirs);
    newton_restarts (1 when Newton was restarted from q_n after its start
    from q_n + h v_n failed); timings in s: t_detection, t_fem (internal forces and
    tangents), t_condensation (K_eff, Cholesky, G_b, free velocities),
    t_nlgs, t_total.
    """

    step: int = 0
    time: float = 0.0
    h: float = 0.0
    sweeps: int = 0
    sweeps_last: int = 0
    error: float = 0.0
    converged: bool = True
    cap_hit: bool = False
    newton_iterations: int = 0
    newton_error: float = 0.0
    n_contacts: int = 0
    n_active: int = 0
    n_stick: int = 0
    n_slip: int = 0
    redetections: int = 0
    retries: int = 0
    tangential_updates: int = 0
    bodies_factored: int = 0
    newton_restarts: int = 0
    t_detection: float = 0.0
    t_fem: float = 0.0
    t_condensation: float = 0.0
    t_nlgs: float = 0.0
    t_total: float = 0.0


@dataclass
class ContactForces:
    """Nodal contacts of the last step and their forces (N/m, per unit thickness).

    body_a, body_b (nc,) (wall w as -1-w), node_a (nc,), point (nc, 2) m,
    normal (nc, 2) (B -> A), force (nc, 2) N/m: force on A (B gets -force),
    f_n, f_t (nc,) N/m: components along n and t = (-n_y, n_x);
    gap (nc,) m at the detection configuration q_m; gap_end (nc,) m the
    end-of-step estimate g_m + theta h u_n; status (nc,) int8 0 open /
    1 stick / 2 slip (see :data:`STATUS_NAMES`).
    """

    body_a: np.ndarray
    body_b: np.ndarray
    node_a: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    gap: np.ndarray
    gap_end: np.ndarray
    status: np.ndarray


@dataclass
class PairForces:
    """Per interacting pair: ``first`` (particle, the smaller index of two
    particles), ``second`` (the other particle or a wall code -1-w);
    force (np, 2) N/m: total force on ``first`` from ``second`` (the sum of
    the pair's nodal forces); f_n, f_t (np,) N/m: sums of the nodal normal
    and tangential components, each in its contact's frame turned so that
    the normal points towards ``first`` (t = (-n_y, n_x) of that normal) --
    i.e. the components of the force on ``first``; gap (np,) m:
    the smallest end-of-step nodal gap; n_nodes (np,) nodal contacts,
    n_active (np,) load-bearing; status (np,) int8: 0 open (no load),
    2 slip (any active node slips), 1 stick otherwise."""

    first: np.ndarray
    second: np.ndarray
    force: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    gap: np.ndarray
    n_nodes: np.ndarray
    n_active: np.ndarray
    status: np.ndarray


class _Layout:
    """Solver bodies and their contact dof spaces for one step."""

    def __init__(self, store: BodyStore):
        nbody = store.nbody
        self.body_sbody = np.full(nbody, -1, np.int64)
        self.body_nb = np.zeros(nbody, np.int64)
        nd = []
        self.group_sbody0 = []
        s = 0
        for grp in store.groups:
            self.group_sbody0.append(s)
            for i, g in enumerate(grp.ids):
                self.body_sbody[g] = s
                self.body_nb[g] = grp.nb
                nd.append(2 * grp.nb)
                s += 1
        self.rigid_sbody0 = s
        for i, g in enumerate(store.rigid.ids):
            self.body_sbody[g] = s
            nd.append(3)
            s += 1
        self.wall_sbody = np.full(len(store.walls), -1, np.int64)
        for w, wall in enumerate(store.walls):
            if wall.mode == "force":
                self.wall_sbody[w] = s
                nd.append(1)
                s += 1
        self.ns = s
        self.nd = np.array(nd, np.int64)
        self.dof_off = np.concatenate([[0], np.cumsum(self.nd)]).astype(np.int64)
        self.g_off = np.concatenate([[0], np.cumsum(self.nd ** 2)]).astype(np.int64)
        self.G = np.zeros(int(self.g_off[-1]))
        self.vfree = np.zeros(int(self.dof_off[-1]))

    def group_G(self, gi, grp):
        """View of group gi's G blocks, (B, 2nb, 2nb)."""
        s0 = self.group_sbody0[gi]
        m = 2 * grp.nb
        a = self.g_off[s0]
        return self.G[a:a + len(grp) * m * m].reshape(len(grp), m, m)

    def group_dofs(self, gi, grp, flat):
        s0 = self.group_sbody0[gi]
        m = 2 * grp.nb
        a = self.dof_off[s0]
        return flat[a:a + len(grp) * m].reshape(len(grp), m)


class Engine:
    """A scene of rigid and soft particles between walls, stepped by NSCD.

    Quick use::

        eng = Engine(theta=0.5, tol=1e-4)          # SolverSettings fields
        eng.add_wall((-1, 0), (1, 0), normal=(0, 1))
        ids = eng.add_soft_group(mesh, material, "T3-ANP", centres, diameters)
        eng.set_gravity((0, -9.81))
        eng.set_friction(particle_particle=0.4, particle_wall=0.0)
        stats = eng.step(1e-4)                     # -> StepStats
        forces = eng.contact_forces()              # nodal, force on A (N/m)

    Scene: ``add_rigid_disk``, ``add_rigid_polygon``, ``add_soft_group``,
    ``add_wall`` (kinematic), ``add_force_wall``, ``add_box``,
    ``set_wall_velocity``, ``set_wall_force``, ``set_gravity``,
    ``set_friction``, ``configure`` (solver settings), ``make_soft``
    (rigid -> soft with the rigid velocity field).
    State: ``time``, ``step_count``, ``cap_hits``, ``last_stats``, ``store``, ``snapshot``
    (the :class:`~deckrun.bodies.BodyStore`), ``soft_positions``,
    ``soft_velocities``, ``soft_displacements``, ``rigid_pose``,
    ``rigid_velocity``, ``particle_summary``, ``kinetic_energy``,
    ``strain_energy``, ``contact_forces``, ``pair_forces``,
    ``body_contact_forces``, ``wall_forces``, ``wall_normal_forces``.
    Restart: ``solver_state`` / ``load_solver_state`` (plus ``store``).

    Global body indices are the creation order of particles (rigid or soft)
    and never change (``make_soft`` keeps them); wall indices are the
    creation order of walls.  Forces are per unit thickness (N/m).
    """

    def __init__(self, settings: SolverSettings | None = None, detector=None, **kw):
        self.store = BodyStore()
        self.settings = replace(settings or SolverSettings(), **kw)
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
        self.h_current = None
        self._good_steps = 0
        self._rng = np.array([((int(self.settings.seed) * 0x9E3779B97F4A7C15) | 1)
                              % (1 << 64)], np.uint64)
        self._contacts = None
        self._r = np.zeros((0, 2))
        self._status = np.zeros(0, np.int8)
        self._gap_end = np.zeros(0)
        self._h_last = None
        self._keys = np.zeros(0, np.int64)
        self._cache = {}
        self.last_stats = None

    # ------------------------------------------------------------ scene setup
    def configure(self, **kw):
        """Change solver settings (names of :class:`SolverSettings`)."""
        self.settings = replace(self.settings, **kw)
        self.settings.validate()
        self._cache.clear()

    def set_gravity(self, g):
        """Gravity vector (2,), m/s^2."""
        self.store.gravity = np.asarray(g, float).reshape(2)

    def set_friction(self, particle_particle=0.0, particle_wall=0.0):
        """Coulomb coefficients between particles and between particles and walls."""
        if particle_particle < 0 or particle_wall < 0:
            raise ValueError("friction coefficients must be >= 0")
        self.mu_pp = float(particle_particle)
        self.mu_pw = float(particle_wall)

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
            from deckrun.bodies import polygon_area_centroid_inertia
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
        self._cache.clear()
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
        """Four kinematic walls (bottom, right, top, left); returns their indices."""
        o = 0.5 * max(xmax - xmin, ymax - ymin) if overhang is None else overhang
        return [self.add_wall((xmin - o, ymin), (xmax + o, ymin), (0, 1)),
                self.add_wall((xmax, ymin - o), (xmax, ymax + o), (-1, 0)),
                self.add_wall((xmax + o, ymax), (xmin - o, ymax), (0, -1)),
                self.add_wall((xmin, ymax + o), (xmin, ymin - o), (1, 0))]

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
        self._cache.clear()
        self._forget_warm_start()

    def _forget_warm_start(self):
        """Drop the previous step's reactions as a warm start: contact keys
        index nodes by their local boundary number, which means another node
        once a rigid polygon's vertex k becomes a soft boundary (its corners
        are not nodes 0..k-1) or once the number of boundary nodes changes."""
        self._keys = np.zeros(0, np.int64)

    # ------------------------------------------------------------ accessors
    @property
    def nbody(self):
        return self.store.nbody

    def alert(self):
        """Detection alert distance, m (settings.alert or 0.05 x the smallest diameter)."""
        if self.settings.alert is not None:
            return float(self.settings.alert)
        d = list(self.store.rigid.diameter) + [x for g in self.store.groups for x in g.diameter]
        return 0.05 * (min(d) if d else 1.0)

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
        :class:`~deckrun.bodies.ParticleSummary`)."""
        return self.store.particle_summary()

    def snapshot(self, alert=None):
        """The contact :class:`~deckrun.contact.snapshot.GeometrySnapshot` of
        the current configuration (alert in m, default :meth:`alert`)."""
        return self.store.snapshot(self.alert() if alert is None else alert)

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
            z = np.zeros(0)
            zi = np.zeros(0, np.int64)
            return ContactForces(zi, zi, zi, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)),
                                 z, z, z, z, np.zeros(0, np.int8))
        h = self._h_last
        fn = self._r[:, 0] / h
        ft = self._r[:, 1] / h
        t = c.tangent
        force = fn[:, None] * c.normal + ft[:, None] * t
        return ContactForces(c.body_a.copy(), c.body_b.copy(), c.node_a.copy(), c.point.copy(),
                             c.normal.copy(), force, fn, ft, c.gap.copy(), self._gap_end.copy(),
                             self._status.copy())

    def pair_forces(self) -> PairForces:
        """Forces per particle pair (and particle-wall pair): sums of nodal forces."""
        cf = self.contact_forces()
        a, b = cf.body_a, cf.body_b
        swap = (b >= 0) & (b < a)
        first = np.where(swap, b, a)
        second = np.where(swap, a, b)
        sign = np.where(swap, -1.0, 1.0)
        key = np.stack([first, second], 1)
        if key.shape[0] == 0:
            uniq = np.zeros((0, 2), np.int64)
            inv = np.zeros(0, np.int64)
        else:
            uniq, inv = np.unique(key, axis=0, return_inverse=True)
            inv = inv.ravel()
        npair = uniq.shape[0]
        force = np.zeros((npair, 2))
        np.add.at(force, inv, sign[:, None] * cf.force)
        fn = np.zeros(npair)
        ft = np.zeros(npair)
        np.add.at(fn, inv, cf.f_n)
        np.add.at(ft, inv, cf.f_t)
        gap = np.full(npair, np.inf)
        np.minimum.at(gap, inv, cf.gap_end)
        nn = np.bincount(inv, minlength=npair)
        active = cf.status > 0
        na = np.bincount(inv, weights=active.astype(float), minlength=npair).astype(np.int64)
        ns = np.bincount(inv, weights=(cf.status == 2).astype(float), minlength=npair)
        status = np.where(na == 0, 0, np.where(ns > 0, 2, 1)).astype(np.int8)
        return PairForces(uniq[:, 0].copy(), uniq[:, 1].copy(), force, fn, ft, gap, nn, na, status)

    def body_contact_forces(self):
        """Net contact force on every particle, (nbody, 2) N/m, from the
        impulses actually applied to its dofs (H^T r / h)."""
        b = getattr(self, "_body_force", None)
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
        the warm start), as plain numpy arrays and numbers."""
        c = self._contacts
        contacts = None if c is None else {k: getattr(c, k).copy() for k in (
            "body_a", "body_b", "node_a", "seg_b", "xi_b", "point", "normal", "gap")}
        return dict(time=self.time, step_count=self.step_count, cap_hits=self.cap_hits,
                    h_current=self.h_current, h_request=getattr(self, "_h_request", None),
                    good_steps=self._good_steps, rng=self._rng.copy(), contacts=contacts,
                    r=self._r.copy(), status=self._status.copy(), gap_end=self._gap_end.copy(),
                    keys=self._keys.copy(), h_last=self._h_last, mu=(self.mu_pp, self.mu_pw),
                    gravity=self.store.gravity.copy())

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
        self._good_steps = state["good_steps"]
        self._rng = np.array(state["rng"], np.uint64)
        cs = state["contacts"]
        self._contacts = None if cs is None else ContactSet(**cs)
        self._r = np.array(state["r"])
        self._status = np.array(state["status"])
        self._gap_end = np.array(state["gap_end"])
        self._keys = np.array(state["keys"])
        self._h_last = state["h_last"]
        self.mu_pp, self.mu_pw = state["mu"]
        self.store.gravity = np.array(state["gravity"])
        self._cache.clear()

    # ------------------------------------------------------------ stepping
    def step(self, h=None) -> StepStats:
        """Advance one step of (at most) ``h`` seconds; returns its stats.

        With ``adaptive`` the step actually taken may be smaller (see
        ``stats.h``); failures cut it by sqrt 2 and retry; without it any
        failure raises :class:`NumericalFailure` and leaves the state of
        the last good step untouched.
        """
        s = self.settings
        if h is None:
            if self.h_current is None:
                raise ValueError("give a time step h (s) for the first step")
            h = self.h_current if s.adaptive else self._h_request
        self._h_request = float(h)
        if not h > 0:
            raise ValueError(f"time step must be > 0, got {h}")
        if not s.adaptive:
            saved = self._save()
            try:
                return self._step_once(float(h), 0)
            except NumericalFailure:
                self._restore(saved)
                raise
        h_max = float(h)
        h_try = h_max if self.h_current is None else min(self.h_current, h_max)
        h_min = s.h_min if s.h_min is not None else h_max * 1e-3
        retries = 0
        while True:
            saved = self._save()
            try:
                st = self._step_once(h_try, retries)
                if st.cap_hit and s.cap_is_failure:
                    raise NumericalFailure(
                        f"NLGS hit max_sweeps = {s.max_sweeps} (error {st.error:.3g} > tol "
                        f"{s.tol:g}) at step {self.step_count}")
            except NumericalFailure as err:
                self._restore(saved)
                h_next = h_try / math.sqrt(2.0)
                if h_next < h_min:
                    raise NumericalFailure(
                        f"{err} -- and the adaptive step reached h_min = {h_min:.3g} s; lower "
                        f"h_min, loosen tol / raise max_sweeps, or reduce the loading rate") from err
                h_try = h_next
                retries += 1
                self._good_steps = 0
                continue
            self._good_steps += 1
            if self._good_steps >= s.grow_after:
                h_try = min(h_try * math.sqrt(2.0), h_max)
                self._good_steps = 0
            self.h_current = h_try
            return st

    def _save(self):
        st = self.store
        return dict(
            rigid=(st.rigid.position.copy(), st.rigid.angle.copy(), st.rigid.velocity.copy()),
            groups=[(g.u.copy(), g.v.copy(), None if g.f_int is None else g.f_int.copy())
                    for g in st.groups],
            walls=[(w.a.copy(), w.b.copy(), w.velocity.copy()) for w in st.walls],
            contacts=(self._contacts, self._r, self._status, self._gap_end, self._keys, self._h_last),
            time=self.time, step=self.step_count, cap=self.cap_hits)

    def _restore(self, sv):
        st = self.store
        st.rigid.position, st.rigid.angle, st.rigid.velocity = sv["rigid"]
        for g, (u, v, f) in zip(st.groups, sv["groups"]):
            g.u, g.v, g.f_int = u, v, f
        for w, (a, b, v) in zip(st.walls, sv["walls"]):
            w.a, w.b, w.velocity = a, b, v
        (self._contacts, self._r, self._status, self._gap_end, self._keys,
         self._h_last) = sv["contacts"]
        self.time, self.step_count, self.cap_hits = sv["time"], sv["step"], sv["cap"]

    def _contact_keys(self, c):
        nw = len(self.store.walls)
        M = self.store.nbody + nw + 1
        nverts = int(np.diff(self.store.rigid.vert_offsets).max(initial=0))
        nbmax = 1 + max([g.nb for g in self.store.groups] + [nverts, 1])
        return (c.body_a * M + (c.body_b + nw)) * (nbmax + 1) + (c.node_a + 1)

    def _detect(self, alert, rp_m, ra_m, soft_xm, wall_shift):
        snap = self.store.snapshot(alert, rp_m, ra_m, soft_xm, wall_shift)
        contacts = self.detector(snap)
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
                    f"at {where}; separate the particles, or set recovery_speed for a gentle "
                    "separation (and raise max_overlap)")
        return contacts

    def _diameters(self):
        st = self.store
        d = np.zeros(st.nbody)
        d[st.rigid.ids] = st.rigid.diameter
        for grp in st.groups:
            d[grp.ids] = grp.diameter
        return d

    def _build_problem(self, lay, contacts, rp_m, h, mu_pp, mu_pw):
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
        if nc:
            NK.contact_map(contacts.body_a, contacts.body_b, contacts.node_a, contacts.seg_b,
                                  contacts.xi_b, contacts.point, contacts.normal, contacts.gap,
                                  kind, lay.body_sbody, lay.body_nb, centre, lay.wall_sbody, wn, wv,
                                  sb, ld, cn, ct, ukn, ukt)
        mu = np.where(contacts.body_b < 0, mu_pw, mu_pp).astype(float)
        gap_rate = contacts.gap / (self.settings.theta * h)
        if self.settings.recovery_speed is not None:
            gap_rate = np.maximum(gap_rate, -float(self.settings.recovery_speed))
        return ContactProblem(sb, ld, cn, ct, ukn, ukt, gap_rate, mu, lay.nd, lay.dof_off,
                              lay.g_off, lay.G, lay.vfree)

    def _warm_start(self, contacts, h):
        nc = contacts.nc
        r0 = np.zeros((nc, 2))
        if self._contacts is None or self._keys.size == 0 or nc == 0:
            return r0
        keys = self._contact_keys(contacts)
        order = np.argsort(self._keys)
        sk = self._keys[order]
        pos = np.searchsorted(sk, keys)
        pos = np.minimum(pos, sk.size - 1)
        hit = sk[pos] == keys
        r0[hit] = self._r[order[pos[hit]]] * (h / self._h_last)
        return r0

    def _step_once(self, h, retries) -> StepStats:
        s = self.settings
        st = self.store
        th = s.theta
        stats = StepStats(step=self.step_count + 1, h=h, retries=retries)
        t_start = time.perf_counter()
        alert = self.alert()
        g = st.gravity
        # ---- 1. detection configuration q_m
        t0 = time.perf_counter()
        rv = st.rigid.velocity
        rp_m = st.rigid.position + (1 - th) * h * rv[:, :2]
        ra_m = st.rigid.angle + (1 - th) * h * rv[:, 2]
        soft_xm = [grp.X + grp.u + (1 - th) * h * grp.v for grp in st.groups]
        nw = len(st.walls)
        wall_shift = np.array([(1 - th) * h * w.velocity for w in st.walls]).reshape(nw, 2)
        contacts = self._detect(alert, rp_m, ra_m, soft_xm, wall_shift)
        stats.t_detection += time.perf_counter() - t0
        mu_pp = self.mu_pp
        mu_pw = self.mu_pw
        lay = _Layout(st)
        # ---- rigid bodies and force walls: K_eff = M, constant in the step
        nr = len(st.rigid)
        if nr:
            r0 = lay.rigid_sbody0
            dof = lay.dof_off[r0:r0 + nr]
            goff = lay.g_off[r0:r0 + nr]
            vfr = rv.copy()
            vfr[:, :2] += h * g
            for k in range(3):
                lay.vfree[dof + k] = vfr[:, k]
            lay.G[goff] = 1.0 / st.rigid.mass
            lay.G[goff + 4] = 1.0 / st.rigid.mass
            lay.G[goff + 8] = 1.0 / st.rigid.inertia
        for w, wall in enumerate(st.walls):
            sbw = lay.wall_sbody[w]
            if sbw >= 0:
                lay.vfree[lay.dof_off[sbw]] = wall.normal_speed + h * wall.force / wall.mass
                lay.G[lay.g_off[sbw]] = 1.0 / wall.mass
        # ---- soft groups: per-group work arrays
        gw = []
        for gi, grp in enumerate(st.groups):
            B, n = len(grp), grp.n
            key = (gi, B)
            c = self._cache.get(key)
            if c is None:
                c = dict(perm=CK.boundary_last_permutation(n, grp.boundary),
                         K=np.empty((B, 2 * n, 2 * n)), A=np.empty((B, 2 * n, 2 * n)),
                         f=np.empty((B, 2 * n)), info=np.empty(B, np.int64), h=None,
                         T=np.empty((B, 2 * grp.nb, 2 * grp.nb)))
                self._cache[key] = c
            gw.append(c)
            if grp.f_int is None and B:
                t0 = time.perf_counter()
                f, _ = self._fem(grp, grp.u, False, c)
                grp.f_int = f.copy()
                stats.t_fem += time.perf_counter() - t0
        fext = [np.repeat(grp.mass, 2, axis=1) * np.tile(g, grp.n)[None, :] for grp in st.groups]
        prob = self._build_problem(lay, contacts, rp_m, h, mu_pp, mu_pw)
        r_warm = self._warm_start(contacts, h)
        soft = any(len(grp) for grp in st.groups)
        # Newton starts at v^0 = v_n (q^0 = q_n + h v_n); if that predicted
        # configuration cannot be factorised or inverts an element, or Newton
        # fails, it restarts once from q^0 = q_n (v^0 = -(1 - theta)/theta v_n)
        for attempt in range(2 if soft else 1):
            try:
                if attempt == 0:
                    v_k = [grp.v.copy() for grp in st.groups]
                else:
                    v_k = [-(1 - th) / th * grp.v for grp in st.groups]
                    stats.newton_restarts += 1
                r = r_warm.copy() if r_warm.shape[0] == prob.nc else np.zeros((prob.nc, 2))
                P_full = [np.zeros((len(grp), 2 * grp.n)) for grp in st.groups]
                vfree_full = [None] * len(st.groups)
                newton_ok = False
                res_err = 0.0
                for k in range(s.newton_max + 1):
                    # residual at v_k and (k == 0 or nonlinear) tangent
                    res_err = 0.0
                    for gi, grp in enumerate(st.groups):
                        if len(grp) == 0:
                            continue
                        c = gw[gi]
                        u_k = grp.u + h * ((1 - th) * grp.v + th * v_k[gi])
                        linear = grp.material.kind == "linear"
                        need_K = (not linear) or c["h"] != (h, th)
                        # at k > 0 the force alone decides convergence; the tangent is
                        # assembled below only if another iteration is needed
                        with_K = need_K and k == 0
                        t0 = time.perf_counter()
                        u_k = u_k.reshape(len(grp), grp.n, 2)
                        f_k, K_k = self._fem(grp, u_k, with_K, c)
                        stats.t_fem += time.perf_counter() - t0
                        c["u_k"] = u_k
                        if k == 0:
                            c["follow"] = None if linear else FollowerRotation(
                                K_k, grp.X + u_k, grp.mass, (th * h) ** 2, trigger=s.follower_trigger)
                        follow = c["follow"]
                        M2 = np.repeat(grp.mass, 2, axis=1)
                        dv = (v_k[gi] - grp.v).reshape(len(grp), -1)
                        R = M2 * dv - h * ((1 - th) * (fext[gi] - grp.f_int) + th * (fext[gi] - f_k))
                        if follow:
                            R += h * th * follow.force((u_k - grp.u).reshape(len(grp), -1))
                        c["R"] = R
                        c["f_k"] = f_k
                        if k > 0:
                            resid = R - P_full[gi]
                            scale = (np.abs(M2 * v_k[gi].reshape(len(grp), -1)).max(1)
                                     + h * np.abs(f_k).max(1) + h * np.abs(grp.f_int).max(1)
                                     + h * np.abs(fext[gi]).max(1) + np.abs(P_full[gi]).max(1) + 1e-300)
                            e = np.abs(resid).max(1) / scale
                            res_err = max(res_err, float(e.max()))
                            # per-body Newton: only bodies not yet converged get a new
                            # tangent; the others keep their factorisation (a
                            # modified Newton step for them)
                            c["which"] = np.flatnonzero(e > s.newton_tol) if need_K else None
                        else:
                            c["which"] = None
                        c["needs_factor"] = need_K
                        c["needs_K"] = need_K and k > 0
                    if k > 0 and res_err <= s.newton_tol:
                        newton_ok = True
                        break
                    if k == s.newton_max:
                        break
                    for gi, grp in enumerate(st.groups):
                        c = gw[gi]
                        if len(grp) and c.get("needs_K", False):
                            t0 = time.perf_counter()
                            w = c["which"]
                            if w.size == len(grp):
                                f_k, _ = self._fem(grp, c["u_k"], True, c)
                                c["f_k"] = f_k
                                c["which"] = None
                            elif w.size:
                                c["K_sub"] = self._tangent_subset(grp, w, c["u_k"][w])
                            stats.t_fem += time.perf_counter() - t0
                    # ---- condensation per group
                    for gi, grp in enumerate(st.groups):
                        B = len(grp)
                        if B == 0:
                            continue
                        c = gw[gi]
                        t0 = time.perf_counter()
                        w = c.get("which")
                        if c.get("needs_factor", False) and w is None:
                            if c["follow"]:
                                c["follow"].add_tangent(c["K"])
                            CK.build_keff(c["K"], grp.mass, (th * h) ** 2, c["perm"], c["A"])
                            G = lay.group_G(gi, grp)
                            CK.factor_boundary_compliance(c["A"], 2 * grp.nb, G, c["info"], work=c["T"])
                            self._check_factor(grp, c["info"], np.arange(B), stats)
                            c["G"] = G.copy()
                            c["h"] = (h, th) if grp.material.kind == "linear" else None
                            stats.bodies_factored += B
                        elif c.get("needs_factor", False) and w.size:
                            if c["follow"]:
                                c["follow"].add_tangent(c["K_sub"], w)
                            A_sub = np.empty((w.size,) + c["A"].shape[1:])
                            CK.build_keff(c["K_sub"], grp.mass[w], (th * h) ** 2, c["perm"], A_sub)
                            G_sub = np.empty((w.size,) + c["G"].shape[1:])
                            info = np.empty(w.size, np.int64)
                            CK.factor_boundary_compliance(A_sub, 2 * grp.nb, G_sub, info)
                            self._check_factor(grp, info, w, stats)
                            c["A"][w] = A_sub
                            c["G"][w] = G_sub
                            lay.group_G(gi, grp)[...] = c["G"]
                            stats.bodies_factored += w.size
                        else:
                            lay.group_G(gi, grp)[...] = c["G"]
                        c["needs_factor"] = False
                        rhs = c["R"][:, c["perm"]].copy()
                        CK.cholesky_solve(c["A"], rhs)
                        corr = np.empty_like(rhs)
                        corr[:, c["perm"]] = rhs
                        vf = v_k[gi].reshape(B, -1) - corr
                        vfree_full[gi] = vf
                        vb = vf.reshape(B, grp.n, 2)[:, grp.boundary, :]
                        lay.group_dofs(gi, grp, lay.vfree)[...] = vb.reshape(B, -1)
                        stats.t_condensation += time.perf_counter() - t0
                    # ---- contact solve and velocities v^{k+1}
                    r, move = self._contact_solve(prob, r, lay, gw, vfree_full, P_full, v_k, stats)
                    if move > alert and stats.redetections < 3:
                        # a pair farther than alert at q_m could close within the
                        # step: detect again at q_m with a larger alert and re-solve
                        t0 = time.perf_counter()
                        alert = 2.0 * move
                        keys_old = self._contact_keys(contacts)
                        contacts = self._detect(alert, rp_m, ra_m, soft_xm, wall_shift)
                        keys_new = self._contact_keys(contacts)
                        r_new = np.zeros((contacts.nc, 2))
                        if keys_old.size and keys_new.size:
                            o = np.argsort(keys_old)
                            pos = np.minimum(np.searchsorted(keys_old[o], keys_new), keys_old.size - 1)
                            hit = keys_old[o][pos] == keys_new
                            r_new[hit] = r[o[pos[hit]]]
                        prob = self._build_problem(lay, contacts, rp_m, h, mu_pp, mu_pw)
                        stats.redetections += 1
                        stats.t_detection += time.perf_counter() - t0
                        r, _ = self._contact_solve(prob, r_new, lay, gw, vfree_full, P_full, v_k, stats)
                    if not st.groups or all(len(gr) == 0 for gr in st.groups):
                        newton_ok = True
                        stats.newton_iterations = k + 1
                        break
                    stats.newton_iterations = k + 1
                stats.newton_error = res_err
                if not newton_ok:
                    raise NumericalFailure(
                        f"Newton did not converge in newton_max = {s.newton_max} iterations at step "
                        f"{stats.step} (t = {self.time:.6g} s, h = {h:.3g} s): relative residual "
                        f"{res_err:.3g} > newton_tol = {s.newton_tol:g}; reduce h (or enable adaptive), "
                        "or raise newton_max")
                break
            except NumericalFailure:
                if attempt == 1 or not soft:
                    raise
        if stats.newton_iterations == 0:
            stats.newton_iterations = 1
        # ---- 5. update the state
        vc = getattr(self, "_vc", lay.vfree)
        if contacts.nc == 0:
            vc = lay.vfree
        new_rv = None
        if nr:
            new_rv = np.stack([vc[dof + j] for j in range(3)], 1)
        for gi, grp in enumerate(st.groups):
            if len(grp) == 0:
                continue
            if not np.all(np.isfinite(v_k[gi])):
                bad = int(grp.ids[np.flatnonzero(~np.all(np.isfinite(v_k[gi]), axis=(1, 2)))[0]])
                raise NumericalFailure(f"non-finite velocity of body {bad} at step {stats.step}; "
                                       "reduce h")
        if new_rv is not None and not np.all(np.isfinite(new_rv)):
            bad = int(st.rigid.ids[np.flatnonzero(~np.all(np.isfinite(new_rv), axis=1))[0]])
            raise NumericalFailure(f"non-finite velocity of rigid body {bad} at step {stats.step}")
        for gi, grp in enumerate(st.groups):
            if len(grp) == 0:
                continue
            grp.u = grp.u + h * ((1 - th) * grp.v + th * v_k[gi])
            grp.v = v_k[gi]
            grp.f_int = gw[gi]["f_k"].copy()
        if nr:
            st.rigid.position = st.rigid.position + h * ((1 - th) * rv[:, :2] + th * new_rv[:, :2])
            st.rigid.angle = st.rigid.angle + h * ((1 - th) * rv[:, 2] + th * new_rv[:, 2])
            st.rigid.velocity = new_rv
        for w, wall in enumerate(st.walls):
            sbw = lay.wall_sbody[w]
            if sbw >= 0:
                s_new = float(vc[lay.dof_off[sbw]])
                s_old = wall.normal_speed
                wall.translate(h * ((1 - th) * s_old + th * s_new) * wall.normal)
                wall.velocity = s_new * wall.normal
            else:
                wall.translate(h * wall.velocity)
        # ---- contact state for users
        un = prob.ukn.copy()
        if contacts.nc:
            used = prob.sb >= 0
            idx = np.where(used, lay.dof_off[np.maximum(prob.sb, 0)] + prob.ld, 0)
            un += np.sum(np.where(used, prob.cn * vc[idx], 0.0), axis=1)
        # status: open (no load); slip when on the Coulomb cone and sliding
        # (|u_t| above 1e-9 of the largest contact-space speed + |g| h); else stick.
        # Frictionless contacts that carry load report slip.
        status = np.zeros(contacts.nc, np.int8)
        if contacts.nc:
            ut = prob.ukt.copy()
            ut += np.sum(np.where(used, prob.ct * vc[idx], 0.0), axis=1)
            vscale = 1e-9 * (np.abs(vc).max(initial=0.0) + np.abs(prob.ukt).max(initial=0.0)
                             + np.linalg.norm(g) * h) + 1e-300
            on_cone = np.abs(r[:, 1]) >= prob.mu * r[:, 0] * (1 - 1e-9)
            sliding = (prob.mu == 0.0) | (on_cone & (np.abs(ut) > vscale))
            status[r[:, 0] > 0.0] = 1
            status[(r[:, 0] > 0.0) & sliding] = 2
        p_last = np.zeros_like(lay.vfree)
        if contacts.nc:
            NK.contact_space_impulse_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, lay.dof_off, p_last,
                                            not np.all(prob.mu == 0.0))
        self._body_force = self._net_forces(lay, p_last, contacts, r, h)
        self._contacts = contacts
        self._r = r
        self._status = status
        self._gap_end = contacts.gap + th * h * un
        self._keys = self._contact_keys(contacts)
        self._h_last = h
        self.time += h
        self.step_count += 1
        if stats.cap_hit:
            self.cap_hits += 1
        stats.time = self.time
        stats.n_contacts = contacts.nc
        stats.n_active = int(np.count_nonzero(status))
        stats.n_stick = int(np.count_nonzero(status == 1))
        stats.n_slip = int(np.count_nonzero(status == 2))
        stats.t_total = time.perf_counter() - t_start
        self.last_stats = stats
        return stats

    def _check_factor(self, grp, info, which, stats):
        bad = np.flatnonzero(info >= 0)
        if bad.size:
            raise NumericalFailure(
                f"K_eff of body {int(grp.ids[which[bad[0]]])} is not positive definite at step "
                f"{stats.step} (Cholesky row {int(info[bad[0]])}); the tangent lost stability: "
                "reduce h or the loading rate")

    def _tangent_subset(self, grp, which, u_sub):
        """Tangent (len(which), 2n, 2n) of the group members ``which``."""
        from deckrun.fem.assembly import internal_force_and_tangent
        try:
            _, K = internal_force_and_tangent(grp.formulation, grp.material,
                                              np.ascontiguousarray(grp.X[which]), grp.elements,
                                              np.ascontiguousarray(u_sub), need_tangent=True)
        except NumericalFailure as err:
            raise NumericalFailure(f"{err} (numbered within bodies {grp.ids[which].tolist()[:8]}.., "
                                   f"step {self.step_count + 1}); reduce h or the loading rate") from err
        return K

    def _contact_solve(self, prob, r, lay, gw, vfree_full, P_full, v_k, stats):
        """NLGS on the current problem, then the soft bodies' velocities
        ``v = v_free + K_eff^-1 H^T r`` (v_k, P_full updated in place).
        Returns (r, largest theta h |v| over the bodies, m)."""
        s = self.settings
        st = self.store
        h = stats.h
        t0 = time.perf_counter()
        prob.G = lay.G
        prob.vfree = lay.vfree
        out = solve_nlgs(prob, r, tol=s.tol, norm=s.norm, max_sweeps=s.max_sweeps,
                         check_every=s.check_every, relax=s.relax, scramble=s.scramble,
                         rng_state=self._rng)
        stats.t_nlgs += time.perf_counter() - t0
        r = out.r
        stats.sweeps += out.sweeps
        stats.sweeps_last = out.sweeps
        stats.error = out.error
        stats.converged = out.converged
        stats.tangential_updates += out.tangential_updates
        if not out.converged:
            stats.cap_hit = True
        t0 = time.perf_counter()
        p = np.zeros_like(lay.vfree)
        if prob.nc:
            NK.contact_space_impulse_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, lay.dof_off, p,
                                            not np.all(prob.mu == 0.0))
        th = s.theta
        move = 0.0
        for gi, grp in enumerate(st.groups):
            B = len(grp)
            if B == 0:
                continue
            c = gw[gi]
            pb = lay.group_dofs(gi, grp, p)
            Pf = np.zeros((B, grp.n, 2))
            Pf[:, grp.boundary, :] = pb.reshape(B, grp.nb, 2)
            P_full[gi] = Pf.reshape(B, -1)
            rhs = P_full[gi][:, c["perm"]].copy()
            CK.cholesky_solve(c["A"], rhs)
            corr = np.empty_like(rhs)
            corr[:, c["perm"]] = rhs
            v_k[gi] = (vfree_full[gi] + corr).reshape(B, grp.n, 2)
            move = max(move, th * h * float(np.abs(v_k[gi]).max()))
        stats.t_condensation += time.perf_counter() - t0
        self._vc = out.vc
        nr = len(st.rigid)
        if nr:
            dof = lay.dof_off[lay.rigid_sbody0:lay.rigid_sbody0 + nr]
            vrig = np.stack([out.vc[dof + j] for j in range(3)], 1)
            move = max(move, th * h * float(np.max(np.abs(vrig[:, :2]).max(1)
                                                   + np.abs(vrig[:, 2]) * st.rigid.radius)))
        return r, move

    def _fem(self, grp, u, need_K, c):
        """Internal force (B, 2n) and, if ``need_K``, tangent (B, 2n, 2n).

        Linear elasticity has f = K u with a constant K: it is assembled
        once and reused (a batched mat-vec instead of an assembly)."""
        from deckrun.fem.assembly import internal_force_and_tangent
        if grp.material.kind == "linear":
            if c.get("K_lin") is None:
                _, K = internal_force_and_tangent(grp.formulation, grp.material, grp.X, grp.elements,
                                                  np.zeros_like(grp.X), need_tangent=True)
                c["K_lin"] = K.copy()
            c["K"][...] = c["K_lin"] if need_K else c["K"]
            B = len(grp)
            np.matmul(c["K_lin"], np.ascontiguousarray(u).reshape(B, -1, 1), out=c["f"].reshape(B, -1, 1))
            return c["f"], (c["K"] if need_K else None)
        try:
            f, K = internal_force_and_tangent(grp.formulation, grp.material, grp.X, grp.elements,
                                              np.ascontiguousarray(u), need_tangent=need_K,
                                              out_f=c["f"], out_K=c["K"] if need_K else None)
        except NumericalFailure as err:
            raise NumericalFailure(f"{err} (group of body {int(grp.ids[0])}.., step "
                                   f"{self.step_count + 1}); reduce h or the loading rate") from err
        return f, K
