"""Numba kernels: strain energy, internal force and dense tangent of B bodies
that share one reference mesh (total Lagrangian, plane strain, per unit
thickness).  The pure-numpy twin used by the tests is ``reference.py``.

Energy evaluated (see ``material.py`` and ``elements.py``)::

    Pi(u) = sum_e sum_q w_q jX_q W_mu(F_q) + sum_g V_g U(v_g / V_g)

g runs over volumetric groups: elements (T3, T6) or nodes (T3-ANP: every
node; T6-ANP: the vertex nodes, each with a third of the area of the
elements around it), with v_g, V_g the current and reference group areas (linearised current area
V + int div u for the linear law).  The force is dPi/du and the tangent
d^2Pi/du^2, so the tangent is symmetric for every formulation.

Kernel conventions: X, u (B, n, 2) float64; elements (m, k) int64; dofs
node-major; outputs are filled in place; ``status[b]`` is -1 when body b was
evaluated, else the index of the first element with J <= 0 (neo-Hookean
only: the linear law is defined for any J) and ``status_J[b]`` its J.
No array is allocated inside an element loop (small work arrays are made
once per body).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .formulations import VOLUME_PER_ELEMENT, VOLUME_PER_VERTEX_WEIGHTED

LAW_LINEAR = 0
LAW_NEOHOOKEAN = 1


@njit(cache=True, inline="always")
def _U_derivatives(law, lam, J):
    """First and second derivative of the volumetric energy U(J), Pa."""
    if law == LAW_NEOHOOKEAN:
        lj = np.log(J)
        return lam * lj / J, lam * (1.0 - lj) / (J * J)
    return lam * (J - 1.0), lam


@njit(cache=True, inline="always")
def _U(law, lam, J):
    if law == LAW_NEOHOOKEAN:
        lj = np.log(J)
        return 0.5 * lam * lj * lj
    return 0.5 * lam * (J - 1.0) ** 2


@njit(cache=True, inline="always")
def _shear_at_point(F00, F01, F10, F11, J, dNdX, k, wq, law, mu, need_tangent, cvec, fe, Ke):
    """Add the shear part of one point of weight wq (m^2) to fe (2k,) and Ke
    (2k, 2k): F the deformation gradient there (J its determinant, > 0 for
    the neo-Hookean law), dNdX (k, 2) the reference gradients of the k
    nodes' shape functions. Fills cvec (k, 2) with the current gradients
    dN/dx (neo-Hookean; the reference ones for the linear law)."""
    if law == LAW_NEOHOOKEAN:
        # F^{-T}
        t00 = F11 / J
        t01 = -F10 / J
        t10 = -F01 / J
        t11 = F00 / J
        P00 = mu * (F00 - t00)
        P01 = mu * (F01 - t01)
        P10 = mu * (F10 - t10)
        P11 = mu * (F11 - t11)
        for I in range(k):
            # c_I[i] = F^{-T}_iJ dN_I/dX_J = dN_I/dx_i
            cvec[I, 0] = t00 * dNdX[I, 0] + t01 * dNdX[I, 1]
            cvec[I, 1] = t10 * dNdX[I, 0] + t11 * dNdX[I, 1]
    else:
        e01 = 0.5 * (F01 + F10)
        P00 = 2.0 * mu * (F00 - 1.0)
        P01 = 2.0 * mu * e01
        P10 = P01
        P11 = 2.0 * mu * (F11 - 1.0)
        for I in range(k):
            cvec[I, 0] = dNdX[I, 0]
            cvec[I, 1] = dNdX[I, 1]
    for I in range(k):
        fe[2 * I] += wq * (P00 * dNdX[I, 0] + P01 * dNdX[I, 1])
        fe[2 * I + 1] += wq * (P10 * dNdX[I, 0] + P11 * dNdX[I, 1])
    if need_tangent:
        # A_iJkL = mu d_ik d_JL + mu c-terms; block (I,K) of the tangent:
        # mu d_ik (a_I . a_K) + mu c_I[k] c_K[i]
        for I in range(k):
            for K in range(k):
                dot = dNdX[I, 0] * dNdX[K, 0] + dNdX[I, 1] * dNdX[K, 1]
                s = wq * mu
                Ke[2 * I, 2 * K] += s * (dot + cvec[I, 0] * cvec[K, 0])
                Ke[2 * I, 2 * K + 1] += s * cvec[I, 1] * cvec[K, 0]
                Ke[2 * I + 1, 2 * K] += s * cvec[I, 0] * cvec[K, 1]
                Ke[2 * I + 1, 2 * K + 1] += s * (dot + cvec[I, 1] * cvec[K, 1])


@njit(cache=True, inline="always")
def _shear_and_volume(Xb, ub, conn, dN, w, law, mu, need_tangent,
                      dNdX, cvec, fe, Ke, ge, weighted, Lw, va, Va, ga):
    """Shear part (force fe (2k,), tangent Ke (2k,2k)) and the current /
    reference area of one element with its gradient ge (2k,).

    With ``weighted`` also the areas weighted by the vertex hat functions
    Lw (q, 3) at the quadrature points: va, Va (3,) current / reference,
    ga (3, 2k) the gradients of va (T6-ANP).

    Returns (v, V, Jmin): current area (or its linearisation), reference
    area, smallest det F over the quadrature points.
    """
    k = conn.shape[0]
    nq = w.shape[0]
    v = 0.0
    V = 0.0
    Jmin = 1e300
    for a in range(2 * k):
        fe[a] = 0.0
        ge[a] = 0.0
    if weighted:
        for c in range(3):
            va[c] = 0.0
            Va[c] = 0.0
            for a in range(2 * k):
                ga[c, a] = 0.0
    if need_tangent:
        for a in range(2 * k):
            for c in range(2 * k):
                Ke[a, c] = 0.0
    for q in range(nq):
        g00 = 0.0
        g01 = 0.0
        g10 = 0.0
        g11 = 0.0
        for I in range(k):
            nI = conn[I]
            g00 += Xb[nI, 0] * dN[q, I, 0]
            g01 += Xb[nI, 0] * dN[q, I, 1]
            g10 += Xb[nI, 1] * dN[q, I, 0]
            g11 += Xb[nI, 1] * dN[q, I, 1]
        jX = g00 * g11 - g01 * g10
        # inverse of G[i, alpha] indexed [alpha, J]
        i00 = g11 / jX
        i01 = -g01 / jX
        i10 = -g10 / jX
        i11 = g00 / jX
        F00 = 1.0
        F01 = 0.0
        F10 = 0.0
        F11 = 1.0
        for I in range(k):
            d0 = dN[q, I, 0] * i00 + dN[q, I, 1] * i10
            d1 = dN[q, I, 0] * i01 + dN[q, I, 1] * i11
            dNdX[I, 0] = d0
            dNdX[I, 1] = d1
            nI = conn[I]
            F00 += ub[nI, 0] * d0
            F01 += ub[nI, 0] * d1
            F10 += ub[nI, 1] * d0
            F11 += ub[nI, 1] * d1
        J = F00 * F11 - F01 * F10
        if J < Jmin:
            Jmin = J
        wq = w[q] * jX
        V += wq
        if weighted:
            for c in range(3):
                Va[c] += Lw[q, c] * wq
        if law == LAW_NEOHOOKEAN and J <= 0.0:
            # inverted: the caller stops; skip the (undefined) rest
            continue
        _shear_at_point(F00, F01, F10, F11, J, dNdX, k, wq, law, mu, need_tangent,
                        cvec, fe, Ke)
        if law == LAW_NEOHOOKEAN:
            v += wq * J
            for I in range(k):
                ge[2 * I] += wq * J * cvec[I, 0]
                ge[2 * I + 1] += wq * J * cvec[I, 1]
            if weighted:
                for c in range(3):
                    s = Lw[q, c] * wq * J
                    va[c] += s
                    for I in range(k):
                        ga[c, 2 * I] += s * cvec[I, 0]
                        ga[c, 2 * I + 1] += s * cvec[I, 1]
        else:
            v += wq * (F00 + F11 - 1.0)
            for I in range(k):
                ge[2 * I] += wq * dNdX[I, 0]
                ge[2 * I + 1] += wq * dNdX[I, 1]
            if weighted:
                for c in range(3):
                    s = Lw[q, c] * wq
                    va[c] += s * (F00 + F11 - 1.0)
                    for I in range(k):
                        ga[c, 2 * I] += s * dNdX[I, 0]
                        ga[c, 2 * I + 1] += s * dNdX[I, 1]
    return v, V, Jmin


@njit(cache=True, inline="always")
def _add_patch_outer(K, b, patch_nodes, p0, npat, s, dva):
    """K[b] += s dva dva^T on the dofs of one node's patch (patch_nodes[p0:
    p0 + npat]): the volumetric stiffness of one nodal group."""
    for r in range(2 * npat):
        row = 2 * patch_nodes[p0 + r // 2] + r % 2
        sr = s * dva[r]
        for c in range(2 * npat):
            K[b, row, 2 * patch_nodes[p0 + c // 2] + c % 2] += sr * dva[c]


@njit(cache=True)
def _vertex_of(conn, a):
    """Position (0..2) of vertex node a in element connectivity conn."""
    for c in range(3):
        if conn[c] == a:
            return c
    return -1


@njit(cache=True)
def _vertex_weighted_volume(b, elements, node_ptr, node_elems, patch_ptr, patch_nodes, patch_pos,
                            Hw, law, lam, need_tangent, f, K, g3, ve3, Ve3, pnode, cnode, dva):
    """Volumetric force and tangent of body b for VOLUME_PER_VERTEX_WEIGHTED:
    v_a = sum over the elements e around vertex a of int_e L_a J dA (ve3),
    U(v_a / V_a) per vertex; f += sum_a U'(J_a) dv_a/du, K += sum_a
    U''/V_a dv_a dv_a^T + U'(J_a) d2v_a/du2 (neo-Hookean only)."""
    m, k = elements.shape
    n = node_ptr.shape[0] - 1
    for a in range(n):
        pnode[b, a] = 0.0
        cnode[b, a] = 0.0
        if node_ptr[a + 1] == node_ptr[a]:
            continue
        vn = 0.0
        Vn = 0.0
        for p in range(node_ptr[a], node_ptr[a + 1]):
            e = node_elems[p]
            c = _vertex_of(elements[e], a)
            vn += ve3[b, e, c]
            Vn += Ve3[b, e, c]
        dU, d2U = _U_derivatives(law, lam, vn / Vn)
        pnode[b, a] = dU
        cnode[b, a] = d2U / Vn
    for e in range(m):
        conn = elements[e]
        for c in range(3):
            pa = pnode[b, conn[c]]
            for r in range(2 * k):
                f[b, 2 * conn[r // 2] + r % 2] += pa * g3[b, e, c, r]
            if need_tangent and law == LAW_NEOHOOKEAN:
                for r in range(2 * k):
                    row = 2 * conn[r // 2] + r % 2
                    for s in range(2 * k):
                        K[b, row, 2 * conn[s // 2] + s % 2] += pa * Hw[c, r, s]
    if not need_tangent:
        return
    for a in range(n):
        if node_ptr[a + 1] == node_ptr[a]:
            continue
        p0 = patch_ptr[a]
        npat = patch_ptr[a + 1] - p0
        for r in range(2 * npat):
            dva[r] = 0.0
        for p in range(node_ptr[a], node_ptr[a + 1]):
            e = node_elems[p]
            c = _vertex_of(elements[e], a)
            for I in range(k):
                q = patch_pos[p, I]
                dva[2 * q] += g3[b, e, c, 2 * I]
                dva[2 * q + 1] += g3[b, e, c, 2 * I + 1]
        _add_patch_outer(K, b, patch_nodes, p0, npat, cnode[b, a], dva)


@njit(cache=True)
def _cell_gradients(Xb, elements, cell_elems, cell_pos, cell, bvec):
    """The smoothed shape-function gradients of one edge cell: bvec[I] =
    (1/A_c) sum over the cell's triangles e of (A_e/3) grad N_I|e, 1/m,
    written into bvec (4, 2) in the order of the cell's nodes (a padded
    node gets zero); returns the cell's area A_c (a third of each of its
    triangles), m^2."""
    for I in range(4):
        bvec[I, 0] = 0.0
        bvec[I, 1] = 0.0
    area = 0.0
    for s in range(2):
        e = cell_elems[cell, s]
        if e < 0:
            continue
        n0, n1, n2 = elements[e, 0], elements[e, 1], elements[e, 2]
        x0, y0 = Xb[n0, 0], Xb[n0, 1]
        x1, y1 = Xb[n1, 0], Xb[n1, 1]
        x2, y2 = Xb[n2, 0], Xb[n2, 1]
        # A_e / 3 times grad N_i = A_e / 3 (rot of the opposite edge) / 2 A_e
        bvec[cell_pos[cell, s, 0], 0] += (y1 - y2) / 6.0
        bvec[cell_pos[cell, s, 0], 1] += (x2 - x1) / 6.0
        bvec[cell_pos[cell, s, 1], 0] += (y2 - y0) / 6.0
        bvec[cell_pos[cell, s, 1], 1] += (x0 - x2) / 6.0
        bvec[cell_pos[cell, s, 2], 0] += (y0 - y1) / 6.0
        bvec[cell_pos[cell, s, 2], 1] += (x1 - x0) / 6.0
        area += ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)) / 6.0
    for I in range(4):
        bvec[I, 0] /= area
        bvec[I, 1] /= area
    return area


@njit(cache=True)
def _cell_grad_u(ub, conn, bvec):
    """The smoothed displacement gradient (H00, H01, H10, H11) of one cell,
    sum over its nodes I of u_I (x) bvec[I] (``_cell_gradients``)."""
    H00 = 0.0
    H01 = 0.0
    H10 = 0.0
    H11 = 0.0
    for I in range(4):
        nI = conn[I]
        H00 += ub[nI, 0] * bvec[I, 0]
        H01 += ub[nI, 0] * bvec[I, 1]
        H10 += ub[nI, 1] * bvec[I, 0]
        H11 += ub[nI, 1] * bvec[I, 1]
    return H00, H01, H10, H11


@njit(cache=True)
def _edge_cell_shear(b, Xb, ub, elements, cell_nodes, cell_elems, cell_pos, law, mu,
                     need_tangent, f, K, status, status_J):
    """Shear part of body b on the edge smoothing cells (ES-FEM), added to
    f[b] and K[b]: each cell's smoothed gradient (``deckrun.fem.smoothing``)
    gives one constant F over the cell's area. A cell with det F <= 0
    (neo-Hookean) sets status[b] to its first triangle and stops."""
    bvec = np.empty((4, 2))
    cvec = np.empty((4, 2))
    fe = np.empty(8)
    Ke = np.empty((8, 8))
    for cell in range(cell_nodes.shape[0]):
        conn = cell_nodes[cell]
        area = _cell_gradients(Xb, elements, cell_elems, cell_pos, cell, bvec)
        H00, H01, H10, H11 = _cell_grad_u(ub, conn, bvec)
        F00 = 1.0 + H00
        F01 = H01
        F10 = H10
        F11 = 1.0 + H11
        J = F00 * F11 - F01 * F10
        if law == LAW_NEOHOOKEAN and J <= 0.0:
            status[b] = cell_elems[cell, 0]
            status_J[b] = J
            return
        for a in range(8):
            fe[a] = 0.0
            if need_tangent:
                for c in range(8):
                    Ke[a, c] = 0.0
        _shear_at_point(F00, F01, F10, F11, J, bvec, 4, area, law, mu, need_tangent,
                        cvec, fe, Ke)
        for a in range(8):
            f[b, 2 * conn[a // 2] + a % 2] += fe[a]
        if need_tangent:
            for a in range(8):
                r = 2 * conn[a // 2] + a % 2
                for c in range(8):
                    K[b, r, 2 * conn[c // 2] + c % 2] += Ke[a, c]


@njit(cache=True)
def _edge_cell_energy(Xb, ub, elements, cell_nodes, cell_elems, cell_pos, law, mu):
    """Shear energy on the edge smoothing cells of one body, J/m, and the
    index of the first triangle of the first cell with det F <= 0
    (neo-Hookean; -1 if none) with that det F."""
    W = 0.0
    bvec = np.empty((4, 2))
    for cell in range(cell_nodes.shape[0]):
        conn = cell_nodes[cell]
        area = _cell_gradients(Xb, elements, cell_elems, cell_pos, cell, bvec)
        H00, H01, H10, H11 = _cell_grad_u(ub, conn, bvec)
        if law == LAW_NEOHOOKEAN:
            a00 = 1.0 + H00
            a11 = 1.0 + H11
            J = a00 * a11 - H01 * H10
            if J <= 0.0:
                return W, cell_elems[cell, 0], J
            I1 = a00 * a00 + H01 * H01 + H10 * H10 + a11 * a11 + 1.0
            W += area * (0.5 * mu * (I1 - 3.0) - mu * np.log(J))
        else:
            e01 = 0.5 * (H01 + H10)
            W += area * mu * (H00 * H00 + H11 * H11 + 2.0 * e01 * e01)
    return W, -1, 1.0


@njit(parallel=True, cache=True)
def force_tangent_kernel(X, u, elements, dN, w, Hv, volume_mode, kv,
                         node_ptr, node_elems, patch_ptr, patch_nodes, patch_pos,
                         Lw, Hw, law, mu, lam, need_tangent,
                         f, K, g, ve, Ve, pnode, cnode, status, status_J, g3, ve3, Ve3,
                         shear_on_edges, cell_nodes, cell_elems, cell_pos):
    """Internal force f (B, 2n) and tangent K (B, 2n, 2n) of B bodies.

    g (B, m, 2k), ve/Ve (B, m), pnode/cnode (B, n) are work arrays.
    Nodal volumetric average (VOLUME_PER_NODE) only: the first kv nodes of
    an element (its vertices) share its area, 1/kv each; node_ptr (n+1,),
    node_elems: node -> elements it is a vertex of (CSR; empty for a T6's
    mid-side node, which is no volumetric group); patch_ptr (n+1,),
    patch_nodes: the nodes of each node's element patch (CSR);
    patch_pos (len(node_elems), k): position in the patch of node a of
    each corner of each adjacent element.
    Vertex-weighted average (VOLUME_PER_VERTEX_WEIGHTED, T6-ANP): Lw (q, 3) the vertex
    hat functions at the quadrature points, Hw (3, 2k, 2k) the Hessians of
    the weighted areas; g3 (B, m, 3, 2k), ve3/Ve3 (B, m, 3) work arrays
    (else any (1, 1, 1, 1) / (1, 1, 1) arrays).
    Edge-smoothed shear (``shear_on_edges``, T3-ES): the elements carry the
    volumetric term only and the shear part lives on the edge cells
    cell_nodes (c, 4), cell_elems (c, 2), cell_pos (c, 2, 3) of
    ``deckrun.fem.smoothing.EdgeCells`` (else any (1, 4) / (1, 2) /
    (1, 2, 3) arrays).
    """
    B = X.shape[0]
    mu_elements = 0.0 if shear_on_edges else mu
    m, k = elements.shape
    n = X.shape[1]
    max_patch = 1
    for a in range(n):
        max_patch = max(max_patch, patch_ptr[a + 1] - patch_ptr[a])
    weighted = volume_mode == VOLUME_PER_VERTEX_WEIGHTED
    for b in prange(B):
        dNdX = np.empty((k, 2))
        cvec = np.empty((k, 2))
        fe = np.empty(2 * k)
        Ke = np.empty((2 * k, 2 * k))
        dva = np.empty(2 * max_patch)
        va = np.empty(3)
        Va = np.empty(3)
        ga = np.empty((3, 2 * k))
        status[b] = -1
        for a in range(2 * n):
            f[b, a] = 0.0
        if need_tangent:
            for a in range(2 * n):
                for c in range(2 * n):
                    K[b, a, c] = 0.0
        Xb = X[b]
        ub = u[b]
        for e in range(m):
            conn = elements[e]
            ge = g[b, e]
            v, V, Jmin = _shear_and_volume(Xb, ub, conn, dN, w, law, mu_elements, need_tangent,
                                           dNdX, cvec, fe, Ke, ge, weighted, Lw, va, Va, ga)
            if law == LAW_NEOHOOKEAN and Jmin <= 0.0:
                status[b] = e
                status_J[b] = Jmin
                break
            ve[b, e] = v
            Ve[b, e] = V
            if weighted:
                for c in range(3):
                    ve3[b, e, c] = va[c]
                    Ve3[b, e, c] = Va[c]
                    for a in range(2 * k):
                        g3[b, e, c, a] = ga[c, a]
            if volume_mode == VOLUME_PER_ELEMENT:
                # element-mean J: the volumetric term is local to the element
                dU, d2U = _U_derivatives(law, lam, v / V)
                for a in range(2 * k):
                    fe[a] += dU * ge[a]
                if need_tangent:
                    s = d2U / V
                    for a in range(2 * k):
                        for c in range(2 * k):
                            Ke[a, c] += s * ge[a] * ge[c]
                    if law == LAW_NEOHOOKEAN:
                        for a in range(2 * k):
                            for c in range(2 * k):
                                Ke[a, c] += dU * Hv[a, c]
            for a in range(2 * k):
                f[b, 2 * conn[a // 2] + a % 2] += fe[a]
            if need_tangent:
                for a in range(2 * k):
                    r = 2 * conn[a // 2] + a % 2
                    for c in range(2 * k):
                        K[b, r, 2 * conn[c // 2] + c % 2] += Ke[a, c]
        if status[b] < 0 and shear_on_edges:
            _edge_cell_shear(b, Xb, ub, elements, cell_nodes, cell_elems, cell_pos, law, mu,
                             need_tangent, f, K, status, status_J)
        if status[b] >= 0 or volume_mode == VOLUME_PER_ELEMENT:
            continue
        if weighted:
            _vertex_weighted_volume(b, elements, node_ptr, node_elems, patch_ptr, patch_nodes,
                                    patch_pos, Hw, law, lam, need_tangent, f, K, g3, ve3, Ve3,
                                    pnode, cnode, dva)
            continue
        # nodal areas: one kv-th of each element the node is a vertex of
        for a in range(n):
            if node_ptr[a + 1] == node_ptr[a]:
                pnode[b, a] = 0.0
                cnode[b, a] = 0.0
                continue
            vn = 0.0
            Vn = 0.0
            for p in range(node_ptr[a], node_ptr[a + 1]):
                e = node_elems[p]
                vn += ve[b, e] / kv
                Vn += Ve[b, e] / kv
            dU, d2U = _U_derivatives(law, lam, vn / Vn)
            pnode[b, a] = dU
            cnode[b, a] = d2U / Vn
        # sum_a p_a dv_a/du = sum_e pbar_e g_e (and the same for the area Hessian)
        for e in range(m):
            conn = elements[e]
            pbar = 0.0
            for I in range(kv):
                pbar += pnode[b, conn[I]]
            pbar /= kv
            ge = g[b, e]
            for a in range(2 * k):
                f[b, 2 * conn[a // 2] + a % 2] += pbar * ge[a]
            if need_tangent and law == LAW_NEOHOOKEAN:
                for a in range(2 * k):
                    r = 2 * conn[a // 2] + a % 2
                    for c in range(2 * k):
                        K[b, r, 2 * conn[c // 2] + c % 2] += pbar * Hv[a, c]
        if need_tangent:
            # sum_a c_a (dv_a/du)(dv_a/du)^T, dv_a/du = sum_{e ni a} g_e / kv,
            # gathered on node a's patch first (one outer product per node)
            for a in range(n):
                if node_ptr[a + 1] == node_ptr[a]:
                    continue
                p0 = patch_ptr[a]
                npat = patch_ptr[a + 1] - p0
                for r in range(2 * npat):
                    dva[r] = 0.0
                for p in range(node_ptr[a], node_ptr[a + 1]):
                    ge = g[b, node_elems[p]]
                    for I in range(k):
                        q = patch_pos[p, I]
                        dva[2 * q] += ge[2 * I] / kv
                        dva[2 * q + 1] += ge[2 * I + 1] / kv
                _add_patch_outer(K, b, patch_nodes, p0, npat, cnode[b, a], dva)


@njit(parallel=True, cache=True)
def energy_kernel(X, u, elements, dN, w, volume_mode, kv, node_ptr, node_elems,
                  Lw, law, mu, lam, energy, status, status_J,
                  shear_on_edges, cell_nodes, cell_elems, cell_pos):
    """Strain energy per unit thickness energy (B,), J/m, of B bodies
    (Lw: the vertex hat functions at the quadrature points, VOLUME_PER_VERTEX_WEIGHTED;
    the edge cells as in ``force_tangent_kernel``)."""
    B = X.shape[0]
    mu_elements = 0.0 if shear_on_edges else mu
    m, k = elements.shape
    n = X.shape[1]
    nq = w.shape[0]
    for b in prange(B):
        status[b] = -1
        ve = np.zeros(m)
        Ve = np.zeros(m)
        ve3 = np.zeros((m, 3))
        Ve3 = np.zeros((m, 3))
        Wsum = 0.0
        Xb = X[b]
        ub = u[b]
        for e in range(m):
            conn = elements[e]
            bad = False
            for q in range(nq):
                g00 = 0.0
                g01 = 0.0
                g10 = 0.0
                g11 = 0.0
                F00 = 0.0
                F01 = 0.0
                F10 = 0.0
                F11 = 0.0
                for I in range(k):
                    nI = conn[I]
                    g00 += Xb[nI, 0] * dN[q, I, 0]
                    g01 += Xb[nI, 0] * dN[q, I, 1]
                    g10 += Xb[nI, 1] * dN[q, I, 0]
                    g11 += Xb[nI, 1] * dN[q, I, 1]
                    F00 += ub[nI, 0] * dN[q, I, 0]
                    F01 += ub[nI, 0] * dN[q, I, 1]
                    F10 += ub[nI, 1] * dN[q, I, 0]
                    F11 += ub[nI, 1] * dN[q, I, 1]
                jX = g00 * g11 - g01 * g10
                # grad u = (du/dxi) G^{-1}
                H00 = (F00 * g11 - F01 * g10) / jX
                H01 = (-F00 * g01 + F01 * g00) / jX
                H10 = (F10 * g11 - F11 * g10) / jX
                H11 = (-F10 * g01 + F11 * g00) / jX
                wq = w[q] * jX
                Ve[e] += wq
                if volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
                    for c in range(3):
                        Ve3[e, c] += Lw[q, c] * wq
                if law == LAW_NEOHOOKEAN:
                    a00 = 1.0 + H00
                    a11 = 1.0 + H11
                    J = a00 * a11 - H01 * H10
                    if J <= 0.0:
                        bad = True
                        status_J[b] = J
                        break
                    I1 = a00 * a00 + H01 * H01 + H10 * H10 + a11 * a11 + 1.0
                    Wsum += wq * (0.5 * mu_elements * (I1 - 3.0) - mu_elements * np.log(J))
                    ve[e] += wq * J
                    if volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
                        for c in range(3):
                            ve3[e, c] += Lw[q, c] * wq * J
                else:
                    e01 = 0.5 * (H01 + H10)
                    Wsum += wq * mu_elements * (H00 * H00 + H11 * H11 + 2.0 * e01 * e01)
                    ve[e] += wq * (1.0 + H00 + H11)
                    if volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
                        for c in range(3):
                            ve3[e, c] += Lw[q, c] * wq * (1.0 + H00 + H11)
            if bad:
                status[b] = e
                break
        if status[b] < 0 and shear_on_edges:
            Wcells, bad_e, bad_J = _edge_cell_energy(Xb, ub, elements, cell_nodes, cell_elems,
                                                     cell_pos, law, mu)
            Wsum += Wcells
            if bad_e >= 0:
                status[b] = bad_e
                status_J[b] = bad_J
        if status[b] >= 0:
            energy[b] = np.inf  # never returned: the wrapper raises
            continue
        if volume_mode == VOLUME_PER_ELEMENT:
            for e in range(m):
                Wsum += Ve[e] * _U(law, lam, ve[e] / Ve[e])
        elif volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
            for a in range(n):
                vn = 0.0
                Vn = 0.0
                for p in range(node_ptr[a], node_ptr[a + 1]):
                    e = node_elems[p]
                    c = _vertex_of(elements[e], a)
                    vn += ve3[e, c]
                    Vn += Ve3[e, c]
                if Vn > 0.0:
                    Wsum += Vn * _U(law, lam, vn / Vn)
        else:
            for a in range(n):
                if node_ptr[a + 1] == node_ptr[a]:
                    continue
                vn = 0.0
                Vn = 0.0
                for p in range(node_ptr[a], node_ptr[a + 1]):
                    vn += ve[node_elems[p]] / kv
                    Vn += Ve[node_elems[p]] / kv
                Wsum += Vn * _U(law, lam, vn / Vn)
        energy[b] = Wsum
