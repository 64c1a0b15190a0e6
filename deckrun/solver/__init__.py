"""Time stepping and contact solution (Moreau-Jean theta scheme + NLGS).

* :mod:`deckrun.solver.engine` -- :class:`Engine`, the scene, its contact
  state and accessors; ``Engine.step`` calls the integrator;
* :mod:`deckrun.solver.integrator` -- the integrator protocol and registry;
  :mod:`deckrun.solver.moreau_jean` (dynamics) and
  :mod:`deckrun.solver.quasistatic` (load-increment backward Euler);
* :mod:`deckrun.solver.rotation_stabilisation` -- the load-stiffness
  correction that keeps K_eff of compressed bodies positive definite;
* :mod:`deckrun.solver.bodies` -- the body store (rigid bodies, soft
  groups, walls) the engine steps;
* :mod:`deckrun.solver.records`, :mod:`deckrun.solver.layout` -- step and
  force records, the contact dof layout (settings: ``EngineSettings`` in
  :mod:`deckrun.settings`);
* :mod:`deckrun.solver.nlgs` -- the nonlinear Gauss-Seidel contact solver
  (conventions: impulses r = force * h, gap-anticipated Signorini, exact
  Coulomb);
* :mod:`deckrun.solver.nlgs_kernels`, :mod:`deckrun.solver.condensation_kernels`
  -- the numba kernels (contact map, local Delassus, sweep; K_eff Cholesky
  and boundary compliance G_b);
(small meshes and scenes for tests and benchmarks: :mod:`deckrun.testing`).
"""

from deckrun.solver.engine import Engine
from deckrun.solver.records import STATUS_NAMES, ContactForces, PairForces, StepStats
from deckrun.settings import EngineSettings

__all__ = ["Engine", "EngineSettings", "StepStats", "ContactForces", "PairForces",
           "STATUS_NAMES"]
