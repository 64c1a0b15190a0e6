"""Pure-numpy reference implementation of the element kernels.

Written independently of ``assembly_kernels.py`` (vectorised over elements,
full fourth-order tangent tensor, volumetric term through an explicit
group-gradient matrix) so the tests can compare the two.  Slow; for
tests and post-processing only.
"""

from __future__ import annotations

import numpy as np

from .elements import VOLUME_PER_NODE, FormulationData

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
    """C (ng, m): group area = C @ element areas (elements or nodes)."""
    m, k = elements.shape
    if fd.volume_mode == VOLUME_PER_NODE:
        C = np.zeros((n, m))
        for e in range(m):
            C[elements[e], e] += 1.0 / k
        return C
    return np.eye(m)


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
    W, P, A = _law(law, mu, lam, F)
    energy = np.sum(wq * W)
    fe = np.einsum("mq,mqiJ,mqkJ->mki", wq, P, dNdX)
    Ke = np.einsum("mq,mqIJ,mqiJkL,mqKL->mIiKk", wq, dNdX, A, dNdX)
    J = np.linalg.det(F)
    if law == "neohookean":
        ve = np.sum(wq * J, axis=1)
        FiT = np.swapaxes(np.linalg.inv(F), -1, -2)
        ge = np.einsum("mq,mqiJ,mqkJ->mki", wq * J, FiT, dNdX)
    else:
        ve = np.sum(wq * (1.0 + np.trace(F - _I2, axis1=-2, axis2=-1)), axis=1)
        ge = np.einsum("mq,mqki->mki", wq, dNdX)
    Ve = np.sum(wq, axis=1)
    dofs = (2 * elements[:, :, None] + np.arange(2)).reshape(m, 2 * k)
    f = np.zeros(2 * n)
    K = np.zeros((2 * n, 2 * n))
    np.add.at(f, dofs, fe.reshape(m, 2 * k))
    np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Ke.reshape(m, 2 * k, 2 * k))
    C = _group_matrix(fd, n, elements)
    vg, Vg = C @ ve, C @ Ve
    Dg = np.zeros((m, 2 * n))                                   # element area gradients
    np.add.at(Dg, (np.arange(m)[:, None], dofs), ge.reshape(m, 2 * k))
    D = C @ Dg                                                  # (ng, 2n)
    Ug, dU, d2U = _U(law, lam, vg / Vg)
    energy += np.sum(Vg * Ug)
    f += D.T @ dU
    K += D.T @ ((d2U / Vg)[:, None] * D)
    if law == "neohookean":
        pe = C.T @ dU                                           # weight of each element's area Hessian
        Hfull = np.zeros((2 * n, 2 * n))
        for e in range(m):
            Hfull[np.ix_(dofs[e], dofs[e])] += pe[e] * fd.area_hessian
        K += Hfull
    return energy, f, K
