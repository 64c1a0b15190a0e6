"""A semismooth Newton (primal-dual active-set) solve of the contact problem.

The problem is the one :func:`deckrun.solver.nlgs.solve_nlgs` solves,
``u = q + W r`` with Signorini on ``u_n + g_m / (theta h)`` and the exact
2D Coulomb law, written as the Alart-Curnier equations

    r_n = max(0, r_n - rho_n (u_n + g))
    r_t = proj_[-mu r_n, mu r_n] (r_t - rho_t u_t)

(rho_n = 1 / W_nn, rho_t = 1 / W_tt of each contact). In 2D they are
piecewise linear in r, so a generalised Newton step is the solution of the
linear problem of one *active set*: open contacts ``r = 0``, sticking ones
``u = 0``, sliding ones ``u_n = 0, r_t = s mu r_n`` (s the slip sign). The
iteration picks the set from the current (r, u), solves the linear problem
with a sparse LU of the rows of W it needs, and stops when the new solution
selects the set it was solved on: then every contact law holds exactly (to
the round-off of the solve), whatever the size or friction of the packing.
A Gauss-Seidel sweep propagates a load one contact per update, so its sweep
count grows with the packing's diameter and with the stiffness contrast of
W (quasi-static steps: the bodies' rigid-mode compliance is ~1e5 times
their deformation compliance); the direct solve does not.

W = H G H^T (G the block-diagonal compliances of the solver bodies, H the
contact map of :mod:`deckrun.solver.nlgs_kernels`) is never formed whole:
each set's rows are assembled body by body
(:func:`deckrun.solver.active_set_kernels.active_set_triplets`). What it
costs and how its answers compare with NLGS's: docs/speed_accuracy.md
("The contact solve").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from deckrun.solver import active_set_kernels as AK
from deckrun.solver import nlgs_kernels as K
from deckrun.solver.nlgs import ContactProblem


@dataclass
class ActiveSetOutcome:
    """r (nc, 2) N s/m; status (nc,) 0 open / 1 stick / 2 slip; vc flat
    contact-space velocities at r (m/s); iterations
    (linear solves); converged (the last solve's answer selects the set it
    was solved on); residual: the Alart-Curnier residual relative to the
    impulses, in the compliance norm of :func:`natural_residual`."""

    r: np.ndarray
    status: np.ndarray
    vc: np.ndarray
    iterations: int
    converged: bool
    residual: float


def natural_residual(r, u, wd, mu):
    """sqrt(sum_c dr.Wd.dr / sum_c r.Wd.r) with dr = r - AC(r, u) the
    Alart-Curnier map's change of the impulses (0 at a solution): the
    quadratic norm of NLGS (``norm quad``) applied to one fixed-point step
    of the exact law. r, u (nc, 2); wd (nc, 2) = (W_nn, W_tt)."""
    rn_new = np.maximum(0.0, r[:, 0] - u[:, 0] / wd[:, 0])
    lim = mu * rn_new
    rt_new = np.clip(r[:, 1] - u[:, 1] / wd[:, 1], -lim, lim)
    dr = np.stack([r[:, 0] - rn_new, r[:, 1] - rt_new], 1)
    num = float(np.sum(dr * dr * wd))
    den = float(np.sum(r * r * wd))
    if den <= 0.0:
        return 0.0 if num <= 0.0 else float("inf")
    return float(np.sqrt(num / den))


def choose_set(r, u, wd, mu):
    """The active set the Alart-Curnier map selects at (r, u): status
    (nc,) int8 (0 open, 1 stick, 2 slip) and the slip signs (nc,) (+-1:
    r_t = sign mu r_n). u (nc, 2) includes the gap anticipation."""
    sig_n = r[:, 0] - u[:, 0] / wd[:, 0]
    sig_t = r[:, 1] - u[:, 1] / wd[:, 1]
    status = np.zeros(r.shape[0], np.int8)
    closed = sig_n > 0.0
    stick = closed & (np.abs(sig_t) <= mu * sig_n) & (mu > 0.0)
    status[closed] = K.SLIP
    status[stick] = K.STICK
    sign = np.where(sig_t >= 0.0, 1.0, -1.0)
    return status, sign


def solve_set(prob: ContactProblem, q, status, sign, mu, symmetric):
    """r (nc, 2) of the linear problem of one active set: open ``r = 0``;
    stick ``u = 0``; slip ``u_n = 0``, ``r_t = sign mu r_n``. q (nc, 2) the
    contact velocities at r = 0 (gap anticipation included). ``symmetric``:
    no contact sticks or slips with friction (the matrix is W_nn of the
    closed contacts, symmetric positive definite). Raises RuntimeError when
    the matrix is singular."""
    nc = status.shape[0]
    closed = np.flatnonzero(status > 0)
    stick = np.flatnonzero(status == K.STICK)
    slip = status == K.SLIP
    m_n, m_t = closed.size, stick.size
    r = np.zeros((nc, 2))
    if m_n == 0:
        return r
    idx_n = np.full(nc, -1, np.int64)
    idx_n[closed] = np.arange(m_n)
    idx_t = np.full(nc, -1, np.int64)
    idx_t[stick] = m_n + np.arange(m_t)
    nbodies = int(prob.nd.shape[0])
    ptr, con = AK.body_contacts(prob.sb, status > 0, nbodies)
    rows, cols, vals = AK.active_set_triplets(prob.sb, prob.ld, prob.cn, prob.ct, prob.nd,
                                              prob.g_off, prob.G, status, sign, mu, idx_n,
                                              idx_t, ptr, con)
    m = m_n + m_t
    J = sp.csc_matrix((vals, (rows, cols)), shape=(m, m))
    b = -np.concatenate([q[closed, 0], q[stick, 1]])
    if symmetric:
        lu = spla.splu(J, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    else:
        lu = spla.splu(J, permc_spec="COLAMD")
    x = lu.solve(b)
    r[closed, 0] = x[:m_n]
    r[stick, 1] = x[m_n:]
    r[slip, 1] = sign[slip] * mu[slip] * r[slip, 0]
    return r


def velocities(prob: ContactProblem, r, use_t):
    """(vc, u): contact-space velocities vfree + G H^T r (flat) and the
    contact velocities u (nc, 2), gap anticipation added to u_n."""
    vc = prob.vfree.copy()
    if r.shape[0]:
        K.apply_all_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.dof_off,
                           prob.g_off, prob.G, vc, use_t)
    u = np.empty((prob.nc, 2))
    AK.contact_velocities(prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt, prob.dof_off,
                          vc, u)
    u[:, 0] += prob.gap_rate
    if not use_t:
        u[:, 1] = 0.0
    return vc, u


def solve_active_set(prob: ContactProblem, r0=None, max_iterations=30) -> ActiveSetOutcome:
    """Semismooth Newton on the Alart-Curnier equations from ``r0`` (nc, 2)
    N s/m (None: zero); see the module docstring. Stops when a solve's
    answer selects the set it was solved on (``converged``) or after
    ``max_iterations`` solves, returning the last answer; a singular
    matrix ends it unconverged."""
    nc = prob.nc
    mu = prob.mu.astype(float)
    frictionless = bool(np.all(mu == 0.0))
    w3 = np.empty((nc, 3))
    K.local_delassus(prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.g_off, prob.G, w3)
    wd = np.stack([w3[:, 0], w3[:, 2] if not frictionless else np.ones(nc)], 1)
    r = np.zeros((nc, 2)) if r0 is None else np.array(r0, float).reshape(nc, 2)
    if frictionless:
        r[:, 1] = 0.0
    _, q = velocities(prob, np.zeros((0, 2)), not frictionless)
    prev = None
    it = 0
    converged = False
    while True:
        vc, u = velocities(prob, r, not frictionless)
        status, sign = choose_set(r, u, wd, mu)
        key = (status.tobytes(), sign[status == K.SLIP].tobytes())
        if key == prev:
            converged = True
            break
        if it == max_iterations:
            break
        prev = key
        symmetric = frictionless or not np.any(status[mu > 0.0] > 0)
        try:
            r = solve_set(prob, q, status, sign, mu, symmetric)
        except RuntimeError:
            break
        it += 1
    res = natural_residual(r, u, wd, mu)
    return ActiveSetOutcome(r, status, vc, it, converged, res)
