# disks; included by in.study
variable   particle_shape string disk
