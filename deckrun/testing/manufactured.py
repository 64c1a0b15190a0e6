"""A divergence-free manufactured solution on the unit square (locking test).

u = curl psi with psi = (x (1 - x) y (1 - y))^2, so u = 0 and grad u = 0 on
the boundary and div u = 0: the linear-elastic body force
b = -div sigma = -mu Laplacian(u) does not depend on lambda, and any
dependence of the error on nu is locking.  Amplitude ``scale`` (m).
"""

from __future__ import annotations

import numpy as np


def _f(t):
    return t * t * (1 - t) ** 2, 2 * t - 6 * t ** 2 + 4 * t ** 3, 2 - 12 * t + 12 * t ** 2, -12 + 24 * t


def displacement(P: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """u (N, 2) at reference points P (N, 2)."""
    fx, dfx, _, _ = _f(P[:, 0])
    fy, dfy, _, _ = _f(P[:, 1])
    return scale * np.column_stack([fx * dfy, -dfx * fy])


def gradient(P: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """grad u (N, 2, 2), [i, J] = du_i / dX_J."""
    fx, dfx, d2fx, _ = _f(P[:, 0])
    fy, dfy, d2fy, _ = _f(P[:, 1])
    g = np.empty((P.shape[0], 2, 2))
    g[:, 0, 0] = dfx * dfy
    g[:, 0, 1] = fx * d2fy
    g[:, 1, 0] = -d2fx * fy
    g[:, 1, 1] = -dfx * dfy
    return scale * g


def body_force(P: np.ndarray, mu: float, scale: float = 1.0) -> np.ndarray:
    """b (N, 2) = -mu Laplacian(u), N/m^3 (independent of lambda since div u = 0)."""
    fx, dfx, d2fx, d3fx = _f(P[:, 0])
    fy, dfy, d2fy, d3fy = _f(P[:, 1])
    lap_x = d2fx * dfy + fx * d3fy
    lap_y = -(d3fx * fy + dfx * d2fy)
    return -mu * scale * np.column_stack([lap_x, lap_y])
