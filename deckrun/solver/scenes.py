"""Small meshes and scenes for the solver's verification tests and benchmark.

Each mesh is returned as a :class:`SimpleMesh` (``nodes (n, 2)`` at
d = 1, ``elements (m, 3)``, ``boundary (nb,)`` ccw) that the Engine takes
like a ``ReferenceMesh``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class SimpleMesh:
    """nodes (n, 2) dimensionless (scaled by the diameter), elements (m, 3)
    ccw, boundary (nb,) ccw loop."""

    nodes: np.ndarray
    elements: np.ndarray
    boundary: np.ndarray
    element_type: str = "T3"
    corners: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


def _orient(nodes, tri):
    d1 = nodes[tri[:, 1]] - nodes[tri[:, 0]]
    d2 = nodes[tri[:, 2]] - nodes[tri[:, 0]]
    tri = tri.copy()
    flip = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


def boundary_loop(nodes, tri):
    """Ccw boundary loop of a T3 mesh (edges used by one element)."""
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


def graded_disk_mesh(h_fine=0.004, h_coarse=0.08, fine_radius=0.05, grading=0.3,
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
    tri = _orient(nodes, tri)
    return SimpleMesh(nodes, tri, boundary_loop(nodes, tri))


def structured_disk_mesh(n_rings=4):
    """Ring mesh of the unit-diameter disk (n_rings = 4: 61 nodes, 96 T3)."""
    from deckrun.fem.test_meshes import structured_disk
    tm = structured_disk(n_rings, radius=0.5)
    return SimpleMesh(tm.nodes, tm.elements, boundary_loop(tm.nodes, tm.elements))


def rectangle_mesh(nx, ny, width, height):
    """Structured T3 mesh of a width x height rectangle centred at 0 (in
    units of the 'diameter' passed to the Engine, use d = 1)."""
    from deckrun.fem.test_meshes import unit_square
    tm = unit_square(nx, ny, size=(width, height))
    nodes = tm.nodes - np.array([0.5 * width, 0.5 * height])
    return SimpleMesh(nodes, tm.elements, boundary_loop(nodes, tm.elements))


def pentagon_lattice(n, diameter=1.0, spacing=0.86, seed=0):
    """Centres (n, 2) and angles (n,) of pentagons on a square lattice with
    alternating orientation, nearest neighbours ``spacing * diameter`` apart
    (0.809 d is side-to-side contact for aligned, inverted neighbours).
    Returns (centres, angles, box (xmin, ymin, xmax, ymax))."""
    rng = np.random.default_rng(seed)
    m = int(np.ceil(np.sqrt(n)))
    a = spacing * diameter
    ij = np.array([(i, j) for j in range(m) for i in range(m)][:n], float)
    centres = ij * a + 0.5 * a
    angles = np.where((ij[:, 0] + ij[:, 1]) % 2 == 0, 0.0, np.pi / 5) + rng.uniform(-0.02, 0.02, n)
    box = (0.0, 0.0, m * a, np.ceil(n / m) * a)
    return centres, angles, box
