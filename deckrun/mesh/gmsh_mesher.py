"""Mesh a unit-circumdiameter disk or regular n-gon with gmsh.

gmsh is imported only here, and only when a mesh is actually generated (a
cache hit never touches it). The element count is steered to the target
in two steps:

1. the boundary is divided uniformly (transfinite curves: equal segments on
   every polygon side, equal angles on the circle) with the spacing of an
   equilateral mesh of the target count, h0 = sqrt(4 A / (sqrt(3) m));
2. the interior mesh size is bisected (log scale) until the element count
   is within tolerance, trying neighbouring boundary divisions if needed.

A *graded* mesh (``boundary_nodes`` given) fixes the boundary division
instead -- more nodes on the boundary, where the contacts are, than a
uniform mesh of that element count has -- and bisects the interior size
of a gmsh Threshold field: the size is the boundary spacing at the
boundary and grows linearly (by ``GRADING`` per unit distance) to the
interior size.

Each trial mesh of ~100 triangles costs a few milliseconds. The algorithm is
Frontal-Delaunay (gmsh's algorithm 6), which gives well-shaped triangles;
the minimum corner angle is checked against a threshold (20 degrees).

gmsh is a process-wide singleton: mesh from one thread at a time.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.shapes import regular_polygon_vertices, shape_area
from .quality import triangle_angles, triangle_areas
from .reference import MeshError, ReferenceMesh

FRONTAL_DELAUNAY = 6
GMSH_TRIANGLE = 2           # gmsh element type codes
GMSH_TRIANGLE6 = 9

# options we set, restored afterwards so an embedding gmsh session is untouched
_OPTIONS = {
    "General.Terminal": 0,
    "General.Verbosity": 0,
    "Mesh.Algorithm": FRONTAL_DELAUNAY,
    "Mesh.MeshSizeFromPoints": 0,
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.MeshSizeExtendFromBoundary": 0,
    "Mesh.Smoothing": 5,
    "Mesh.SecondOrderLinear": 0,     # T6 mid-side nodes on the true curve
    "Mesh.HighOrderOptimize": 0,
    "Mesh.RandomFactor": 1e-9,
    "Mesh.MeshSizeMin": 0.0,         # set per trial in _trial_mesh
    "Mesh.MeshSizeMax": 1e22,
}

BISECTION_STEPS = 14
#: graded meshes: the element size grows by this much per unit distance from
#: the boundary (measured: 0.3-1.0 cannot coarsen the interior of a d = 1
#: particle enough for 92 triangles on 40 boundary nodes; 1.5 gives them
#: with angles >= 26 degrees -- the Frontal-Delaunay algorithm keeps the
#: angles where the size changes fast)
GRADING = 1.5


class _GmshSession:
    """Context manager: initialise gmsh if needed (silently, without its
    SIGINT handler), work in a fresh model, then restore the previous model
    and options, and finalise only if we initialised."""

    def __enter__(self):
        import gmsh   # deferred: a cache hit must not import gmsh
        self.gmsh = gmsh
        self.owner = not gmsh.isInitialized()
        if self.owner:
            gmsh.initialize([], readConfigFiles=False, run=False, interruptible=False)
            self.previous_model = None
        else:
            try:
                self.previous_model = gmsh.model.getCurrent()
            except Exception:     # no current model
                self.previous_model = None
        self.saved = {}
        for name, value in _OPTIONS.items():
            self.saved[name] = gmsh.option.getNumber(name)
            gmsh.option.setNumber(name, value)
        return gmsh

    def __exit__(self, *exc):
        gmsh = self.gmsh
        try:
            for name, value in self.saved.items():
                gmsh.option.setNumber(name, value)
            if self.previous_model:
                gmsh.model.setCurrent(self.previous_model)
        finally:
            if self.owner:
                gmsh.finalize()
        return False


def _trial_mesh(gmsh, shape, n_sides, divisions, h_interior, order, h_boundary=None):
    """One gmsh mesh: returns (nodes (n, 2), elements (m, 3|6)) with gmsh's
    own (possibly clockwise) orientation; nodes renumbered 0..n-1.

    h_boundary: None for a uniform size ``h_interior``; else the size grows
    from ``h_boundary`` at the boundary to ``h_interior`` (a Threshold field
    on the distance to the boundary curves, slope GRADING)."""
    name = "deckrun_reference_mesh"
    gmsh.model.add(name)
    try:
        occ = gmsh.model.occ
        if shape == "disk":
            curve = occ.addCircle(0.0, 0.0, 0.0, 0.5)
            loop = occ.addCurveLoop([curve])
            occ.addPlaneSurface([loop])
            occ.synchronize()
            gmsh.model.mesh.setTransfiniteCurve(curve, divisions + 1)
            curves = [curve]
        else:
            verts = regular_polygon_vertices(n_sides, 1.0)
            pts = [occ.addPoint(x, y, 0.0) for x, y in verts]
            lines = [occ.addLine(pts[k], pts[(k + 1) % n_sides]) for k in range(n_sides)]
            loop = occ.addCurveLoop(lines)
            occ.addPlaneSurface([loop])
            occ.synchronize()
            for line in lines:
                gmsh.model.mesh.setTransfiniteCurve(line, divisions + 1)
            curves = lines
        if h_boundary is None:
            gmsh.option.setNumber("Mesh.MeshSizeMin", h_interior)
            gmsh.option.setNumber("Mesh.MeshSizeMax", h_interior)
        else:
            field = gmsh.model.mesh.field
            distance = field.add("Distance")
            field.setNumbers(distance, "CurvesList", curves)
            field.setNumber(distance, "Sampling", 20 * divisions)
            threshold = field.add("Threshold")
            field.setNumber(threshold, "InField", distance)
            field.setNumber(threshold, "SizeMin", h_boundary)
            field.setNumber(threshold, "SizeMax", max(h_interior, h_boundary))
            field.setNumber(threshold, "DistMin", 0.0)
            field.setNumber(threshold, "DistMax", max(h_interior - h_boundary, 0.0) / GRADING)
            field.setAsBackgroundMesh(threshold)
            gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
            gmsh.option.setNumber("Mesh.MeshSizeMax", 1e22)
        gmsh.model.mesh.generate(2)
        if order == 2:
            gmsh.model.mesh.setOrder(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        etype = GMSH_TRIANGLE6 if order == 2 else GMSH_TRIANGLE
        _, enodes = gmsh.model.mesh.getElementsByType(etype)
    finally:
        gmsh.model.remove()
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    nodes = np.asarray(coords, dtype=float).reshape(-1, 3)[:, :2]
    elements = index[np.asarray(enodes, dtype=np.int64).reshape(-1, 3 * order)]
    # keep only nodes the triangles use (gmsh may hold geometry-only nodes)
    used = np.unique(elements)
    remap = np.full(len(nodes), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return nodes[used].copy(), remap[elements]


def _orient_ccw(nodes, elements):
    """Flip clockwise elements: corners (0, 2, 1) and, for T6, mid-sides
    (20, 21, 10) -> new order [0, 2, 1, 5, 4, 3]."""
    el = elements.copy()
    cw = triangle_areas(nodes, el) < 0
    if el.shape[1] == 3:
        el[cw] = el[cw][:, [0, 2, 1]]
    else:
        el[cw] = el[cw][:, [0, 2, 1, 5, 4, 3]]
    return el


def _boundary_loop(elements, start_node):
    """Counter-clockwise boundary loop of a simply connected ccw mesh, from
    ``start_node``; for T6 the mid-side node of each edge follows its first
    corner. Returns ndarray(shape=[nb]) of node indices."""
    t6 = elements.shape[1] == 6
    directed = []        # (from, to, mid) for every element edge, ccw
    for j in range(3):
        a, b = elements[:, j], elements[:, (j + 1) % 3]
        mid = elements[:, 3 + j] if t6 else np.full(len(elements), -1)
        directed.append(np.column_stack((a, b, mid)))
    directed = np.concatenate(directed)
    key = np.sort(directed[:, :2], axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    edges = directed[counts[inverse.reshape(-1)] == 1]
    nxt = {int(a): (int(b), int(m)) for a, b, m in edges}
    if len(nxt) != len(edges):
        raise MeshError("mesh boundary is not a simple loop (a node starts two boundary edges)")
    loop = []
    node = int(start_node)
    for _ in range(len(edges)):
        if node not in nxt:
            raise MeshError("mesh boundary loop is broken")
        loop.append(node)
        b, m = nxt[node]
        if t6:
            loop.append(m)
        node = b
    if node != start_node:
        raise MeshError("mesh boundary is not one closed loop (holes or islands)")
    return np.array(loop, dtype=np.int64)


def finalise_mesh(nodes, elements, shape, n_sides) -> ReferenceMesh:
    """Turn raw triangles into a ``ReferenceMesh``: orient elements ccw, find
    the boundary loop and corners, number boundary nodes first, and snap disk
    boundary nodes (T6 mid-sides included) exactly onto the circle r = 1/2.

    nodes (n, 2) for circumdiameter 1 centred at the origin; elements
    (m, 3|6) in gmsh node order (corners, then mid-sides 01, 12, 20).
    """
    nodes = np.asarray(nodes, dtype=float).copy()
    elements = _orient_ccw(nodes, np.asarray(elements, dtype=np.int64))
    if shape == "disk":
        start = int(np.argmin(np.hypot(nodes[:, 0] - 0.5, nodes[:, 1])))
    else:
        vert = regular_polygon_vertices(n_sides, 1.0)
        dist = np.hypot(nodes[:, None, 0] - vert[None, :, 0], nodes[:, None, 1] - vert[None, :, 1])
        corners_old = np.argmin(dist, axis=0)
        if dist[corners_old, np.arange(n_sides)].max() > 1e-9:
            raise MeshError(f"polygon corners are not mesh nodes ({n_sides} sides)")
        start = int(corners_old[0])
    loop = _boundary_loop(elements, start)
    # boundary nodes first (in loop order), interior nodes after, in gmsh order
    interior = np.setdiff1d(np.arange(len(nodes)), loop)
    order = np.concatenate((loop, interior))
    new_index = np.empty(len(nodes), dtype=np.int64)
    new_index[order] = np.arange(len(nodes))
    nodes = nodes[order]
    elements = new_index[elements]
    boundary = np.arange(len(loop), dtype=np.int64)
    if shape == "disk":
        p = nodes[boundary]
        nodes[boundary] = 0.5 * p / np.hypot(p[:, 0], p[:, 1])[:, None]
        corners = np.empty(0, dtype=np.int64)
    else:
        corners = new_index[corners_old]
        nodes[corners] = vert        # exact corner coordinates
    etype = "T3" if elements.shape[1] == 3 else "T6"
    return ReferenceMesh(nodes, elements, etype, boundary, corners, shape, n_sides)


def _perimeter(shape: str, n_sides: int) -> float:
    """Perimeter of the unit-circumdiameter disk or regular n-gon."""
    return math.pi if shape == "disk" else n_sides * math.sin(math.pi / n_sides)


def graded_size_ratio(shape: str, n_sides: int, n_elements: int, boundary_nodes: int) -> float:
    """Boundary spacing of a graded mesh over the element size of the
    uniform mesh of the same count, at most 1: the factor on the element's
    wave transit time (the default dynamic step)."""
    area = shape_area(shape, n_sides, 1.0)
    h0 = math.sqrt(4.0 * area / (math.sqrt(3.0) * n_elements))
    return min(1.0, _perimeter(shape, n_sides) / boundary_nodes / h0)


def check_graded_counts(n_elements: int, boundary_nodes: int) -> None:
    """``MeshError`` when ``n_elements`` triangles cannot span
    ``boundary_nodes`` boundary nodes (a triangulation of nb boundary nodes
    has at least nb - 2 triangles)."""
    if n_elements < boundary_nodes - 2:
        raise MeshError(f"mesh boundary {boundary_nodes}: {n_elements} triangles cannot span "
                        f"{boundary_nodes} boundary nodes (at least {boundary_nodes - 2} needed)")


def boundary_divisions(shape: str, n_sides: int, boundary_nodes: int) -> int:
    """Segments per polygon side (or around the circle) for ``boundary_nodes``
    corner nodes on the boundary; ``MeshError`` if a polygon's count is not
    a multiple of its sides or a count is too small to mesh."""
    label = "disk" if shape == "disk" else f"polygon ({n_sides} sides)"
    if shape == "disk":
        if boundary_nodes < 6:
            raise MeshError(f"mesh boundary {boundary_nodes}: a {label} needs at least 6 "
                            "boundary nodes")
        return int(boundary_nodes)
    if boundary_nodes % n_sides or boundary_nodes < n_sides:
        below = max(n_sides, boundary_nodes // n_sides * n_sides)
        raise MeshError(f"mesh boundary {boundary_nodes}: a {label} needs a multiple of "
                        f"{n_sides} boundary nodes (the same division on every side); nearest: "
                        f"{below} or {below + n_sides}")
    return boundary_nodes // n_sides


def generate_reference_mesh(shape: str, n_sides: int, n_elements: int,
                            element_type: str, tolerance: float = 0.10,
                            min_angle: float = 20.0,
                            boundary_nodes: int | None = None) -> tuple[ReferenceMesh, dict]:
    """Mesh a unit-circumdiameter shape with about ``n_elements`` triangles.

    boundary_nodes : None for a uniform mesh (the boundary divided with the
        spacing of the interior); else exactly this many boundary (corner)
        nodes and an interior graded from their spacing (module docstring).

    Returns (mesh, info) where info records the search: boundary divisions,
    interior mesh size (for d = 1), element count, minimum angle (degrees),
    number of trial meshes and the gmsh version. Raises ``MeshError`` naming
    the parameters if no trial is within ``tolerance`` (relative) of the
    target count with every angle >= ``min_angle`` degrees.
    """
    order = 2 if element_type == "T6" else 1
    area = shape_area(shape, n_sides, 1.0)
    h0 = math.sqrt(4.0 * area / (math.sqrt(3.0) * n_elements))
    label = f"{shape}{'' if shape == 'disk' else f' ({n_sides} sides)'}"
    if boundary_nodes is not None:
        divisions = boundary_divisions(shape, n_sides, int(boundary_nodes))
        check_graded_counts(n_elements, int(boundary_nodes))
        spacing = _perimeter(shape, n_sides) / boundary_nodes
        try:
            return _search(shape, n_sides, n_elements, element_type, tolerance, min_angle,
                           order, h0, [divisions], label, h_boundary=spacing)
        except MeshError:
            raise
        except Exception as exc:    # gmsh reports its failures as bare Exceptions
            raise MeshError(f"gmsh failed to mesh {label} with {n_elements} {element_type} "
                            f"elements and {boundary_nodes} boundary nodes: {exc}") from exc
    # A triangulation with nb boundary nodes and n nodes has m = 2 n - nb - 2
    # triangles, so m has the parity of nb: try divisions of the right parity first.
    if shape == "disk":
        base = max(6, round(math.pi / h0))
        choices = [c for c in range(base - 2, base + 3) if c >= 6]
        n_boundary = choices
    else:
        side = math.sin(math.pi / n_sides)
        base = max(1, round(side / h0))
        choices = [c for c in range(base - 1, base + 3) if c >= 1]
        n_boundary = [c * n_sides for c in choices]
    choices = [c for _, _, c in sorted(
        ((nb - n_elements) % 2, abs(c - base), c) for c, nb in zip(choices, n_boundary))]
    try:
        return _search(shape, n_sides, n_elements, element_type, tolerance, min_angle,
                       order, h0, choices, label)
    except MeshError:
        raise
    except Exception as exc:        # gmsh reports its failures as bare Exceptions
        raise MeshError(f"gmsh failed to mesh {label} with {n_elements} {element_type} "
                        f"elements: {exc}") from exc


def _search(shape, n_sides, n_elements, element_type, tolerance, min_angle, order, h0,
            choices, label, h_boundary=None):
    """The element-count search of ``generate_reference_mesh`` (see there);
    ``h_boundary``: the boundary spacing of a graded mesh (None: uniform)."""
    lo_count = n_elements * (1.0 - tolerance)
    hi_count = n_elements * (1.0 + tolerance)
    best = None          # (|count - target|, -min angle, divisions, h)
    seen = []
    trials = 0
    with _GmshSession() as gmsh:
        for divisions in choices:
            lo, hi = math.log(h0 / 4.0), math.log(h0 * 4.0)
            for _ in range(BISECTION_STEPS):
                h = math.exp(0.5 * (lo + hi))
                nodes, elements = _trial_mesh(gmsh, shape, n_sides, divisions, h, 1, h_boundary)
                trials += 1
                count = len(elements)
                angle = float(triangle_angles(nodes, elements).min())
                seen.append((count, angle))
                if lo_count <= count <= hi_count and angle >= min_angle:
                    cand = (abs(count - n_elements), -angle, divisions, h)
                    if best is None or cand < best:
                        best = cand
                if count == n_elements or (best is not None and best[0] <= 1
                                           and best[2] == divisions):
                    break
                if count > n_elements:
                    lo = math.log(h)
                else:
                    hi = math.log(h)
            if best is not None and best[0] <= max(1, 0.02 * n_elements):
                break
        if best is None:
            near = min(seen, key=lambda s: (abs(s[0] - n_elements), -s[1]))
            graded = "" if h_boundary is None else \
                f" and {divisions * (1 if shape == 'disk' else n_sides)} boundary nodes"
            raise MeshError(
                f"cannot mesh {label} with {n_elements} {element_type} elements{graded} within "
                f"{100 * tolerance:.0f}% and minimum angle >= {min_angle} degrees: closest "
                f"trial had {near[0]} elements, minimum angle {near[1]:.1f} degrees; "
                f"ask for more elements or relax the tolerance/angle")
        _, neg_angle, divisions, h = best
        nodes, elements = _trial_mesh(gmsh, shape, n_sides, divisions, h, order, h_boundary)
        version = gmsh.__version__
    mesh = finalise_mesh(nodes, elements, shape, n_sides)
    info = {"boundary_divisions": divisions, "mesh_size": h, "n_elements": len(elements),
            "min_angle": -neg_angle, "trials": trials + 1, "gmsh_version": version}
    return mesh, info
