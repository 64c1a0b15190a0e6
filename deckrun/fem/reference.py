"""Pure-numpy reference implementation of the element kernels.

Written independently of ``assembly_kernels.py`` (vectorised over elements,
full fourth-order tangent tensor, volumetric term through an explicit
group-gradient matrix) so the tests can compare the two.  Slow; for
tests and post-processing only.
"""

from __future__ import annotations

import numpy as np

from .elements import SHEAR_ON_EDGES, VOLUME_PER_NODE, VOLUME_PER_VERTEX_WEIGHTED, FormulationData
from .smoothing import cell_gradients, edge_cells

_I2 = np.eye(2)


def kinematics(fd: FormulationData, X: np.ndarray, elements: np.ndarray, u: np.ndarray):
    """Deformation gradients at the stiffness quadrature points.

    X, u : (B, n, 2) reference coordinates and displacements, m.
    Returns F (B, m, q, 2, 2), jX (B, m, q) reference Jacobians of the
    parent map, dNdX (B, m, q, k, 2) reference shape-function gradients, 1/m.
    """
    Xe = X[:, elements]                     # (B, m, k, 2)
    ue = u[:, elements]
    G = np.einsum("bmki,qka->bmqia", Xe, fd.dN)
    jX = np.linalg.det(G)
    Ginv = np.linalg.inv(G)                 # [alpha, J]
    dNdX = np.einsum("qka,bmqaJ->bmqkJ", fd.dN, Ginv)
    F = _I2 + np.einsum("bmki,bmqkJ->bmqiJ", ue, dNdX)
    return F, jX, dNdX


def _group_matrix(fd: FormulationData, n: int, elements: np.ndarray) -> np.ndarray:
    """C (ng, parts): group area = C @ part areas (the groups: elements or
    nodes; the parts: elements, or for VOLUME_PER_VERTEX_WEIGHTED the
    (element, vertex) pairs in element-major order)."""
    if fd.volume_mode == VOLUME_PER_VERTEX_WEIGHTED:
        m = elements.shape[0]
        C = np.zeros((n, 3 * m))
        for e in range(m):
            C[elements[e, :3], 3 * e + np.arange(3)] = 1.0
        return C[C.sum(axis=1) > 0]             # mid-side nodes are no group
    if fd.volume_mode == VOLUME_PER_NODE:
        kv = fd.volume_corners
        C = np.zeros((n, elements.shape[0]))
        for e in range(elements.shape[0]):
            C[elements[e, :kv], e] += 1.0 / kv
        return C[C.sum(axis=1) > 0]             # T6-ANP: mid-side nodes are no group
    return np.eye(elements.shape[0])


def _law(law: str, mu: float, lam: float, F: np.ndarray):
    """Shear energy density, P (…,2,2) and A (…,2,2,2,2) of the shear part."""
    if law == "neohookean":
        J = np.linalg.det(F)
        FiT = np.swapaxes(np.linalg.inv(F), -1, -2)
        W = 0.5 * mu * (np.einsum("...iJ,...iJ->...", F, F) + 1.0 - 3.0) - mu * np.log(J)
        P = mu * (F - FiT)
        A = mu * (np.einsum("ik,JL->iJkL", _I2, _I2)
                  + np.einsum("...iL,...kJ->...iJkL", FiT, FiT))
        return W, P, A
    H = F - _I2
    eps = 0.5 * (H + np.swapaxes(H, -1, -2))
    W = mu * np.einsum("...ij,...ij->...", eps, eps)
    P = 2.0 * mu * eps
    A = mu * (np.einsum("ik,JL->iJkL", _I2, _I2) + np.einsum("iL,Jk->iJkL", _I2, _I2))
    A = np.broadcast_to(A, F.shape[:-2] + (2, 2, 2, 2))
    return W, P, A


def _U(law, lam, J):
    if law == "neohookean":
        lj = np.log(J)
        return 0.5 * lam * lj ** 2, lam * lj / J, lam * (1 - lj) / J ** 2
    return 0.5 * lam * (J - 1) ** 2, lam * (J - 1), lam * np.ones_like(J)


def _edge_shear(law, mu, lam, X, elements, u, f, K):
    """Shear energy (J/m) of one body on its edge smoothing cells; adds the
    cells' force and tangent to f (2n,) and K (2n, 2n)."""
    cells = edge_cells(elements)
    b, A = cell_gradients(X[None], elements, cells)
    b, A = b[0], A[0]                                           # (c, 4, 2), (c,)
    F = _I2 + np.einsum("cki,ckJ->ciJ", u[cells.nodes], b)
    W, P, Aijkl = _law(law, mu, lam, F)
    fc = np.einsum("c,ciJ,ckJ->cki", A, P, b)
    Kc = np.einsum("c,cIJ,ciJkL,cKL->cIiKk", A, b, Aijkl, b)
    c = cells.nodes.shape[0]
    dofs = (2 * cells.nodes[:, :, None] + np.arange(2)).reshape(c, 8)
    np.add.at(f, dofs, fc.reshape(c, 8))
    np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Kc.reshape(c, 8, 8))
    return float(np.sum(A * W))


def energy_force_tangent(fd: FormulationData, law: str, mu: float, lam: float,
                         X: np.ndarray, elements: np.ndarray, u: np.ndarray):
    """Energy (J/m), force (2n,) and tangent (2n, 2n) of one body.

    X, u : (n, 2); law "linear" or "neohookean"; mu, lam in Pa.
    """
    n = X.shape[0]
    m, k = elements.shape
    F, jX, dNdX = kinematics(fd, X[None], elements, u[None])
    F, jX, dNdX = F[0], jX[0], dNdX[0]
    wq = fd.w[None, :] * jX                                     # (m, q)
    dofs = (2 * elements[:, :, None] + np.arange(2)).reshape(m, 2 * k)
    f = np.zeros(2 * n)
    K = np.zeros((2 * n, 2 * n))
    if fd.shear_mode == SHEAR_ON_EDGES:
        energy = _edge_shear(law, mu, lam, X, elements, u, f, K)
    else:
        W, P, A = _law(law, mu, lam, F)
        energy = np.sum(wq * W)
        fe = np.einsum("mq,mqiJ,mqkJ->mki", wq, P, dNdX)
        Ke = np.einsum("mq,mqIJ,mqiJkL,mqKL->mIiKk", wq, dNdX, A, dNdX)
        np.add.at(f, dofs, fe.reshape(m, 2 * k))
        np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Ke.reshape(m, 2 * k, 2 * k))
    J = np.linalg.det(F)
    # "parts": the areas the volumetric groups are sums of -- whole elements,
    # or (VOLUME_PER_VERTEX_WEIGHTED) each element's area weighted by the
    # hat function of each of its vertices, int_e L_c J dA
    weights = (np.ones((fd.w.size, 1)) if fd.volume_mode != VOLUME_PER_VERTEX_WEIGHTED
               else fd.vertex_weights)                           # (q, parts per element)
    npart = weights.shape[1]
    wqc = wq[:, :, None] * weights[None]                        # (m, q, c)
    if law == "neohookean":
        ve = np.einsum("mqc,mq->mc", wqc, J)
        FiT = np.swapaxes(np.linalg.inv(F), -1, -2)
        ge = np.einsum("mqc,mq,mqiJ,mqkJ->mcki", wqc, J, FiT, dNdX)
    else:
        ve = np.einsum("mqc,mq->mc", wqc, 1.0 + np.trace(F - _I2, axis1=-2, axis2=-1))
        ge = np.einsum("mqc,mqki->mcki", wqc, dNdX)
    Ve = wqc.sum(axis=1)
    C = _group_matrix(fd, n, elements)                          # (ng, m * npart)
    vg, Vg = C @ ve.ravel(), C @ Ve.ravel()
    Dg = np.zeros((m, npart, 2 * n))                            # part area gradients
    for c in range(npart):
        np.add.at(Dg[:, c], (np.arange(m)[:, None], dofs), ge[:, c].reshape(m, 2 * k))
    D = C @ Dg.reshape(m * npart, 2 * n)                        # (ng, 2n)
    Ug, dU, d2U = _U(law, lam, vg / Vg)
    energy += np.sum(Vg * Ug)
    f += D.T @ dU
    K += D.T @ ((d2U / Vg)[:, None] * D)
    if law == "neohookean":
        pe = (C.T @ dU).reshape(m, npart)                       # weight of each part's area Hessian
        hess = (fd.area_hessian[None] if npart == 1 else fd.vertex_area_hessians)
        Hfull = np.zeros((2 * n, 2 * n))
        for e in range(m):
            for c in range(npart):
                Hfull[np.ix_(dofs[e], dofs[e])] += pe[e, c] * hess[c]
        K += Hfull
    return energy, f, K
