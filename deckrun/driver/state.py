"""The current state of a scene as plain numpy arrays (the Python API's
``Simulation.state()``).

:func:`scene_state` copies what the engine holds now -- particles, their
mesh nodes, the contacts of the last step, the walls -- and the thermo
values of the current state into one frozen :class:`State`. Nothing here
changes the scene: a reference state the scene does not have yet (before
its first run or ``prepare jam``) is made for this call only and not kept,
so asking for the state never changes what a later run measures.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from deckrun.driver import observe
from deckrun.solver.bodies import SOFT
from deckrun.solver.records import ContactForces


@dataclass(frozen=True)
class State:
    """One moment of a scene (N particles, nc nodal contacts, w walls), SI units.

    step, time : engine step count and physical time (s)
    centre : (N, 2) m, area centroid of each particle's current shape
    velocity : (N, 2) m/s, centre-of-mass velocity
    diameter : (N,) m, circumdiameter as created
    area : (N,) m^2, current area
    soft : (N,) bool, the particle is a finite-element body now (False: rigid)
    nodes : N arrays (n_i, 2) m, the current mesh node positions of each
        soft particle (reference + displacement); (0, 2) for a rigid one
    contacts : :class:`deckrun.solver.records.ContactForces` of the last
        step: body_a, body_b (nc,) (wall w as -1 - w), point (nc, 2) m,
        normal (nc, 2), force (nc, 2) N/m on A, f_n, f_t (nc,) N/m, gap,
        gap_end (nc,) m, status (nc,) 0 open / 1 stick / 2 slip
    walls : (w, 2, 2) m, each wall's segment end points
    wall_normal : (w, 2), unit normal pointing into the domain
    wall_velocity : (w, 2) m/s
    wall_force : (w,) N/m, compressive normal force from the particles
    box : (4,) m, (xmin, xmax, ymin, ymax) of the box walls (the
        particles' bounding box when there are none)
    thermo : thermo keyword -> value of the current state, for the
        ``thermo`` command's columns (NaN where undefined, e.g. Z before
        any contact carries a force)
    """

    step: int
    time: float
    centre: np.ndarray
    velocity: np.ndarray
    diameter: np.ndarray
    area: np.ndarray
    soft: np.ndarray
    nodes: tuple
    contacts: ContactForces
    walls: np.ndarray
    wall_normal: np.ndarray
    wall_velocity: np.ndarray
    wall_force: np.ndarray
    box: np.ndarray
    thermo: dict = field(default_factory=dict)

    @property
    def n_particles(self) -> int:
        """N, the number of particles."""
        return int(len(self.diameter))


def empty_state() -> State:
    """The state of a scene with no bodies (before any engine command)."""
    z2 = np.zeros((0, 2))
    return State(step=0, time=0.0, centre=z2, velocity=z2.copy(), diameter=np.zeros(0),
                 area=np.zeros(0), soft=np.zeros(0, bool), nodes=(), contacts=ContactForces.empty(),
                 walls=np.zeros((0, 2, 2)), wall_normal=z2.copy(), wall_velocity=z2.copy(),
                 wall_force=np.zeros(0), box=np.array([0.0, 1.0, 0.0, 1.0]), thermo={})


def scene_state(scene, thermo_names) -> State:
    """The :class:`State` of ``scene`` (a :class:`deckrun.driver.scene.Scene`)
    now, with the thermo values of ``thermo_names``."""
    engine = scene.engine
    store = engine.store
    summary = engine.particle_summary()
    soft = store.kind == SOFT
    nodes = tuple(engine.soft_positions(b).copy() if soft[b] else np.zeros((0, 2))
                  for b in range(store.nbody))
    ref, output = scene.reference_now()
    walls = store.walls
    thermo = output.values(list(thermo_names)) if thermo_names and store.nbody else {}
    return State(
        step=int(engine.step_count), time=float(engine.time),
        centre=summary.centroid.copy(), velocity=summary.velocity.copy(),
        diameter=np.asarray(ref.diameter, float).copy(), area=summary.area.copy(),
        soft=soft.copy(), nodes=nodes, contacts=engine.contact_forces(),
        walls=np.array([[w.a, w.b] for w in walls], float).reshape(-1, 2, 2),
        wall_normal=np.array([w.normal for w in walls], float).reshape(-1, 2),
        wall_velocity=np.array([w.velocity for w in walls], float).reshape(-1, 2),
        wall_force=engine.wall_normal_forces() if walls else np.zeros(0),
        box=np.asarray(observe.current_box(engine, ref, summary), float).copy(),
        thermo={k: v if isinstance(v, int) else float(v) for k, v in thermo.items()})
