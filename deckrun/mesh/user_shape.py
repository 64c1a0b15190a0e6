"""Particle shapes read from a user's triangle mesh (``mesh read FILE``).

A :class:`UserShape` is a validated, normalised T3 triangulation of one
grain, read with meshio from any 2D triangle mesh it reads (gmsh ``.msh``,
``.vtu``, ``.vtk``, ``.xdmf``, ...). Concave and irregular grains are
allowed; the domain must be one piece without holes.

Normalisation, the meaning of "diameter" for an arbitrary shape: the nodes
are shifted so that the area centroid of the triangles is at the origin
and scaled so that the farthest node is at distance 1/2. The diameter of a
particle of this shape is therefore twice its circumradius about its area
centroid (for a regular polygon, the circumdiameter; for a disk, its
diameter), and ``X = c + d R(a) @ nodes`` places it like every other
shape. The file's length unit does not matter.

Validation (:func:`validate_triangles`), in this order, each failure a
:class:`~deckrun.mesh.reference.MeshError` naming the node or element
(0-based, in the order meshio reads them: for gmsh files the node order of
the file, triangles counted over every triangle block):

* coordinates: finite; a third coordinate, if present, must be 0;
* cells: ``vertex`` and ``line`` cells (gmsh's boundary and point
  elements) are ignored; at least one ``triangle`` block; any other cell
  type of dimension 2 or 3 (quads, ``triangle6``, tetrahedra) is refused;
* every node is used by a triangle;
* no element is given twice (the same three nodes);
* no two nodes coincide (distance <= :data:`DUPLICATE_TOLERANCE` times the
  bounding-box diagonal);
* no element is degenerate (area <= :data:`DEGENERATE_TOLERANCE` times its
  longest edge squared);
* orientation: counter-clockwise elements (positive area) are kept; a mesh
  whose elements are *all* clockwise (a surface meshed with its normal
  along -z) is reversed as a whole, which ``UserShape.reoriented``
  records; clockwise elements among counter-clockwise ones (an inverted or
  folded mesh) are an error naming the first element of the minority;
* conformity: an edge is shared by at most two elements, on opposite sides;
* the boundary (edges used by exactly one element) is exactly one closed
  loop without pinch points: holes and separate parts are errors naming
  their count.

Numbering of the result (the ``ReferenceMesh`` contract): boundary nodes
first, in counter-clockwise loop order, from the first corner (or, for a
shape without corners, the boundary node that comes first in the file);
interior nodes after them in file order. Corners are the boundary nodes
where the boundary turns by more than :data:`CORNER_TURN` degrees, convex
or reflex; they are descriptive (no solver code depends on them).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .quality import triangle_areas
from .reference import MeshError, ReferenceMesh, normalise_element_type

#: two nodes closer than this times the bounding-box diagonal are duplicates
DUPLICATE_TOLERANCE = 1e-9
#: an element whose area is at most this times its longest edge squared is
#: degenerate (its smallest angle is below ~2e-8 rad)
DEGENERATE_TOLERANCE = 1e-8
#: a boundary node is a corner when the boundary turns there by more (degrees)
CORNER_TURN = 25.0
#: a third coordinate larger than this times the bounding-box diagonal is not 0
PLANAR_TOLERANCE = 1e-12

#: meshio cell types that carry no area and are skipped
_IGNORED_CELLS = ("vertex", "line", "line3", "line4", "polyline")


@dataclass(frozen=True, eq=False)
class UserShape:
    """A grain shape from a mesh file, normalised and validated.

    Attributes
    ----------
    name : the name decks use (``shape mesh NAME``)
    source : the file it was read from (as resolved when read)
    nodes : ndarray(shape=[n, 2], float64) normalised coordinates: area
        centroid at the origin, farthest node at distance 1/2 (diameter 1)
    triangles : ndarray(shape=[m, 3], int64) counter-clockwise elements
    n_boundary : number of boundary nodes nb; the boundary loop is nodes
        0 .. nb - 1, counter-clockwise
    corners : ndarray(shape=[k], int64) boundary nodes where the boundary
        turns by more than ``CORNER_TURN`` degrees, in loop order
    area : area at diameter 1 (dimensionless; a particle of diameter d has
        area ``area * d**2``)
    file_diameter : the diameter in the file's own length unit
    reoriented : True when every element was clockwise in the file and the
        node order was reversed
    digest : SHA-256 of the normalised nodes and triangles (identifies the
        shape across restarts)
    """

    name: str
    source: str
    nodes: np.ndarray
    triangles: np.ndarray
    n_boundary: int
    corners: np.ndarray
    area: float
    file_diameter: float
    reoriented: bool
    digest: str

    @property
    def boundary(self) -> np.ndarray:
        """Boundary loop node indices, ndarray(shape=[nb]) (== arange(nb))."""
        return np.arange(self.n_boundary, dtype=np.int64)

    @property
    def boundary_points(self) -> np.ndarray:
        """Boundary vertices in ccw order at diameter 1, ndarray(shape=[nb, 2])."""
        return self.nodes[:self.n_boundary]

    def __repr__(self) -> str:
        return (f"UserShape({self.name!r} from {self.source!r}, {len(self.triangles)} "
                f"triangles, {len(self.nodes)} nodes, {self.n_boundary} boundary nodes)")


# ---------------------------------------------------------------- reading

def read_mesh_file(path, label: str | None = None) -> tuple[np.ndarray, list[tuple[str, np.ndarray]]]:
    """Points and cell blocks of a mesh file, read with meshio.

    Returns (points ndarray(shape=[n, 2 or 3]), [(cell type, ndarray(shape=
    [k, nodes per cell]))...]); ``label`` names the file in messages. Raises ``MeshError`` (never a traceback or
    meshio's own exit) for a missing, unreadable or unknown file. What
    meshio prints while reading (its notes on data it skips) is not shown;
    a failure's message quotes it.
    """
    import meshio

    path = Path(path)
    label = os.fspath(path) if label is None else str(label)
    if path.is_dir():
        raise MeshError(f"'{label}' is a folder, not a mesh file")
    if not path.is_file():
        raise MeshError(f"mesh file not found: '{label}'")
    if path.stat().st_size == 0:
        raise MeshError(f"cannot read mesh file '{label}': the file is empty")
    chatter = io.StringIO()
    try:
        # meshio prints its readers' notes ("Warning: ..." through rich, on
        # stderr) and calls sys.exit when no reader accepts a file: all of it
        # is captured, Python warnings too; a failure below says what it said
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter), \
                warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = lambda message, *rest: chatter.write(f"Warning: {message}\n")
            mesh = meshio.read(path)
    except SystemExit:
        # meshio's own last words are wrapped to the terminal width: say it here
        text = chatter.getvalue()
        said = [ln.strip() for ln in text[:text.find("Error:")].splitlines() if ln.strip()]
        formats = meshio.extension_to_filetypes.get(path.suffix.lower(), ["its format"])
        reason = f"not readable as {' or '.join(formats)}"
        if said:
            reason += f" ({'; '.join(said)})"
        raise MeshError(f"cannot read mesh file '{label}': {reason}") from None
    except meshio.ReadError as exc:
        raise MeshError(f"cannot read mesh file '{label}': {exc}") from None
    except OSError as exc:
        raise MeshError(f"cannot read mesh file '{label}': {exc.strerror or exc}") from None
    except Exception as exc:       # a reader failing on damaged content
        formats = meshio.extension_to_filetypes.get(path.suffix.lower(), ["its format"])
        said = "; ".join(ln.strip() for ln in chatter.getvalue().splitlines() if ln.strip())
        raise MeshError(f"cannot read mesh file '{label}': damaged, truncated or not "
                        f"{' or '.join(formats)} ({type(exc).__name__}: {exc}"
                        f"{'; ' + said if said else ''})") from None
    # a section the reader found unclosed (gmsh's "$Nodes not closed by
    # $EndNodes."): the file ends early; other reader notes stay silent
    unclosed = [ln.strip().removeprefix("Warning:").strip()
                for ln in chatter.getvalue().splitlines() if "not closed" in ln]
    if unclosed:
        raise MeshError(f"cannot read mesh file '{label}': damaged or truncated "
                        f"({'; '.join(unclosed)})")
    blocks = [(str(c.type), np.asarray(c.data)) for c in mesh.cells]
    return np.asarray(mesh.points, dtype=float), blocks


def triangles_of(points, blocks, label: str) -> tuple[np.ndarray, np.ndarray]:
    """The planar nodes (n, 2) and the triangles (m, 3) of meshio's output
    (``read_mesh_file``), checked: finite planar coordinates, triangle cells
    present, no other cells with an area or a volume. ``label`` names the
    file in messages."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3) or len(points) == 0:
        raise MeshError(f"mesh file '{label}': no 2D nodes (points of shape {points.shape})")
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if bad.size:
        raise MeshError(f"mesh file '{label}': node {bad[0]} has a non-finite coordinate")
    if points.shape[1] == 3:
        extent = float(np.linalg.norm(np.ptp(points[:, :2], axis=0)))
        off = np.flatnonzero(np.abs(points[:, 2]) > PLANAR_TOLERANCE * max(extent, 1e-300))
        if off.size:
            raise MeshError(f"mesh file '{label}': node {off[0]} has z = {points[off[0], 2]:g}; "
                            f"a particle mesh must lie in the plane z = 0 "
                            f"({off.size} node(s) off it)")
    other = {}
    triangles = []
    for kind, data in blocks:
        if kind == "triangle":
            triangles.append(np.asarray(data, dtype=np.int64).reshape(-1, 3))
        elif kind not in _IGNORED_CELLS:
            other[kind] = other.get(kind, 0) + len(data)
    if other:
        found = ", ".join(f"{n} '{k}'" for k, n in other.items())
        hint = ("; mesh the grain with first-order triangles ('mesh formulation T6' adds the "
                "mid-side nodes)" if "triangle6" in other else
                "; mesh the grain with triangles only")
        raise MeshError(f"mesh file '{label}': cells other than triangles ({found}){hint}")
    if not triangles:
        kinds = sorted({k for k, _ in blocks})
        raise MeshError(f"mesh file '{label}': no triangle cells (found: "
                        f"{', '.join(kinds) if kinds else 'no cells'})")
    tri = np.concatenate(triangles)
    if tri.size and (tri.min() < 0 or tri.max() >= len(points)):
        raise MeshError(f"mesh file '{label}': triangles refer to nodes outside 0..{len(points) - 1}")
    return points[:, :2].copy(), tri


# ---------------------------------------------------------------- validation

def _edges(tri):
    """Directed edges (3m, 2) of elements ``tri (m, 3)``: edge j of element e
    is row ``j * m + e`` (corner j -> corner j + 1)."""
    return np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])


def validate_triangles(nodes, triangles, label: str = "mesh") -> tuple[np.ndarray, bool]:
    """Check a triangulation of one grain (module docstring: the list and
    its order) and orient it.

    nodes ndarray(shape=[n, 2]); triangles ndarray(shape=[m, 3], int)
    indexing them; ``label`` names the source in messages. Returns
    (triangles (m, 3) counter-clockwise, reoriented: all were clockwise).
    Raises ``MeshError`` naming the first offending node or element.
    """
    x = np.asarray(nodes, dtype=float)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    n, m = len(x), len(tri)
    where = f"mesh file '{label}'"

    used = np.zeros(n, dtype=bool)
    used[tri.ravel()] = True
    if not used.all():
        unused = np.flatnonzero(~used)
        raise MeshError(f"{where}: node {unused[0]} is used by no triangle "
                        f"({unused.size} unused node(s)); remove them")

    repeated = np.flatnonzero((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2])
                              | (tri[:, 2] == tri[:, 0]))
    if repeated.size:
        e = repeated[0]
        raise MeshError(f"{where}: element {e} is degenerate (nodes {tri[e, 0]}, {tri[e, 1]}, "
                        f"{tri[e, 2]}: a node repeated)")

    corners = np.sort(tri, axis=1)
    _, first, count = np.unique(corners, axis=0, return_index=True, return_counts=True)
    if count.max() > 1:
        k = int(np.flatnonzero(count > 1)[np.argmin(first[count > 1])])
        same = np.flatnonzero((corners == corners[first[k]]).all(axis=1))
        raise MeshError(f"{where}: elements {same[0]} and {same[1]} are the same triangle "
                        f"(nodes {', '.join(map(str, tri[same[0]]))}); remove the duplicate")

    diagonal = float(np.linalg.norm(np.ptp(x, axis=0)))
    if not diagonal > 0:
        raise MeshError(f"{where}: all nodes coincide")
    from scipy.spatial import cKDTree
    pairs = cKDTree(x).query_pairs(DUPLICATE_TOLERANCE * diagonal, output_type="ndarray")
    if len(pairs):
        pairs = np.sort(pairs, axis=1)
        i, j = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))][0]
        raise MeshError(f"{where}: nodes {i} and {j} coincide (distance "
                        f"{np.linalg.norm(x[i] - x[j]):.3g}, tolerance "
                        f"{DUPLICATE_TOLERANCE:g} x the mesh size); merge duplicate nodes")

    area = triangle_areas(x, tri)
    p = x[tri]
    longest2 = np.max([((p[:, j] - p[:, (j + 1) % 3]) ** 2).sum(axis=1) for j in range(3)], axis=0)
    flat = np.flatnonzero(np.abs(area) <= DEGENERATE_TOLERANCE * longest2)
    if flat.size:
        e = flat[0]
        raise MeshError(f"{where}: element {e} is degenerate (nodes {tri[e, 0]}, {tri[e, 1]}, "
                        f"{tri[e, 2]}: area {area[e]:.3g}, longest edge "
                        f"{math.sqrt(longest2[e]):.3g})")

    cw = area < 0
    reoriented = bool(cw.all())
    if reoriented:
        tri = tri[:, [0, 2, 1]]
    elif cw.any():
        minority = cw if cw.sum() <= (~cw).sum() else ~cw
        e = int(np.flatnonzero(minority)[0])
        sense = "clockwise" if cw[e] else "counter-clockwise"
        raise MeshError(f"{where}: element {e} is {sense} while {int((~minority).sum())} of {m} "
                        f"elements are not: the mesh is inverted or folded (orient every "
                        f"element the same way)")

    directed = _edges(tri)
    key = np.sort(directed, axis=1)
    uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if counts.max() > 2:
        k = int(np.flatnonzero(counts > 2)[0])
        owners = np.sort(np.flatnonzero(inverse == k) % m)
        raise MeshError(f"{where}: the edge between nodes {uniq[k, 0]} and {uniq[k, 1]} is shared "
                        f"by {counts[k]} elements ({', '.join(map(str, owners))}); at most two "
                        f"may share an edge")
    # two elements on the same side of their shared edge overlap
    same = np.unique(directed, axis=0, return_counts=True)
    if same[1].max() > 1:
        a, b = same[0][int(np.argmax(same[1] > 1))]
        owners = np.sort(np.flatnonzero((directed[:, 0] == a) & (directed[:, 1] == b)) % m)
        raise MeshError(f"{where}: elements {owners[0]} and {owners[1]} overlap (both on the same "
                        f"side of their shared edge, nodes {a}-{b})")

    loops = _boundary_loops(directed[counts[inverse] == 1], where)
    if len(loops) > 1:
        parts = _count_parts(tri, n)
        if parts > 1:
            raise MeshError(f"{where}: the mesh has {parts} separate parts; a particle must be "
                            f"one piece")
        raise MeshError(f"{where}: the mesh has {len(loops) - 1} hole(s) (its boundary is "
                        f"{len(loops)} closed loops); a particle must have one closed boundary")
    outline = x[loops[0]]
    shoelace = 0.5 * float(np.sum(outline[:, 0] * np.roll(outline[:, 1], -1)
                                  - np.roll(outline[:, 0], -1) * outline[:, 1]))
    total = float(np.abs(area).sum())
    if abs(shoelace - total) > 1e-9 * total:
        raise MeshError(f"{where}: the elements overlap (their areas add up to {total:.6g}, the "
                        f"area inside the boundary is {shoelace:.6g})")
    return tri, reoriented


def _boundary_loops(edges, where) -> list[np.ndarray]:
    """Closed loops of directed boundary edges ``(k, 2)``; ``MeshError``
    where a node starts or ends two boundary edges (a pinch point)."""
    starts, count = np.unique(edges[:, 0], return_counts=True)
    if count.size and count.max() > 1:
        node = int(starts[np.argmax(count > 1)])
        raise MeshError(f"{where}: the boundary touches itself at node {node} (a pinch point: "
                        f"{2 * int(count.max())} boundary edges meet there); a particle must "
                        f"have one simple closed boundary")
    nxt = {int(a): int(b) for a, b in edges}
    loops, seen = [], set()
    for a in sorted(nxt):
        if a in seen:
            continue
        loop = [a]
        seen.add(a)
        node = nxt[a]
        while node != a:
            if node in seen or node not in nxt:      # unreachable for a conforming mesh
                raise MeshError(f"{where}: the boundary is broken at node {node}")
            loop.append(node)
            seen.add(node)
            node = nxt[node]
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def _count_parts(tri, n) -> int:
    """Number of edge-connected components of the elements."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = len(tri)
    key = np.sort(_edges(tri), axis=1)
    _, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    owner = np.tile(np.arange(m), 3)
    order = np.argsort(inverse, kind="stable")
    inv, own = inverse[order], owner[order]
    pair = inv[1:] == inv[:-1]
    graph = coo_matrix((np.ones(pair.sum()), (own[:-1][pair], own[1:][pair])), shape=(m, m))
    return int(connected_components(graph, directed=False)[0])


# ---------------------------------------------------------------- the shape

def turning_angles(points) -> np.ndarray:
    """Turning angle (degrees) of a ccw closed polyline at each vertex:
    positive where it turns left (convex), negative at reflex vertices.
    points ndarray(shape=[k, 2]); returns ndarray(shape=[k])."""
    p = np.asarray(points, dtype=float)
    t_in = p - np.roll(p, 1, axis=0)
    t_out = np.roll(p, -1, axis=0) - p
    cross = t_in[:, 0] * t_out[:, 1] - t_in[:, 1] * t_out[:, 0]
    dot = (t_in * t_out).sum(axis=1)
    return np.degrees(np.arctan2(cross, dot))


def make_user_shape(nodes, triangles, name: str, source: str = "<array>") -> UserShape:
    """Validate, orient, normalise and renumber a grain triangulation.

    nodes ndarray(shape=[n, 2]) in any length unit; triangles
    ndarray(shape=[m, 3]) node indices (any orientation, see
    ``validate_triangles``). Returns the ``UserShape`` (module docstring:
    normalisation and numbering).
    """
    x = np.asarray(nodes, dtype=float)[:, :2]
    tri, reoriented = validate_triangles(x, triangles, source)
    area = triangle_areas(x, tri)
    total = float(area.sum())
    centroid = (area[:, None] * x[tri].mean(axis=1)).sum(axis=0) / total
    radius = float(np.sqrt(((x - centroid) ** 2).sum(axis=1)).max())
    scaled = (x - centroid) / (2.0 * radius)

    directed = _edges(tri)
    key = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    loop = _boundary_loops(directed[counts[inverse.reshape(-1)] == 1], source)[0]
    turn = turning_angles(scaled[loop])
    is_corner = np.abs(turn) > CORNER_TURN
    # start at the corner (else the boundary node) that comes first in the file
    candidates = np.flatnonzero(is_corner) if is_corner.any() else np.arange(len(loop))
    start = int(candidates[np.argmin(loop[candidates])])
    loop = np.roll(loop, -start)
    is_corner = np.roll(is_corner, -start)
    interior = np.setdiff1d(np.arange(len(x)), loop)
    order = np.concatenate((loop, interior))
    new_index = np.empty(len(x), dtype=np.int64)
    new_index[order] = np.arange(len(x))
    nodes_out = np.ascontiguousarray(scaled[order])
    tri_out = np.ascontiguousarray(new_index[tri])
    corners = np.flatnonzero(is_corner).astype(np.int64)
    digest = hashlib.sha256(nodes_out.tobytes() + tri_out.tobytes()).hexdigest()
    for arr in (nodes_out, tri_out, corners):
        arr.setflags(write=False)
    return UserShape(name=name, source=str(source), nodes=nodes_out, triangles=tri_out,
                     n_boundary=len(loop), corners=corners,
                     area=total / (4.0 * radius * radius), file_diameter=2.0 * radius,
                     reoriented=reoriented, digest=digest)


def read_user_shape(path, name: str | None = None, label: str | None = None) -> UserShape:
    """Read, validate and normalise the grain mesh in ``path`` (any 2D
    triangle mesh meshio reads). ``name`` defaults to the file's stem;
    ``label`` (default: ``path``) names the file in messages. Raises
    ``MeshError`` naming the file and what is wrong."""
    label = os.fspath(path) if label is None else str(label)
    points, blocks = read_mesh_file(path, label)
    nodes, tri = triangles_of(points, blocks, label)
    shape = make_user_shape(nodes, tri, name or Path(path).stem, label)
    return dataclasses.replace(shape, source=os.fspath(path))


# ---------------------------------------------------------------- reference meshes

_meshes: dict[tuple[str, str], ReferenceMesh] = {}


def user_reference_mesh(shape: UserShape, element_type: str = "T3") -> ReferenceMesh:
    """The ``ReferenceMesh`` of a user shape (``shape="mesh"``, ``n_sides``
    0): T3 the shape's own triangles; T6 (``T6``) the same triangles with a
    mid-side node at the middle of every (straight) edge. Boundary nodes
    are numbered first (T6: each boundary edge's mid-side node after its
    first corner); corners are the shape's. One object per (shape digest,
    element type) in a process, so particles of one shape share it."""
    etype = normalise_element_type(element_type)
    key = (shape.digest, etype)
    if key in _meshes:
        return _meshes[key]
    nb = shape.n_boundary
    if etype == "T3":
        mesh = ReferenceMesh(shape.nodes, shape.triangles, "T3", np.arange(nb), shape.corners,
                             "mesh", 0)
    else:
        mesh = _quadratic(shape)
    _meshes[key] = mesh
    return mesh


def _quadratic(shape: UserShape) -> ReferenceMesh:
    """T6 mesh of a user shape: corners keep their T3 positions (numbering
    below), one straight-edge mid-side node per edge."""
    x, tri, nb = shape.nodes, shape.triangles, shape.n_boundary
    n, m = len(x), len(tri)
    directed = _edges(tri)                              # edge j of element e: row j m + e
    key = np.sort(directed, axis=1)
    edges, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    # boundary edge k runs from loop node k to k + 1 (nodes 0..nb-1 in loop order)
    loop_edge = np.sort(np.column_stack((np.arange(nb), (np.arange(nb) + 1) % nb)), axis=1)
    ordinal = np.full(len(edges), -1, dtype=np.int64)
    where = {tuple(e): k for k, e in enumerate(edges.tolist())}
    boundary_edges = np.array([where[tuple(e)] for e in loop_edge.tolist()], dtype=np.int64)
    # new numbering: boundary corners and mid-sides interleaved, then interior
    # corners, then interior mid-sides
    corner_new = np.empty(n, dtype=np.int64)
    corner_new[:nb] = 2 * np.arange(nb)
    corner_new[nb:] = 2 * nb + np.arange(n - nb)
    ordinal[boundary_edges] = 2 * np.arange(nb) + 1
    interior_edges = np.flatnonzero(ordinal < 0)
    ordinal[interior_edges] = n + nb + np.arange(len(interior_edges))
    total = n + len(edges)
    nodes = np.empty((total, 2))
    nodes[corner_new] = x
    nodes[ordinal] = 0.5 * (x[edges[:, 0]] + x[edges[:, 1]])
    mids = ordinal[inverse].reshape(3, m).T             # (m, 3): edges 01, 12, 20
    elements = np.column_stack((corner_new[tri], mids))
    return ReferenceMesh(nodes, elements, "T6", np.arange(2 * nb), corner_new[shape.corners],
                         "mesh", 0)


def clear_user_meshes() -> None:
    """Forget the reference meshes built from user shapes in this process."""
    _meshes.clear()
