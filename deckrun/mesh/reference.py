"""The reference mesh shared by every particle of one shape.

See docs/architecture.md, "Reference meshes": a ``ReferenceMesh`` is meshed
once per (shape, n_sides, target element count, element type) at
circumdiameter d = 1 with its centroid at the origin, and a particle of
diameter d, angle a and centre c has reference coordinates
``X = c + d * R(a) @ nodes`` (``quality.place``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EXIT_DECK_ERROR, DeckrunError

ELEMENT_TYPES = ("T3", "T6")
#: "mesh": a grain read from a file (``deckrun.mesh.user_shape``)
SHAPES = ("disk", "polygon", "mesh")
NODES_PER_ELEMENT = {"T3": 3, "T6": 6}


class MeshError(DeckrunError):
    """A reference mesh with the requested parameters cannot be made (element
    count out of tolerance, minimum angle too small, unknown parameters).
    The message names the parameters and what to change."""

    exit_status = EXIT_DECK_ERROR


def normalise_element_type(element_type: str) -> str:
    """Mesh element type (``"T3"`` or ``"T6"``) for a mesh element type or a
    FEM formulation name: a formulation gives the mesh its declaration needs
    (``deckrun.fem.formulations``: ``T3-ANP`` the plain T3 mesh, ``T6-ANP``
    the T6 mesh)."""
    name = str(element_type).upper()
    if name in ELEMENT_TYPES:
        return name
    # the declarations import nothing heavy; imported here so that the mesh
    # package does not load deckrun.fem (numba) on import
    from ..fem.formulations import DECLARATIONS, FORMULATIONS
    declared = DECLARATIONS.get(name)
    if declared is None:
        raise MeshError(f"unknown element type {element_type!r}; expected "
                        f"{', '.join(ELEMENT_TYPES + tuple(f for f in FORMULATIONS if f not in ELEMENT_TYPES))}")
    return declared.mesh_element_type


@dataclass(frozen=True, eq=False)
class ReferenceMesh:
    """A triangle mesh of a unit-circumdiameter disk, regular n-gon or user shape.

    Attributes
    ----------
    nodes : ndarray(shape=[n, 2], float64) coordinates for circumdiameter 1,
        centroid at the origin (dimensionless: scaled by the diameter)
    elements : ndarray(shape=[m, 3] or [m, 6], int64) node indices; T3: three
        corners counter-clockwise; T6: three corners ccw, then the mid-side
        nodes of edges 01, 12, 20
    element_type : ``"T3"`` or ``"T6"``
    boundary : ndarray(shape=[nb], int64) boundary node indices, one
        counter-clockwise loop (T6: mid-side nodes included, in order). As
        built by ``deckrun.mesh`` the loop starts at the first corner
        (polygon) or at the node on the +x axis (disk), and the boundary
        nodes are numbered first: ``boundary == arange(nb)``.
    corners : ndarray(shape=[k], int64) the polygon's corner nodes in ccw
        order, corner j at polar angle pi/2 + 2 pi j / k (empty for disks;
        for a user shape the boundary nodes where the boundary turns by more
        than ``user_shape.CORNER_TURN``)
    shape : ``"disk"``, ``"polygon"`` or ``"mesh"`` (read from a file by
        ``deckrun.mesh.user_shape``: diameter = twice the circumradius about
        the area centroid)
    n_sides : number of sides (0 for a disk or a user shape)

    Arrays are read-only: one mesh is shared by every particle.
    """

    nodes: np.ndarray
    elements: np.ndarray
    element_type: str
    boundary: np.ndarray
    corners: np.ndarray
    shape: str
    n_sides: int

    def __post_init__(self):
        nodes = np.array(self.nodes, dtype=np.float64, order="C")
        elements = np.array(self.elements, dtype=np.int64, order="C")
        boundary = np.array(self.boundary, dtype=np.int64).reshape(-1)
        corners = np.array(self.corners, dtype=np.int64).reshape(-1)
        if self.element_type not in ELEMENT_TYPES:
            raise MeshError(f"element_type must be T3 or T6, got {self.element_type!r}")
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise MeshError(f"nodes must have shape (n, 2), got {nodes.shape}")
        k = NODES_PER_ELEMENT[self.element_type]
        if elements.ndim != 2 or elements.shape[1] != k:
            raise MeshError(f"{self.element_type} elements must have shape (m, {k}), "
                            f"got {elements.shape}")
        n = len(nodes)
        for name, idx in (("elements", elements), ("boundary", boundary), ("corners", corners)):
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise MeshError(f"{name} refer to nodes outside 0..{n - 1}")
        if self.shape not in SHAPES:
            raise MeshError(f"shape must be disk, polygon or mesh, got {self.shape!r}")
        n_sides = int(self.n_sides)
        if (self.shape == "polygon") != (n_sides != 0) or (n_sides != 0 and n_sides < 3):
            raise MeshError(f"n_sides {n_sides} does not fit shape {self.shape}")
        for arr in (nodes, elements, boundary, corners):
            arr.setflags(write=False)
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "elements", elements)
        object.__setattr__(self, "boundary", boundary)
        object.__setattr__(self, "corners", corners)
        object.__setattr__(self, "n_sides", n_sides)

    @property
    def n_nodes(self) -> int:
        """Number of nodes n."""
        return len(self.nodes)

    @property
    def n_elements(self) -> int:
        """Number of triangles m."""
        return len(self.elements)

    @property
    def n_boundary(self) -> int:
        """Number of boundary nodes nb (T6: corners and mid-sides)."""
        return len(self.boundary)

    @property
    def corner_elements(self) -> np.ndarray:
        """ndarray(shape=[m, 3]): the three corner nodes of every element."""
        return self.elements[:, :3]

    def __repr__(self) -> str:
        kind = f"{self.n_sides}-gon" if self.shape == "polygon" else self.shape
        return (f"ReferenceMesh({kind}, {self.element_type}, {self.n_elements} elements, "
                f"{self.n_nodes} nodes, {self.n_boundary} boundary nodes)")
