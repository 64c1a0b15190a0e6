# Shared body of the regression scenes: a small assembly, jammed rigid by
# jam.inc and stored in ${name}_jammed.restart, compressed soft to P/E =
# 0.01. The including deck sets name, shape, mu and N. The soft stage
# starts from the stored jammed state because the rigid jamming of 16
# particles is chaotic: any change of rounding in its solves (the order of
# a sum) moves the jammed phi by up to 1e-2 and Z by up to 0.4 (measured:
# regression/README.md), the spread of the jammed states themselves.
read_restart ${name}_jammed.restart
friction   particle-particle ${mu} particle-wall 0.0
solver     nlgs tol 1e-4 theta 0.5
compress   isotropic inertial 1.0e-2
thermo     20 step time phi phi_initial P P_stress PE Z gamma R theta eps eps_l nlgs_sweeps nlgs_error
compute    pstress particle_stress every 20 file pstress
run        until PE >= 0.01 max_steps 3000
