"""Small meshes for verification tests and benchmarks (not physics input).

Independent of ``deckrun.mesh`` (gmsh) on purpose, except
:func:`graded_disk`: the FEM tests must not depend on the mesher. Every
generator returns a :class:`FixtureMesh`, which the FEM kernels and
``Engine.add_soft_group`` take like a ``ReferenceMesh``. Element
orientation is counter-clockwise; T6 nodes are corners then the mid-sides
01, 12, 20 (the ``ReferenceMesh`` convention).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class FixtureMesh:
    """A test mesh.

    Attributes
    ----------
    nodes : ndarray(shape=[n, 2])    coordinates (m, or units of the diameter
                                     when placed by the Engine)
    elements : ndarray(shape=[m, 3] or [m, 6], int64)   ccw elements
    element_type : ``"T3"`` or ``"T6"``
    boundary : ndarray(shape=[nb], int64)   the boundary as one ccw loop
                                     (T6: mid-side nodes included, in order)
    sides : dict                     name -> node indices ordered along a side
                                     (T6: mid-sides included), each a polyline
                                     usable as a pressure load (see the generator)
    corners : ndarray(shape=[k], int64)     polygon corners (empty: none)
    """

    nodes: np.ndarray
    elements: np.ndarray
    element_type: str
    boundary: np.ndarray
    sides: dict = field(default_factory=dict)
    corners: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_nodes(self) -> int:
        """Number of nodes n."""
        return int(self.nodes.shape[0])


def boundary_loop(nodes, tri):
    """Ccw boundary loop, ndarray(shape=[nb], int64), of a mesh of ccw
    elements ``tri (m, 3)`` (or the corners of a T6 mesh): the edges used
    by one element, chained from the first one found."""
    tri = np.asarray(tri)[:, :3]
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    bnd = e[cnt[inv.ravel()] == 1]  # oriented ccw since elements are ccw
    nxt = dict(zip(bnd[:, 0].tolist(), bnd[:, 1].tolist()))
    start = int(bnd[0, 0])
    loop = [start]
    while True:
        k = nxt[loop[-1]]
        if k == start:
            break
        loop.append(k)
    return np.array(loop, np.int64)


def _orient_ccw(nodes, tri):
    d = (nodes[tri[:, 1]] - nodes[tri[:, 0]])
    e = (nodes[tri[:, 2]] - nodes[tri[:, 0]])
    cross = d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]
    tri = tri.copy()
    flip = cross < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


def to_quadratic(nodes, tri, midpoint=None):
    """T6 mesh from a T3 mesh: one new node per edge.

    midpoint(xa (E,2), xb (E,2)) -> (E,2) places the mid-side nodes
    (default: straight-edge midpoints).  Returns (nodes6, elements6).
    """
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    xa, xb = nodes[uniq[:, 0]], nodes[uniq[:, 1]]
    mid = 0.5 * (xa + xb) if midpoint is None else midpoint(xa, xb)
    n0 = nodes.shape[0]
    m = tri.shape[0]
    mids = n0 + inv.reshape(3, m).T
    return np.vstack([nodes, mid]), np.hstack([tri, mids]).astype(np.int64)


def _side(nodes, mask, key):
    idx = np.flatnonzero(mask)
    return idx[np.argsort(key(nodes[idx]), kind="stable")]


def unit_square(nx: int, ny: int | None = None, element_type: str = "T3",
                perturb: float = 0.0, seed: int = 0, size=(1.0, 1.0),
                distort: float = 0.0, pattern: str = "alternate") -> FixtureMesh:
    """Structured mesh of [0, Lx] x [0, Ly], cells split along alternating
    diagonals (``pattern="alternate"``, no preferred direction) or all along
    the same diagonal (``"uniform"``, on which plain T3 locks most); interior nodes moved by up to
    ``perturb`` * cell size in each direction (uniform, seeded), and/or by
    the smooth boundary-preserving map (x, y) += distort * L *
    (sin 2 pi x sin pi y, sin pi x sin 2 pi y) (x, y scaled to [0, 1]), which
    keeps a refinement sequence geometrically similar.  T6 mid-side nodes
    are placed at straight-edge midpoints after the distortion.

    sides: "bottom", "right", "top", "left", each ordered so the body lies
    on its left (ccw around the square), and "boundary" (ccw loop, first
    node not repeated; also ``boundary``).
    """
    ny = nx if ny is None else ny
    if pattern not in ("alternate", "uniform"):
        raise ValueError(f"pattern must be 'alternate' or 'uniform' (got {pattern!r})")
    Lx, Ly = size
    x = np.linspace(0.0, Lx, nx + 1)
    y = np.linspace(0.0, Ly, ny + 1)
    XX, YY = np.meshgrid(x, y, indexing="xy")
    nodes = np.column_stack([XX.ravel(), YY.ravel()])
    nid = lambda i, j: j * (nx + 1) + i  # noqa: E731
    tri = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)
            if pattern == "uniform" or (i + j) % 2 == 0:
                tri += [(a, b, c), (a, c, d)]
            else:
                tri += [(a, b, d), (b, c, d)]
    tri = np.array(tri, dtype=np.int64)
    if distort != 0.0:
        s, t = nodes[:, 0] / Lx, nodes[:, 1] / Ly
        nodes = nodes + distort * np.column_stack([
            Lx * np.sin(2 * np.pi * s) * np.sin(np.pi * t),
            Ly * np.sin(np.pi * s) * np.sin(2 * np.pi * t)])
    if perturb > 0.0:
        rng = np.random.default_rng(seed)
        inner = ((nodes[:, 0] > 0) & (nodes[:, 0] < Lx) & (nodes[:, 1] > 0) & (nodes[:, 1] < Ly))
        h = np.array([Lx / nx, Ly / ny])
        nodes[inner] += perturb * h * rng.uniform(-1, 1, size=(inner.sum(), 2))
    tri = _orient_ccw(nodes, tri)
    elements = tri
    if element_type == "T6":
        nodes, elements = to_quadratic(nodes, tri)
    elif element_type != "T3":
        raise ValueError(f"unknown element type {element_type!r}")
    tol = 1e-12 * max(Lx, Ly)
    sides = {
        "bottom": _side(nodes, np.abs(nodes[:, 1]) < tol, lambda p: p[:, 0]),
        "right": _side(nodes, np.abs(nodes[:, 0] - Lx) < tol, lambda p: p[:, 1]),
        "top": _side(nodes, np.abs(nodes[:, 1] - Ly) < tol, lambda p: -p[:, 0]),
        "left": _side(nodes, np.abs(nodes[:, 0]) < tol, lambda p: -p[:, 1]),
    }
    loop = np.concatenate([sides["bottom"][:-1], sides["right"][:-1],
                           sides["top"][:-1], sides["left"][:-1]])
    sides["boundary"] = loop
    return FixtureMesh(nodes, elements, element_type, loop, sides)


def ring_sector(a: float, b: float, nr: int, nt: int, angle: float = np.pi / 2,
                element_type: str = "T3", pattern: str = "alternate") -> FixtureMesh:
    """Polar-structured mesh of the ring sector a < r < b, 0 < theta < angle.

    T6 mid-side nodes sit at the polar midpoint of each edge, so arcs are
    represented isoparametrically (curved elements).
    sides: "inner" (r = a, ordered by decreasing theta: the body is on the
    left, so a positive pressure pushes outward, away from the hole),
    "outer" (r = b, increasing theta), "start" (theta = 0), "end" (theta = angle)
    (start and end by increasing r); ``boundary``: start, outer, end, inner (ccw).
    """
    if pattern not in ("alternate", "uniform"):
        raise ValueError(f"pattern must be 'alternate' or 'uniform' (got {pattern!r})")
    r = np.linspace(a, b, nr + 1)
    t = np.linspace(0.0, angle, nt + 1)
    R, T = np.meshgrid(r, t, indexing="ij")         # node (i, j) -> i*(nt+1)+j
    polar = np.column_stack([R.ravel(), T.ravel()])
    nid = lambda i, j: i * (nt + 1) + j  # noqa: E731
    tri = []
    for i in range(nr):
        for j in range(nt):
            p, q, s, w = nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)
            if pattern == "uniform" or (i + j) % 2 == 0:
                tri += [(p, q, s), (p, s, w)]
            else:
                tri += [(p, q, w), (q, s, w)]
    tri = np.array(tri, dtype=np.int64)
    cart = lambda rt: np.column_stack([rt[:, 0] * np.cos(rt[:, 1]), rt[:, 0] * np.sin(rt[:, 1])])  # noqa: E731
    nodes = cart(polar)
    tri = _orient_ccw(nodes, tri)
    elements = tri
    if element_type == "T6":
        def polar_mid(xa, xb):
            ra, rb = np.hypot(*xa.T), np.hypot(*xb.T)
            ta, tb = np.arctan2(xa[:, 1], xa[:, 0]), np.arctan2(xb[:, 1], xb[:, 0])
            return cart(np.column_stack([0.5 * (ra + rb), 0.5 * (ta + tb)]))
        nodes, elements = to_quadratic(nodes, tri, polar_mid)
    elif element_type != "T3":
        raise ValueError(f"unknown element type {element_type!r}")
    rr = np.hypot(nodes[:, 0], nodes[:, 1])
    th = np.arctan2(nodes[:, 1], nodes[:, 0])
    tol = 1e-10 * b
    sides = {
        "inner": _side(nodes, np.abs(rr - a) < tol, lambda p: -np.arctan2(p[:, 1], p[:, 0])),
        "outer": _side(nodes, np.abs(rr - b) < tol, lambda p: np.arctan2(p[:, 1], p[:, 0])),
        "start": _side(nodes, np.abs(th) < 1e-10, lambda p: np.hypot(*p.T)),
        "end": _side(nodes, np.abs(th - angle) < 1e-10, lambda p: np.hypot(*p.T)),
    }
    loop = np.concatenate([sides["start"][:-1], sides["outer"][:-1], sides["end"][::-1][:-1],
                           sides["inner"][:-1]])
    return FixtureMesh(nodes, elements, element_type, loop, sides)


def structured_disk(n_rings: int = 4, radius: float = 0.5, element_type: str = "T3") -> FixtureMesh:
    """Disk of concentric node rings (6k nodes on ring k, plus the centre),
    Delaunay-triangulated: n_rings = 4 gives 61 nodes and 96 triangles,
    the size of a paper particle (~92 triangles).

    T6 boundary mid-side nodes are projected onto the circle.
    sides: "boundary" (ccw loop in angle order from +x, first node not repeated);
    ``boundary``: the loop the Engine uses (T3: chained boundary edges).
    """
    from scipy.spatial import Delaunay

    pts = [np.zeros((1, 2))]
    for k in range(1, n_rings + 1):
        th = 2 * np.pi * np.arange(6 * k) / (6 * k) + (0.5 * np.pi / (6 * k)) * (k % 2)
        pts.append(radius * k / n_rings * np.column_stack([np.cos(th), np.sin(th)]))
    nodes = np.vstack(pts)
    tri = _orient_ccw(nodes, Delaunay(nodes).simplices.astype(np.int64))
    elements = tri
    if element_type == "T6":
        def mid(xa, xb):
            p = 0.5 * (xa + xb)
            on_rim = (np.abs(np.hypot(*xa.T) - radius) < 1e-12) & (np.abs(np.hypot(*xb.T) - radius) < 1e-12)
            p[on_rim] *= radius / np.hypot(*p[on_rim].T)[:, None]
            return p
        nodes, elements = to_quadratic(nodes, tri, mid)
    rim = np.abs(np.hypot(nodes[:, 0], nodes[:, 1]) - radius) < 1e-12
    sides = {"boundary": _side(nodes, rim, lambda p: np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi))}
    # the Engine's loop: chained edges (T3) or the rim in angle order (T6)
    boundary = boundary_loop(nodes, tri) if element_type == "T3" else sides["boundary"]
    return FixtureMesh(nodes, elements, element_type, boundary, sides)


def graded_disk(h_fine=0.004, h_coarse=0.08, fine_radius=0.05, grading=0.3,
                     poles=((0.0, -1.0),)):
    """Gmsh T3 mesh of the unit-diameter disk refined near the boundary
    points ``0.5 * poles`` (sizes in units of the diameter): size
    ``min(h_coarse, h_fine + grading * max(0, dist - fine_radius))``."""
    import gmsh
    R = 0.5
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("graded_disk")
    geo = gmsh.model.geo
    c = geo.addPoint(0, 0, 0)
    pts = [geo.addPoint(R * np.cos(a), R * np.sin(a), 0) for a in (0, np.pi / 2, np.pi, 1.5 * np.pi)]
    arcs = [geo.addCircleArc(pts[i], c, pts[(i + 1) % 4]) for i in range(4)]
    geo.addPlaneSurface([geo.addCurveLoop(arcs)])
    geo.synchronize()
    P = np.array(poles, float) * R

    def size(dim, tag, x, y, z, lc):
        d = np.min(np.hypot(P[:, 0] - x, P[:, 1] - y))
        return float(min(h_coarse, h_fine + grading * max(0.0, d - fine_radius)))

    gmsh.model.mesh.setSizeCallback(size)
    for k in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints",
              "Mesh.MeshSizeFromCurvature"):
        gmsh.option.setNumber(k, 0)
    gmsh.model.mesh.generate(2)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    _, _, enodes = gmsh.model.mesh.getElements(2)
    gmsh.model.remove()
    if own:
        gmsh.finalize()
    idx = np.full(int(tags.max()) + 1, -1, np.int64)
    idx[tags.astype(np.int64)] = np.arange(tags.size)
    nodes = xyz.reshape(-1, 3)[:, :2].copy()
    tri = idx[np.asarray(enodes[0], np.int64).reshape(-1, 3)]
    used = np.unique(tri)
    remap = np.full(nodes.shape[0], -1, np.int64)
    remap[used] = np.arange(used.size)
    nodes, tri = nodes[used], remap[tri]
    tri = _orient_ccw(nodes, tri)
    return FixtureMesh(nodes, tri, "T3", boundary_loop(nodes, tri))


def rectangle(nx: int, ny: int, width: float, height: float) -> FixtureMesh:
    """Structured T3 mesh of a width x height rectangle centred at 0 (in
    units of the diameter passed to the Engine: use d = 1); the sides of
    :func:`unit_square`, ``boundary`` the chained boundary edges."""
    tm = unit_square(nx, ny, size=(width, height))
    nodes = tm.nodes - np.array([0.5 * width, 0.5 * height])
    return FixtureMesh(nodes, tm.elements, "T3", boundary_loop(nodes, tm.elements), tm.sides)


__all__ = ["FixtureMesh", "boundary_loop", "graded_disk", "rectangle", "ring_sector",
           "structured_disk", "to_quadratic", "unit_square"]
