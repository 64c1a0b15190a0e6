"""Particle shapes (disk, regular n-gon), polygon area/perimeter/centroid
(``polygon``, the one routine of the code) and random polydisperse packings.

Shapes are sized by circumdiameter; see ``shapes``. ``random_packing``
places particles without overlap in a box; ``read_packing_csv`` /
``write_packing_csv`` bring samples in and out (format in ``packing_csv``).
"""

from .packing import Packing, polydisperse_diameters, random_packing
from .packing_csv import (format_packing_csv, parse_packing_csv, read_packing_csv,
                          write_packing_csv)
from .polygon import PolygonGeometry, polygon_area, polygon_geometry, polygon_perimeter
from .shapes import (circularity, check_shape, disk_boundary, regular_polygon_circularity,
                     regular_polygon_vertices, rotation_matrix, shape_area,
                     shape_circularity, shape_factor, shape_perimeter)

__all__ = [
    "Packing", "random_packing", "polydisperse_diameters",
    "read_packing_csv", "parse_packing_csv", "write_packing_csv", "format_packing_csv",
    "check_shape", "regular_polygon_vertices", "disk_boundary", "shape_area",
    "shape_perimeter", "shape_factor", "shape_circularity",
    "regular_polygon_circularity", "PolygonGeometry", "polygon_geometry", "polygon_area",
    "polygon_perimeter",
    "circularity", "rotation_matrix",
]
