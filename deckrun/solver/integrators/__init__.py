"""The integrator styles: one module each, registered by name on import
(:mod:`deckrun.solver.integrator` imports every module of this package the
first time a style is looked up)."""
