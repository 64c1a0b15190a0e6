"""Time stepping and contact solution (Moreau-Jean theta scheme + NLGS).

* :mod:`deckrun.solver.engine` -- :class:`Engine`, the scene, its contact
  state and accessors; ``Engine.step`` calls the integrator;
* :mod:`deckrun.solver.integrator` -- the integrator style base class and
  ``register``; :mod:`deckrun.solver.integrator_styles` -- their lookup;
  the styles in :mod:`deckrun.solver.integrators` (``dynamic``: Moreau-Jean,
  ``quasistatic``: load-increment backward Euler), built on the step
  mechanics of :mod:`deckrun.solver.moreau_jean` and the policies of
  :mod:`deckrun.solver.step_policies`;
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

The package imports none of its modules: import what you use from its
module (``from deckrun.solver.engine import Engine``), so that importing a
kernel module does not load the engine.
"""
