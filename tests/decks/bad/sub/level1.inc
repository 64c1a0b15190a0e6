# level 1
include level2.inc
