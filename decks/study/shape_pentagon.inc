# regular pentagons (the paper's R_0 = 0.8648); included by in.study
variable   particle_shape string "polygon 5"
