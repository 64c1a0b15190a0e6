"""Reference meshes cached in memory and on disk, keyed by their parameters.

``reference_mesh(...)`` is the one entry point: it returns the mesh from an
in-process table, else from ``<cache>/meshes/<key>.npz``, else generates it
with gmsh and stores it. A disk hit neither imports nor initialises gmsh.

The cache folder is ``$DECKRUN_CACHE_DIR/meshes`` when that variable is set,
else ``$XDG_CACHE_HOME/deckrun/meshes``, else ``~/.cache/deckrun/meshes``.
Files are written atomically (temporary file + ``os.replace``), so parallel
runs may share the folder; an unreadable or stale file (other
``FORMAT_VERSION``) is regenerated, and a folder that cannot be written only
costs the caching (a warning).
"""

from __future__ import annotations

import os
import warnings
import zipfile
from pathlib import Path

import numpy as np

from ..geometry.shapes import check_shape
from ..io.atomic import atomic_path
from .reference import MeshError, ReferenceMesh, normalise_element_type

# bump when the mesh generation or the stored layout changes: old files are ignored
FORMAT_VERSION = 1

_memory: dict[str, ReferenceMesh] = {}


def cache_dir() -> Path:
    """Folder of cached meshes (see module docstring); not created here."""
    root = os.environ.get("DECKRUN_CACHE_DIR")
    if root:
        return Path(root).expanduser() / "meshes"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "deckrun" / "meshes"


def mesh_key(shape: str, n_sides: int, n_elements: int, element_type: str,
             tolerance: float = 0.10, min_angle: float = 20.0,
             boundary_nodes: int | None = None) -> str:
    """File-name-safe key of a reference mesh's parameters (+ format version)."""
    kind = "disk" if shape == "disk" else f"polygon{n_sides}"
    graded = "" if boundary_nodes is None else f"_b{int(boundary_nodes)}"
    return (f"{kind}_m{n_elements}{graded}_{element_type}_tol{tolerance:g}_angle{min_angle:g}"
            f"_v{FORMAT_VERSION}")


def clear_memory_cache() -> None:
    """Forget the meshes held in this process (the disk cache is kept)."""
    _memory.clear()


def save_mesh(path, mesh: ReferenceMesh, info: dict | None = None) -> None:
    """Store ``mesh`` (and a few generation facts) as an ``.npz``, atomically."""
    info = info or {}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, nodes=mesh.nodes, elements=mesh.elements, boundary=mesh.boundary,
                     corners=mesh.corners, element_type=np.str_(mesh.element_type),
                     shape=np.str_(mesh.shape), n_sides=np.int64(mesh.n_sides),
                     format_version=np.int64(FORMAT_VERSION),
                     info_keys=np.array(list(info.keys()), dtype=str),
                     info_values=np.array([str(v) for v in info.values()], dtype=str))


def load_mesh(path) -> ReferenceMesh:
    """Read a mesh stored by ``save_mesh``; raises ``ValueError`` if the file
    is from another format version or is damaged."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if int(data["format_version"]) != FORMAT_VERSION:
                raise ValueError(f"{path}: mesh format {int(data['format_version'])}, "
                                 f"expected {FORMAT_VERSION}")
            return ReferenceMesh(nodes=data["nodes"], elements=data["elements"],
                                 element_type=str(data["element_type"]),
                                 boundary=data["boundary"], corners=data["corners"],
                                 shape=str(data["shape"]), n_sides=int(data["n_sides"]))
    except (KeyError, OSError, zipfile.BadZipFile, EOFError, MeshError) as exc:
        raise ValueError(f"{path}: unreadable cached mesh ({exc})") from exc


def reference_mesh(shape: str = "polygon", n_sides: int = 5, n_elements: int = 92,
                   element_type: str = "T3", *, tolerance: float = 0.10,
                   min_angle: float = 20.0, boundary_nodes: int | None = None,
                   use_disk_cache: bool = True) -> ReferenceMesh:
    """The shared reference mesh of a shape (circumdiameter 1, centroid at 0).

    Parameters
    ----------
    shape, n_sides : ``"disk"``, or ``"polygon"`` with ``n_sides >= 3``
    n_elements : target number of triangles (the paper: 92); the result is
        within ``tolerance`` (relative, default 10%) of it
    element_type : ``"T3"``, ``"T3-ANP"`` (same mesh as T3), ``"T6"`` or ``"T6-ANP"``
        (same mesh as T6)
    min_angle : every element corner angle is at least this (degrees)
    boundary_nodes : None for a uniform mesh; else the number of boundary
        (corner) nodes of a mesh graded toward the boundary
        (``gmsh_mesher.generate_reference_mesh``)
    use_disk_cache : read and write the on-disk cache (``cache_dir()``)

    Returns the same object for the same parameters within one process.
    Raises ``MeshError`` for impossible parameters.
    """
    try:
        shape, n_sides = check_shape(shape, n_sides)
    except ValueError as exc:
        raise MeshError(str(exc)) from None
    element_type = normalise_element_type(element_type)
    if int(n_elements) != n_elements or n_elements < 1:
        raise MeshError(f"target element count must be a positive integer, got {n_elements!r}")
    n_elements = int(n_elements)
    if not (0.0 < tolerance < 1.0):
        raise MeshError(f"element count tolerance must be in (0, 1), got {tolerance}")
    if boundary_nodes is not None and (int(boundary_nodes) != boundary_nodes or boundary_nodes < 3):
        raise MeshError(f"boundary node count must be an integer >= 3, got {boundary_nodes!r}")
    key = mesh_key(shape, n_sides, n_elements, element_type, tolerance, min_angle, boundary_nodes)
    if key in _memory:
        return _memory[key]
    path = cache_dir() / f"{key}.npz"
    mesh = None
    if use_disk_cache and path.exists():
        try:
            mesh = load_mesh(path)
        except ValueError as exc:
            warnings.warn(f"regenerating mesh: {exc}", RuntimeWarning, stacklevel=2)
    if mesh is None:
        from .gmsh_mesher import generate_reference_mesh   # imports gmsh lazily
        mesh, info = generate_reference_mesh(shape, n_sides, n_elements, element_type,
                                             tolerance=tolerance, min_angle=min_angle,
                                             boundary_nodes=boundary_nodes)
        if use_disk_cache:
            try:
                save_mesh(path, mesh, info)
            except OSError as exc:
                warnings.warn(f"mesh cache {path.parent} not writable ({exc}); "
                              "meshes will be regenerated next run", RuntimeWarning,
                              stacklevel=2)
    _memory[key] = mesh
    return mesh
