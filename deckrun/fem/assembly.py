"""Per-body assembly of internal force, tangent, masses and element fields.

All functions act on B bodies that share one reference mesh: reference
coordinates X (B, n, 2) (or (n, 2) for one shape shared by all) and
displacements u (B, n, 2), m, per unit thickness (plane strain).  Dof order
is node-major ``[ux0, uy0, ux1, uy1, ...]``.  Sign: the internal force is
f = dW/du, so statics reads f_int - f_ext = 0.

Inverted elements (neo-Hookean, some det F <= 0 at a quadrature point) make
``internal_force_and_tangent`` and ``strain_energy`` raise
:class:`ElementInversion` (a ``NumericalFailure``) that names the body, the
element and its J.  The linear law is defined for any J and never raises.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalFailure
from . import assembly_kernels as kern
from . import reference
from .elements import (LUMPING_ROW_SUM, SHEAR_ON_EDGES, VOLUME_PER_ELEMENT,
                       VOLUME_PER_VERTEX_WEIGHTED, formulation_data, quadrature, shape_functions)
from .material import Material
from .smoothing import cell_gradients, edge_cells


class ElementInversion(NumericalFailure):
    """An element reached det F <= 0.  Attributes: body, element, J."""

    def __init__(self, body: int, element: int, J: float, formulation: str):
        self.body = int(body)
        self.element = int(element)
        self.J = float(J)
        super().__init__(
            f"body {body}: element {element} ({formulation}) is inverted or degenerate "
            f"(det F = {J:.3g} <= 0). Reduce the time step or the load increment, "
            "refine the mesh where it is most compressed, or raise the stiffness "
            "(E) relative to the loading.")


def _as_batch(X, u=None):
    X = np.asarray(X, dtype=np.float64)
    if u is not None:
        u = np.asarray(u, dtype=np.float64)
        if u.ndim == 2:
            u = u[None]
        if u.ndim != 3 or u.shape[2] != 2:
            raise ValueError(f"u must have shape (B, n, 2), got {u.shape}")
    if X.ndim == 2:
        B = 1 if u is None else u.shape[0]
        X = np.broadcast_to(X, (B,) + X.shape)
    if X.ndim != 3 or X.shape[2] != 2:
        raise ValueError(f"X must have shape (B, n, 2) or (n, 2), got {X.shape}")
    if u is not None and u.shape != X.shape:
        raise ValueError(f"u {u.shape} and X {X.shape} must have the same shape")
    # one kernel signature only: C-contiguous and writeable (a broadcast or
    # read-only input would otherwise trigger a second numba compilation)
    X = np.ascontiguousarray(X)
    if not X.flags.writeable:
        X = X.copy()
    if u is not None:
        u = np.ascontiguousarray(u)
        if not u.flags.writeable:
            u = u.copy()
    return X, u


def _check_elements(fd, elements, n):
    elements = np.ascontiguousarray(elements, dtype=np.int64)
    if elements.ndim != 2 or elements.shape[1] != fd.nodes_per_element:
        raise ValueError(
            f"formulation {fd.name} needs elements of shape (m, {fd.nodes_per_element}), "
            f"got {elements.shape}")
    if elements.size and (elements.min() < 0 or elements.max() >= n):
        raise ValueError("element connectivity refers to a node outside 0..n-1")
    return elements


def node_adjacency(elements: np.ndarray, n: int, corners: int | None = None):
    """Node -> element adjacency in CSR form: (ptr (n+1,), elems).

    ``corners``: only the first ``corners`` columns of ``elements`` count
    (a T6's vertices); the other nodes then have no adjacent element.
    Raises ValueError when a node belongs to no element (it would have no
    volume for the nodal average and no stiffness).
    """
    m, k = elements.shape
    if np.any(np.bincount(elements.ravel(), minlength=n) == 0):
        counts = np.bincount(elements.ravel(), minlength=n)
        raise ValueError(f"node {int(np.argmin(counts))} belongs to no element")
    kc = k if corners is None else corners
    flat = np.ascontiguousarray(elements[:, :kc]).ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    return ptr, (order // kc).astype(np.int64)


_PATCH_CACHE: dict = {}


def node_patches(elements: np.ndarray, n: int, corners: int | None = None):
    """Adjacency and element patches of every node (cached per mesh).

    Returns (node_ptr (n+1,), node_elems, patch_ptr (n+1,), patch_nodes,
    patch_pos (len(node_elems), k)): the elements around each node (a node
    in the first ``corners`` columns of an element, default all), the
    nodes of those elements (all k), and where each node of each adjacent
    element sits in the node's patch.
    """
    key = (elements.shape, n, corners, elements.tobytes())
    hit = _PATCH_CACHE.get(key)
    if hit is not None:
        return hit
    ptr, adj = node_adjacency(elements, n, corners)
    k = elements.shape[1]
    patch_ptr = np.zeros(n + 1, dtype=np.int64)
    patch_nodes = []
    patch_pos = np.empty((adj.size, k), dtype=np.int64)
    for a in range(n):
        elems = adj[ptr[a]:ptr[a + 1]]
        nodes = np.unique(elements[elems]) if elems.size else np.array([a])
        patch_nodes.append(nodes)
        patch_ptr[a + 1] = patch_ptr[a] + nodes.size
        patch_pos[ptr[a]:ptr[a + 1]] = np.searchsorted(nodes, elements[elems])
    out = (ptr, adj, patch_ptr, np.concatenate(patch_nodes).astype(np.int64), patch_pos)
    if len(_PATCH_CACHE) > 64:
        _PATCH_CACHE.clear()
    _PATCH_CACHE[key] = out
    return out


_NO_WEIGHTS = (np.zeros((1, 3)), np.zeros((3, 1, 1)))


def _vertex_weight_data(fd):
    """(Lw (q, 3), Hw (3, 2k, 2k)) of a VOLUME_PER_VERTEX_WEIGHTED
    formulation, else placeholders of the kernels' array ranks."""
    if fd.volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
        return fd.vertex_weights, fd.vertex_area_hessians
    return _NO_WEIGHTS


_NO_CELLS = (np.zeros((1, 4), dtype=np.int64), np.full((1, 2), -1, dtype=np.int64),
             np.zeros((1, 2, 3), dtype=np.int64))


def _cell_data(fd, elements):
    """(shear_on_edges, cell nodes, cell triangles, positions) for the kernels."""
    if fd.shear_mode != SHEAR_ON_EDGES:
        return (False,) + _NO_CELLS
    cells = edge_cells(elements)
    return True, cells.nodes, cells.elements, cells.positions


def _law_code(material: Material) -> int:
    if material.model == "rigid":
        raise ValueError("a rigid material has no internal force; use the rigid-body dofs")
    return material.code


def internal_force_and_tangent(formulation: str, material: Material, X, elements, u,
                               need_tangent: bool = True, out_f=None, out_K=None):
    """Internal force and consistent tangent of B bodies.

    Parameters
    ----------
    formulation : one of ``deckrun.fem.formulations.FORMULATIONS``
    material : Material (linear or neohookean)
    X : (B, n, 2) or (n, 2) reference coordinates, m
    elements : (m, 3) or (m, 6) int connectivity (ReferenceMesh order)
    u : (B, n, 2) displacements, m
    need_tangent : also form K
    out_f : optional (B, 2n) float64 C-contiguous array to fill
    out_K : optional (B, 2n, 2n) float64 C-contiguous array to fill

    Returns
    -------
    f : (B, 2n) internal force dW/du, N/m
    K : (B, 2n, 2n) symmetric tangent d2W/du2, N/m^2, or None

    Raises
    ------
    ElementInversion (NumericalFailure) when an element has det F <= 0.
    """
    fd = formulation_data(formulation)
    X, u = _as_batch(X, u)
    B, n, _ = X.shape
    elements = _check_elements(fd, elements, n)
    m, k = elements.shape
    law = _law_code(material)
    f = np.empty((B, 2 * n)) if out_f is None else out_f
    if f.shape != (B, 2 * n):
        raise ValueError(f"out_f must have shape {(B, 2 * n)}, got {f.shape}")
    if need_tangent:
        K = np.empty((B, 2 * n, 2 * n)) if out_K is None else out_K
        if K.shape != (B, 2 * n, 2 * n):
            raise ValueError(f"out_K must have shape {(B, 2 * n, 2 * n)}, got {K.shape}")
    else:
        K = np.empty((1, 1, 1))
    ptr, adj, pptr, pnodes, ppos = node_patches(elements, n, fd.volume_corners)
    g = np.empty((B, m, 2 * k))
    ve = np.empty((B, m))
    Ve = np.empty((B, m))
    pnode = np.empty((B, n))
    cnode = np.empty((B, n))
    status = np.empty(B, dtype=np.int64)
    status_J = np.zeros(B)
    Lw, Hw = _vertex_weight_data(fd)
    if fd.volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
        g3, ve3, Ve3 = np.empty((B, m, 3, 2 * k)), np.empty((B, m, 3)), np.empty((B, m, 3))
    else:
        g3, ve3, Ve3 = np.empty((1, 1, 1, 1)), np.empty((1, 1, 1)), np.empty((1, 1, 1))
    kern.force_tangent_kernel(X, u, elements, fd.dN, fd.w, fd.area_hessian, fd.volume_mode,
                              fd.volume_corners, ptr, adj, pptr, pnodes, ppos, Lw, Hw, law,
                              material.mu, material.lam, need_tangent, f, K, g, ve, Ve,
                              pnode, cnode, status, status_J, g3, ve3, Ve3,
                              *_cell_data(fd, elements))
    bad = np.flatnonzero(status >= 0)
    if bad.size:
        b = bad[0]
        raise ElementInversion(b, status[b], status_J[b], formulation)
    return f, (K if need_tangent else None)


def strain_energy(formulation: str, material: Material, X, elements, u) -> np.ndarray:
    """Stored strain energy per unit thickness of each body, (B,), J/m.

    Raises ElementInversion when an element has det F <= 0 (neo-Hookean).
    """
    fd = formulation_data(formulation)
    X, u = _as_batch(X, u)
    B, n, _ = X.shape
    elements = _check_elements(fd, elements, n)
    law = _law_code(material)
    ptr, adj, _, _, _ = node_patches(elements, n, fd.volume_corners)
    energy = np.empty(B)
    status = np.empty(B, dtype=np.int64)
    status_J = np.zeros(B)
    kern.energy_kernel(X, u, elements, fd.dN, fd.w, fd.volume_mode, fd.volume_corners, ptr, adj,
                       _vertex_weight_data(fd)[0],
                       law, material.mu, material.lam, energy, status, status_J,
                       *_cell_data(fd, elements))
    bad = np.flatnonzero(status >= 0)
    if bad.size:
        b = bad[0]
        raise ElementInversion(b, status[b], status_J[b], formulation)
    return energy


def element_jacobians(formulation: str, X, elements, u) -> np.ndarray:
    """det F at the stiffness quadrature points, (B, m, q) (q = 1 for T3)."""
    fd = formulation_data(formulation)
    X, u = _as_batch(X, u)
    elements = _check_elements(fd, elements, X.shape[1])
    F, _, _ = reference.kinematics(fd, X, elements, u)
    return np.linalg.det(F)


def _scalar_mass(fd, X, elements, density):
    """Element consistent scalar mass matrices (m, k, k), kg/m."""
    pts, w = quadrature(fd.mass_rule)
    N, dN = shape_functions(fd.element_type, pts)
    G = np.einsum("mki,qka->mqia", X[elements], dN)
    jX = np.linalg.det(G)
    if np.any(jX <= 0):
        e = int(np.argwhere(jX <= 0)[0, 0])
        raise ValueError(f"reference element {e} is inverted or degenerate (not ccw?)")
    Me = density * np.einsum("q,mq,qi,qj->mij", w, jX, N, N)
    # exact symmetry (einsum's summation order differs between ij and ji)
    return 0.5 * (Me + np.swapaxes(Me, 1, 2))


def lumped_mass(formulation: str, X, elements, density: float) -> np.ndarray:
    """Lumped nodal masses (n,), kg/m (per unit thickness).

    T3 / T3-ANP: row-sum lumping (one third of each element's mass per
    corner).  T6: HRZ lumping (diagonal of the consistent mass scaled to the
    element mass) because row-sum lumping gives zero corner masses of a
    quadratic triangle; straight T6 gets corners 3/57, mid-sides 16/57.
    """
    fd = formulation_data(formulation)
    X = np.asarray(X, dtype=float)
    elements = _check_elements(fd, elements, X.shape[0])
    Me = _scalar_mass(fd, X, elements, density)
    if fd.mass_lumping == LUMPING_ROW_SUM:
        lm = Me.sum(axis=2)
    else:
        d = np.einsum("mii->mi", Me)
        lm = d * (Me.sum(axis=(1, 2)) / d.sum(axis=1))[:, None]
    out = np.zeros(X.shape[0])
    np.add.at(out, elements, lm)
    return out


def consistent_mass(formulation: str, X, elements, density: float) -> np.ndarray:
    """Consistent mass matrix (2n, 2n), kg/m, node-major dofs."""
    fd = formulation_data(formulation)
    X = np.asarray(X, dtype=float)
    elements = _check_elements(fd, elements, X.shape[0])
    Me = _scalar_mass(fd, X, elements, density)
    n = X.shape[0]
    M = np.zeros((n, n))
    np.add.at(M, (elements[:, :, None], elements[:, None, :]), Me)
    out = np.zeros((2 * n, 2 * n))
    out[0::2, 0::2] = M
    out[1::2, 1::2] = M
    return out


def _nodal_sum(per_node, nodes, n):
    """(B, n): the sum over elements of ``per_node`` (B, m, c), the share of
    each element's c nodes ``nodes`` (m, c), at those nodes."""
    out = np.zeros((per_node.shape[0], n))
    for c in range(nodes.shape[1]):
        np.add.at(out, (slice(None), nodes[:, c]), per_node[:, :, c])
    return out


def _edge_cell_shear_stress(material, X, elements, u):
    """Cauchy shear part of the edge cells of every triangle, (B, m, 3, 2, 2),
    Pa: the cells of its edges 01, 12, 20."""
    cells = edge_cells(elements)
    b, _ = cell_gradients(X, elements, cells)
    F = np.eye(2) + np.einsum("bcki,bckJ->bciJ", u[:, cells.nodes], b)
    J = np.linalg.det(F)
    if material.model == "neohookean" and np.any(J <= 0):
        bb, c = np.argwhere(J <= 0)[0]
        raise ElementInversion(bb, cells.elements[c, 0], J[bb, c], "T3-ES")
    return _shear_stress(material, F, J)[:, cells.of_element]


def _shear_stress(material, F, J):
    """The Cauchy stress of the shear part at deformation gradients F
    (..., 2, 2) with det F = J (...), Pa: (mu/J)(F F^T - I) in-plane with
    sigma_33 = 0 (neo-Hookean), 2 mu eps (linear)."""
    if material.model == "neohookean":
        return material.mu / J[..., None, None] * (np.einsum("...iJ,...kJ->...ik", F, F)
                                                   - np.eye(2))
    H = F - np.eye(2)
    return material.mu * (H + np.swapaxes(H, -1, -2))


def element_fields(formulation: str, material: Material, X, elements, u) -> dict:
    """Per-element stress and strain measures of B bodies.

    Returns a dict of arrays:
      ``cauchy`` (B, m, 3, 3) Cauchy stress, Pa, incl. sigma_33 (plane strain);
         T6: average over the element's quadrature points; the volumetric
         part is the one the formulation uses (element, nodal average for
         T3-ANP = mean of the element's nodal pressures, element mean J for
         T6, mean of the element's vertex pressures for T6-ANP); T3-ES: the
         shear part is the mean over the element's three edge cells (each
         holds a third of the element), the volumetric part T3-ANP's.
      ``J`` (B, m) det F (T3, T3-ANP), element-mean J = v_e / V_e (T6);
         for the linear law 1 + div u.
      ``pressure`` (B, m) -tr(sigma)/3, Pa;  ``von_mises`` (B, m), Pa.
    Raises ElementInversion if an element has det F <= 0 (neo-Hookean).
    """
    fd = formulation_data(formulation)
    X, u = _as_batch(X, u)
    B, n, _ = X.shape
    elements = _check_elements(fd, elements, n)
    m, k = elements.shape
    _law_code(material)
    lam = material.lam
    F, jX, dNdX = reference.kinematics(fd, X, elements, u)
    detF = np.linalg.det(F)                                # (B, m, q)
    wq = fd.w * jX
    Ve = wq.sum(axis=2)
    neo = material.model == "neohookean"
    if neo:
        bad = np.argwhere(detF <= 0)
        if bad.size:
            b, e, q = bad[0]
            raise ElementInversion(b, e, detF[b, e, q], formulation)
        jq = detF
    else:
        jq = 1.0 + np.trace(F - np.eye(2), axis1=-2, axis2=-1)   # the linear law's J
    ve = np.sum(wq * jq, axis=2)
    if fd.shear_mode == SHEAR_ON_EDGES:
        # each third of a triangle carries the shear stress of its edge's cell
        s_mu = _edge_cell_shear_stress(material, X, elements, u).mean(axis=2)
    else:
        s_mu = np.einsum("bmq,bmqij->bmij", wq, _shear_stress(material, F, detF)) \
            / Ve[..., None, None]
    if fd.volume_mode == VOLUME_PER_ELEMENT:
        Jg = ve / Ve
        _, dU, _ = reference._U(material.model, lam, Jg)
        p_vol = dU
    elif fd.volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
        # T6-ANP: the vertex pressures of the formulation (hat-weighted
        # areas); p is linear over the element, its mean the vertices' mean
        Lw = fd.vertex_weights                                 # (q, 3)
        corners = elements[:, :3]
        vn = _nodal_sum(np.einsum("bmq,qc,bmq->bmc", wq, Lw, jq), corners, n)
        Vn = _nodal_sum(np.einsum("bmq,qc->bmc", wq, Lw), corners, n)
        _, dUn, _ = reference._U(material.model, lam, vn[:, corners] / Vn[:, corners])
        p_vol = dUn.mean(axis=2)
    else:
        # T3-ANP: a third of each element's area to each of its nodes
        vn = _nodal_sum(np.repeat(ve[..., None] / k, k, axis=2), elements, n)
        Vn = _nodal_sum(np.repeat(Ve[..., None] / k, k, axis=2), elements, n)
        _, dUn, _ = reference._U(material.model, lam, vn / Vn)
        p_vol = dUn[:, elements].mean(axis=2)
    sigma = np.zeros((B, m, 3, 3))
    sigma[..., :2, :2] = s_mu
    sigma[..., 0, 0] += p_vol
    sigma[..., 1, 1] += p_vol
    sigma[..., 2, 2] = p_vol
    tr = np.trace(sigma, axis1=-2, axis2=-1)
    dev = sigma - (tr / 3.0)[..., None, None] * np.eye(3)
    # one-point rule and the neo-Hookean law: the J of its one point
    J = detF[..., 0] if neo and fd.w.size == 1 else ve / Ve
    return {
        "cauchy": sigma,
        "J": J,
        "pressure": -tr / 3.0,
        "von_mises": np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev)),
    }
