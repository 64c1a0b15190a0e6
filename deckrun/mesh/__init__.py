"""Reference meshes of particle shapes (gmsh), their quality, and placement.

``reference_mesh(shape, n_sides, n_elements, element_type)`` returns the
``ReferenceMesh`` shared by every particle of that shape (docs/architecture.md),
cached in memory and on disk so gmsh runs once per shape and machine.
"""

from .cache import (FORMAT_VERSION, cache_dir, clear_memory_cache, load_mesh, mesh_key,
                    reference_mesh, save_mesh)
from .quality import (boundary_length, boundary_node_normals, boundary_normals,
                      boundary_points, boundary_segment_normals, check_mesh,
                      element_angles, element_areas, mesh_area, mesh_centroid, min_angle,
                      place, place_many, triangle_angles, triangle_areas)
from .reference import ELEMENT_TYPES, MeshError, ReferenceMesh, normalise_element_type

__all__ = [
    "ReferenceMesh", "MeshError", "ELEMENT_TYPES", "normalise_element_type",
    "reference_mesh", "cache_dir", "mesh_key", "clear_memory_cache", "load_mesh",
    "save_mesh", "FORMAT_VERSION",
    "element_areas", "mesh_area", "element_angles", "min_angle", "triangle_areas",
    "triangle_angles", "boundary_points", "boundary_length", "boundary_normals",
    "boundary_segment_normals", "boundary_node_normals", "mesh_centroid", "check_mesh",
    "place", "place_many",
]
