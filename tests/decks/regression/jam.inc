# The rigid preparation of the regression scenes: a small assembly placed
# (seeded) and jammed rigid under the wall stress S = 1e-4 E. It writes
# ${name}_jammed.restart, which the regression decks start from (see
# compaction.inc): `python tests/decks/regression_runs.py --jam` runs it.
# The including deck sets name, shape, mu and N.
units      si
seed       11
variable   E      equal 1.0e6
material   rubber neohookean E ${E} nu 0.495 density 1000
particles  create ${N} shape ${shape} diameter 1.0e-3 spread 0.8 1.2 material rubber
mesh       triangles 92 formulation T3-ANP
friction   particle-particle ${mu} particle-wall 0.0
walls      box
solver     nlgs tol 1e-4 theta 0.5
prepare    jam stress $(1.0e-4*v_E)
write_restart ${name}_jammed.restart
