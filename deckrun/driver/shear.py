"""The shear protocols on an :class:`~deckrun.solver.engine.Engine`.

:class:`BiaxialShear` shears the walled box; :class:`SimpleShear` keeps
the history of a periodic cell's simple shear (the cell drives itself,
``PeriodicCell.set_pressure``) for the same residual-state test, in the
shear strain gamma_s and tau/p.

After ``prepare jam`` (and optionally ``compress isotropic``) the box's
two axial walls (bottom, top) move towards each other at a constant speed
v each (the axial strain rate 2 v / H), while the lateral stress sigma_3
is held: the left wall is fixed and the right wall is driven by the force
``sigma_3 H`` (N/m), H the current box height, updated before every step
(:meth:`BiaxialShear.before_step`). Holding one lateral wall removes the
undamped horizontal drift of the whole assembly that two force-driven
walls leave (as in ``prepare jam``); the stress state is the same.

The strains are measured from the box when the shear started
(:attr:`BiaxialShear.box0`); the history of (eps_a, q/p, phi) recorded
after every step feeds the residual-state test
(:func:`deckrun.analysis.shear.residual_state`).

Units SI, per unit thickness (2D): forces N/m, masses kg/m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from deckrun.analysis.shear import (ResidualState, axial_strain, residual_state,
                                    stress_ratio)
from deckrun.contact.snapshot import box_walls
from deckrun.driver.protocol import box_of, wall_lengths
from deckrun.geometry import polygon_geometry

#: the residual-state test's defaults (``shear ... residual_window W qp_tol T
#: phi_tol T``): the last 5 % of a 30 % shear; tolerances an order of
#: magnitude below the residual q/p and phi differences between N = 500
#: pentagons and disks (0.21 and 0.033, docs/shear.md)
RESIDUAL_WINDOW = 0.05
RESIDUAL_QP_TOL = 0.02
RESIDUAL_PHI_TOL = 0.002
#: the axial walls' overhang at the shear's start, in box widths on each
#: side: the right wall may travel this far outwards before the corners open
AXIAL_OVERHANG = 1.0


def particle_area(store) -> float:
    """Total current area of the particles of a body store, m^2: a rigid
    body's is its mass over its density (m = rho A, fixed), a soft group's
    the area of its boundary loops, in one batched call per group (the
    per-particle ``particle_summary`` took 21 ms for 100 rigid pentagons,
    more than the quasi-static step itself)."""
    rigid = store.rigid
    area = float(np.sum(rigid.mass / rigid.density)) if len(rigid.mass) else 0.0
    for grp in store.groups:
        if len(grp):
            area += float(np.sum(polygon_geometry(grp.positions()[:, grp.boundary, :]).area))
    return area


@dataclass
class BiaxialShear:
    """One biaxial shear: its drive and its recorded history.

    lateral_stress : float, Pa   sigma_3 held on the lateral walls
    speed : float, m/s           inward speed of each axial wall
    inertial : float | None      the inertial number the speed was set by
    wall_mass : float, kg/m      mass of the force-driven right wall
    box0 : ndarray(shape=[4]), m the box (xmin, xmax, ymin, ymax) at the start
    window, qp_tol, phi_tol      the residual-state test (``residual_state``)
    eps_a, q_p, phi : list of float   the history, one sample per step
    """

    lateral_stress: float
    speed: float
    inertial: float | None
    wall_mass: float
    box0: np.ndarray
    window: float = RESIDUAL_WINDOW
    qp_tol: float = RESIDUAL_QP_TOL
    phi_tol: float = RESIDUAL_PHI_TOL
    eps_a: list = field(default_factory=list)
    q_p: list = field(default_factory=list)
    phi: list = field(default_factory=list)

    def start(self, engine, walls) -> None:
        """Set the walls ``walls`` (left, right, bottom, top indices) going:
        the axial walls lengthened to overhang the box by
        :data:`AXIAL_OVERHANG` widths on each side (the right wall moves
        out as the assembly dilates), left fixed, right force-driven,
        bottom and top kinematic at ``speed`` inward."""
        xmin, xmax, ymin, ymax = box_of(engine, walls)
        overhang = AXIAL_OVERHANG * max(xmax - xmin, ymax - ymin)
        wall_a, wall_b, _ = box_walls(xmin, ymin, xmax, ymax, overhang)
        for w, a, b in zip(walls, wall_a, wall_b):
            engine.store.walls[w].a = a.copy()
            engine.store.walls[w].b = b.copy()
        left, right, bottom, top = walls
        engine.set_wall_velocity(left, (0.0, 0.0))
        engine.set_wall_velocity(bottom, (0.0, self.speed))
        engine.set_wall_velocity(top, (0.0, -self.speed))
        engine.set_wall_force(right, self.lateral_force(engine, walls), mass=self.wall_mass)

    def lateral_force(self, engine, walls) -> float:
        """sigma_3 H (N/m), H the current box height."""
        box = box_of(engine, walls)
        return float(self.lateral_stress * (box[3] - box[2]))

    def before_step(self, engine, walls) -> None:
        """Make the right wall's force follow the current box height."""
        engine.store.walls[walls[1]].force = self.lateral_force(engine, walls)

    def after_step(self, engine, walls, row, values) -> None:
        """Record this step's sample from the walls and the particles' areas
        (every step; ``row``, the thermo row printed if any, and ``values``,
        the outputs' thermo values by name, are a simple shear's sources)."""
        box = box_of(engine, walls)
        s = engine.wall_normal_forces()[list(walls)] / wall_lengths(box)
        q_p = stress_ratio(0.5 * (s[2] + s[3]), 0.5 * (s[0] + s[1]))
        phi = particle_area(engine.store) / ((box[1] - box[0]) * (box[3] - box[2]))
        self.record(axial_strain(box, self.box0), q_p, phi)

    def at_run_end(self, row, values) -> None:
        """Nothing: the last step's sample is the end state."""

    def record(self, eps_a: float, q_p: float, phi: float) -> None:
        """Keep one sample of the history."""
        self.eps_a.append(float(eps_a))
        self.q_p.append(float(q_p))
        self.phi.append(float(phi))

    def residual(self) -> ResidualState:
        """The residual-state test over the recorded history."""
        return residual_state(self.eps_a, self.q_p, self.phi, self.window, self.qp_tol,
                              self.phi_tol)

    def run_info(self) -> dict:
        """What run.json keeps of the shear (the residual state at the time of asking)."""
        return {"lateral_stress": self.lateral_stress, "axial_speed": self.speed,
                "inertial": self.inertial, "box0": [float(v) for v in self.box0],
                "eps_a": self.eps_a[-1] if self.eps_a else None,
                "residual": self.residual().as_dict()}


@dataclass
class SimpleShear:
    """The history of a periodic cell's simple shear at constant normal stress.

    pressure : float, Pa         the normal stress held on the cell
    speed : float, m/s           the tilt speed of a2 (the top edge against the bottom)
    inertial : float | None      the inertial number the shear rate was set by
    window, qp_tol, phi_tol      the residual-state test, in shear strain and tau/p
    gamma_s, tau_p, phi : list of float   the history, one sample per thermo row
    """

    pressure: float
    speed: float
    inertial: float | None
    window: float = RESIDUAL_WINDOW
    qp_tol: float = RESIDUAL_QP_TOL
    phi_tol: float = RESIDUAL_PHI_TOL
    gamma_s: list = field(default_factory=list)
    tau_p: list = field(default_factory=list)
    phi: list = field(default_factory=list)
    #: the thermo keywords one sample is read from (``record``'s order)
    sample_keywords = ("gamma_s", "tau_p", "phi")
    box0 = None                   # no box: the analysis reference keeps no shear box

    def before_step(self, engine, walls) -> None:
        """Nothing: the cell's own drive holds the normal stress."""

    def after_step(self, engine, walls, row, values) -> None:
        """Record a sample on the steps that print a thermo row (``row``, its
        values; None on the others): taken every step, the Love-Weber stress
        of tau_p costs a snapshot, a third of a rigid 16-pentagon step."""
        if row is not None:
            self._record_row(row, values)

    def at_run_end(self, row, values) -> None:
        """Record the end state's row when the run printed one after its last step."""
        if row is not None:
            self._record_row(row, values)

    def _record_row(self, row, values) -> None:
        """One sample from a thermo row, or from ``values`` (names -> dict) for
        the keywords the row does not hold."""
        if not all(k in row for k in self.sample_keywords):
            row = values(list(self.sample_keywords))
        self.record(*(row[k] for k in self.sample_keywords))

    def record(self, gamma_s: float, tau_p: float, phi: float) -> None:
        """Keep one sample of the history."""
        self.gamma_s.append(float(gamma_s))
        self.tau_p.append(float(tau_p))
        self.phi.append(float(phi))

    def residual(self) -> ResidualState:
        """The residual-state test over the recorded history: the window in
        shear strain, the trend of tau/p held to ``qp_tol``."""
        return residual_state(self.gamma_s, self.tau_p, self.phi, self.window, self.qp_tol,
                              self.phi_tol, strain="gamma_s", ratio="tau_p")

    def run_info(self) -> dict:
        """What run.json keeps of the shear (the residual state at the time of asking)."""
        return {"mode": "simple", "pressure": self.pressure, "tilt_speed": self.speed,
                "inertial": self.inertial,
                "gamma_s": self.gamma_s[-1] if self.gamma_s else None,
                "residual": self.residual().as_dict()}
