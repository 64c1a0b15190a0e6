units si
seed 1
solver nlgs tol 1e-4 theta 1.5
