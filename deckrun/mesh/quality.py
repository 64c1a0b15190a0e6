"""Geometry and quality of reference meshes, and placing them as particles.

Pure numpy functions of ``(nodes, elements)`` arrays or of a
``ReferenceMesh``. Lengths are in the unit of the nodes (d = 1 for a
reference mesh), angles in degrees where stated.
"""

from __future__ import annotations

import numpy as np

from ..geometry.polygon import polygon_area, polygon_perimeter
from .reference import ReferenceMesh

# 3-point rule, exact for the degree-2 Jacobian determinant of a P2 triangle
_T6_QUAD_POINTS = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
_T6_QUAD_WEIGHTS = np.full(3, 1 / 6)


def _t6_shape_gradients(xi: float, eta: float) -> np.ndarray:
    """dN/d(xi, eta) of the 6 P2 shape functions at one point: (6, 2).
    Node order: corners 0, 1, 2 at (0,0), (1,0), (0,1), then mid-sides 01, 12, 20."""
    l1 = 1.0 - xi - eta
    return np.array([
        [-(4 * l1 - 1), -(4 * l1 - 1)],
        [4 * xi - 1, 0.0],
        [0.0, 4 * eta - 1],
        [4 * (l1 - xi), -4 * xi],
        [4 * eta, 4 * xi],
        [-4 * eta, 4 * (l1 - eta)],
    ])


def triangle_areas(nodes, triangles) -> np.ndarray:
    """Signed areas of straight triangles, positive when counter-clockwise.

    nodes ndarray(shape=[n, 2]); triangles ndarray(shape=[m, >=3]) (only the
    first three columns, the corners, are used). Returns ndarray(shape=[m]).
    """
    p = np.asarray(nodes, dtype=float)
    t = np.asarray(triangles)[:, :3]
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                  - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def element_areas(mesh: ReferenceMesh, nodes=None) -> np.ndarray:
    """Signed areas of the elements of ``mesh`` (length^2), ndarray(shape=[m]).

    T3: straight triangles; T6: the exact area of the isoparametric
    (possibly curved) element. ``nodes`` (n, 2) replaces ``mesh.nodes``
    (for example deformed coordinates). All positive for a valid mesh.
    """
    x = mesh.nodes if nodes is None else np.asarray(nodes, dtype=float)
    if mesh.element_type == "T3":
        return triangle_areas(x, mesh.elements)
    xe = x[mesh.elements]                        # (m, 6, 2)
    area = np.zeros(len(xe))
    for (xi, eta), w in zip(_T6_QUAD_POINTS, _T6_QUAD_WEIGHTS):
        jac = np.einsum("mki,kj->mij", xe, _t6_shape_gradients(xi, eta))  # (m, 2, 2)
        area += w * (jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0])
    return area


def mesh_area(mesh: ReferenceMesh, nodes=None) -> float:
    """Total area of the mesh (length^2): sum of ``element_areas``."""
    return float(element_areas(mesh, nodes).sum())


def triangle_angles(nodes, triangles) -> np.ndarray:
    """Interior angles (degrees) of straight triangles, ndarray(shape=[m, 3]);
    column j is the angle at corner j. Only corner columns are used."""
    p = np.asarray(nodes, dtype=float)
    t = np.asarray(triangles)[:, :3]
    out = np.empty(t.shape)
    for j in range(3):
        a = p[t[:, j]]
        u = p[t[:, (j + 1) % 3]] - a
        v = p[t[:, (j + 2) % 3]] - a
        cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        out[:, j] = np.degrees(np.arctan2(cross, (u * v).sum(axis=1)))
    return out


def element_angles(mesh: ReferenceMesh) -> np.ndarray:
    """Corner angles (degrees) of every element, ndarray(shape=[m, 3]); for T6
    the angles of the straight triangle through its corners."""
    return triangle_angles(mesh.nodes, mesh.elements)


def min_angle(mesh: ReferenceMesh) -> float:
    """Smallest element corner angle of the mesh (degrees)."""
    return float(element_angles(mesh).min())


def boundary_points(mesh: ReferenceMesh, nodes=None) -> np.ndarray:
    """Boundary node coordinates in loop order, ndarray(shape=[nb, 2])."""
    x = mesh.nodes if nodes is None else np.asarray(nodes, dtype=float)
    return x[mesh.boundary]


def boundary_length(mesh: ReferenceMesh, nodes=None) -> float:
    """Length of the closed polyline through all boundary nodes (length);
    for T6 this includes the mid-side nodes."""
    return float(polygon_perimeter(boundary_points(mesh, nodes)))


def boundary_segment_normals(points) -> np.ndarray:
    """Outward unit normals of the segments of a ccw closed polyline.

    points ndarray(shape=[nb, 2]) in ccw order; segment i runs from point i
    to point i+1 (cyclic). Returns ndarray(shape=[nb, 2]). For a ccw loop the
    outward normal of tangent (tx, ty) is (ty, -tx).
    """
    p = np.asarray(points, dtype=float)
    t = np.roll(p, -1, axis=0) - p
    n = np.column_stack((t[:, 1], -t[:, 0]))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def boundary_node_normals(points) -> np.ndarray:
    """Outward unit normals at the nodes of a ccw closed polyline: the
    normalised mean of the two adjacent segment normals (at a polygon corner,
    the bisector). points ndarray(shape=[nb, 2]); returns (nb, 2)."""
    seg = boundary_segment_normals(points)
    n = seg + np.roll(seg, 1, axis=0)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def boundary_normals(mesh: ReferenceMesh, nodes=None, at: str = "nodes") -> np.ndarray:
    """Outward unit normals of the mesh boundary, ndarray(shape=[nb, 2]).

    ``at="nodes"``: one per boundary node (``boundary_node_normals``);
    ``at="segments"``: one per boundary segment boundary[i] -> boundary[i+1].
    """
    p = boundary_points(mesh, nodes)
    if at == "nodes":
        return boundary_node_normals(p)
    if at == "segments":
        return boundary_segment_normals(p)
    raise ValueError(f"at must be 'nodes' or 'segments', got {at!r}")


def place(mesh: ReferenceMesh, centre, diameter: float, angle: float) -> np.ndarray:
    """Reference coordinates of one particle: ``X = c + d R(a) @ nodes``.

    centre (2,) (length), diameter (length), angle (rad, ccw).
    Returns ndarray(shape=[n, 2]).
    """
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(centre, dtype=float) + diameter * mesh.nodes @ rot.T


def place_many(mesh: ReferenceMesh, centres, diameters, angles) -> np.ndarray:
    """``place`` for B particles at once: centres (B, 2), diameters (B,),
    angles (B,) -> ndarray(shape=[B, n, 2])."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    d = np.asarray(diameters, dtype=float).reshape(-1)
    a = np.asarray(angles, dtype=float).reshape(-1)
    c, s = np.cos(a), np.sin(a)
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    out = np.empty((len(centres), mesh.n_nodes, 2))
    out[:, :, 0] = centres[:, None, 0] + d[:, None] * (c[:, None] * x - s[:, None] * y)
    out[:, :, 1] = centres[:, None, 1] + d[:, None] * (s[:, None] * x + c[:, None] * y)
    return out


def mesh_centroid(mesh: ReferenceMesh) -> np.ndarray:
    """Area centroid of the mesh domain, ndarray(shape=[2]) (length); exact
    for T3 and for the isoparametric T6 domain (curved edges included)."""
    if mesh.element_type == "T3":
        a = triangle_areas(mesh.nodes, mesh.elements)
        g = mesh.nodes[mesh.elements].mean(axis=1)
        return (a[:, None] * g).sum(axis=0) / a.sum()
    # isoparametric integral of x over every element, same 3-point rule
    xe = mesh.nodes[mesh.elements]
    num = np.zeros(2)
    den = 0.0
    for (xi, eta), w in zip(_T6_QUAD_POINTS, _T6_QUAD_WEIGHTS):
        jac = np.einsum("mki,kj->mij", xe, _t6_shape_gradients(xi, eta))
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        l1 = 1 - xi - eta
        shp = np.array([l1 * (2 * l1 - 1), xi * (2 * xi - 1), eta * (2 * eta - 1),
                        4 * l1 * xi, 4 * xi * eta, 4 * eta * l1])
        pt = np.einsum("mki,k->mi", xe, shp)
        num += w * (det[:, None] * pt).sum(axis=0)
        den += w * det.sum()
    return num / den


def check_mesh(mesh: ReferenceMesh) -> None:
    """Raise ``ValueError`` unless every element has positive area and the
    boundary loop is counter-clockwise (positive signed area)."""
    areas = element_areas(mesh)
    if not np.all(areas > 0):
        raise ValueError(f"{mesh!r}: {np.sum(areas <= 0)} element(s) with non-positive area")
    if not polygon_area(boundary_points(mesh)) > 0:
        raise ValueError(f"{mesh!r}: boundary loop is not counter-clockwise")
