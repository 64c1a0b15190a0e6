# Shared body of the regression scenes: a small assembly jammed rigid, then
# compressed soft. The including deck sets shape, mu and N.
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
compress   isotropic inertial 1.0e-2
thermo     20 step time phi phi_initial P P_stress PE Z gamma R theta eps eps_l nlgs_sweeps nlgs_error
compute    pstress particle_stress every 20 file pstress
run        until PE >= 0.01 max_steps 3000
