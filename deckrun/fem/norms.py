"""Error norms of a finite-element displacement against an exact field."""

from __future__ import annotations

import numpy as np

from .elements import quadrature, shape_functions


def error_norms(element_type: str, X: np.ndarray, elements: np.ndarray, u: np.ndarray,
                u_exact, grad_exact, rule: str = "7"):
    """L2 norm and H1 seminorm of u - u_exact over the mesh.

    X, u : (n, 2) reference coordinates and nodal displacements, m.
    u_exact(P (N, 2)) -> (N, 2);  grad_exact(P) -> (N, 2, 2) with [i, J] = du_i/dX_J.
    Returns (L2 error sqrt(int |e|^2 dA) in m^2, H1-seminorm error
    sqrt(int |grad e|^2 dA) in m) as floats (per unit thickness).
    """
    pts, w = quadrature(rule)
    N, dN = shape_functions(element_type, pts)
    Xe, ue = X[elements], u[elements]
    G = np.einsum("mki,qka->mqia", Xe, dN)
    jX = np.linalg.det(G)
    dNdX = np.einsum("qka,mqaJ->mqkJ", dN, np.linalg.inv(G))
    P = np.einsum("qk,mki->mqi", N, Xe).reshape(-1, 2)
    uh = np.einsum("qk,mki->mqi", N, ue).reshape(-1, 2)
    gh = np.einsum("mki,mqkJ->mqiJ", ue, dNdX).reshape(-1, 2, 2)
    wq = (w * jX).ravel()
    l2 = np.sqrt(np.sum(wq * np.sum((uh - u_exact(P)) ** 2, axis=1)))
    h1 = np.sqrt(np.sum(wq * np.sum((gh - grad_exact(P)) ** 2, axis=(1, 2))))
    return float(l2), float(h1)
