"""Small structured meshes for verification tests and benchmarks.

Independent of ``deckrun.mesh`` (gmsh) on purpose: the FEM tests must not
depend on the mesher.  Every generator returns a :class:`TestMesh`.
Element orientation is counter-clockwise; T6 nodes are corners then the
mid-sides 01, 12, 20 (the ``ReferenceMesh`` convention).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TestMesh:
    """nodes (n, 2) m; elements (m, 3|6); element_type "T3"/"T6";
    sides: name -> node indices ordered along the side (T6: mid-sides
    included), each a polyline usable as a pressure load in the stated
    direction (see the generator)."""

    __test__ = False  # not a pytest class

    nodes: np.ndarray
    elements: np.ndarray
    element_type: str
    sides: dict = field(default_factory=dict)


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
                distort: float = 0.0, pattern: str = "alternate") -> TestMesh:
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
    node not repeated).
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
    return TestMesh(nodes, elements, element_type, sides)


def ring_sector(a: float, b: float, nr: int, nt: int, angle: float = np.pi / 2,
                element_type: str = "T3", pattern: str = "alternate") -> TestMesh:
    """Polar-structured mesh of the ring sector a < r < b, 0 < theta < angle.

    T6 mid-side nodes sit at the polar midpoint of each edge, so arcs are
    represented isoparametrically (curved elements).
    sides: "inner" (r = a, ordered by decreasing theta: the body is on the
    left, so a positive pressure pushes outward, away from the hole),
    "outer" (r = b, increasing theta), "start" (theta = 0), "end" (theta = angle).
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
    return TestMesh(nodes, elements, element_type, sides)


def structured_disk(n_rings: int = 4, radius: float = 0.5, element_type: str = "T3") -> TestMesh:
    """Disk of concentric node rings (6k nodes on ring k, plus the centre),
    Delaunay-triangulated: n_rings = 4 gives 61 nodes and 96 triangles,
    the size of a paper particle (~92 triangles).

    T6 boundary mid-side nodes are projected onto the circle.
    sides: "boundary" (ccw loop, first node not repeated).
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
    return TestMesh(nodes, elements, element_type, sides)
