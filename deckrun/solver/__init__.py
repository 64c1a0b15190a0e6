"""Time stepping and contact solution (Moreau-Jean theta scheme + NLGS).

* :mod:`deckrun.solver.engine` -- :class:`Engine`, the scene and its step;
* :mod:`deckrun.solver.nlgs` -- the nonlinear Gauss-Seidel contact solver
  (conventions: impulses r = force * h, gap-anticipated Signorini, exact
  Coulomb);
* :mod:`deckrun.solver.nlgs_kernels`, :mod:`deckrun.solver.condensation_kernels`
  -- the numba kernels (contact map, local Delassus, sweep; K_eff Cholesky
  and boundary compliance G_b);
* :mod:`deckrun.solver.scenes` -- small meshes and scenes for tests and
  benchmarks.
"""

from deckrun.solver.engine import (STATUS_NAMES, ContactForces, Engine, PairForces,
                                   SolverSettings, StepStats)

__all__ = ["Engine", "SolverSettings", "StepStats", "ContactForces", "PairForces",
           "STATUS_NAMES"]
