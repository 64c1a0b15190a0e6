"""Nonlinear Gauss-Seidel over nodal contacts (Signorini + exact Coulomb).

Conventions
-----------
* Reactions are **impulses** over the step, ``r = force * h`` (N s/m per
  unit thickness), acting on body A; B receives ``-r``.  ``r_n >= 0``
  pushes A away from B along ``n`` (B -> A); ``r_t`` is along
  ``t = (-n_y, n_x)``.
* Signorini with gap anticipation (LMGC90's GAP_SGR_CLB).  Contacts are
  detected at ``q_m = q_n + (1 - theta) h v_n`` with gap ``g_m``.  The end
  of step positions are ``q_{n+1} = q_m + theta h v_{n+1}``, so to first
  order the end-of-step gap is ``g_m + theta h u_n`` with ``u_n`` the
  normal relative velocity at ``v_{n+1}``.  The condition solved is

      g_m / (theta h) + u_n >= 0   ⊥   r_n >= 0,

  i.e. ``g_m + theta h u_n >= 0`` with complementarity.  A contact open at
  detection (g_m > 0) carries no impulse unless it would close within the
  step; an initially penetrated one (g_m < 0) is pushed out over the step.
* Coulomb: ``|r_t| <= mu r_n``; stick ``u_t = 0`` inside the cone, slip
  ``r_t = -mu r_n sign(u_t)`` on it.

The problem ``u = u_free + W r`` is never formed: each contact's 2x2 block
``W_cc`` comes from the compliances of its bodies and, after each local
update, ``dv_s = G_s H_s^T dr`` is added to the bodies' contact-space
velocities (see :mod:`deckrun.solver.nlgs_kernels` for the layout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.solver import block_nlgs_kernels as BK
from deckrun.solver import nlgs_kernels as K
from deckrun.solver.partition import split_order

#: convergence norms by the deck's words (LMGC90's Quad, Maxm, QM/16)
NORMS = {"quad": K.NORM_QUAD, "maxm": K.NORM_MAXM, "qm16": K.NORM_QM16}


@dataclass
class ContactProblem:
    """The local problem in contact dof space (see nlgs_kernels for layout).

    sb, ld (nc, MAX_ENTRIES = 8) int64; cn, ct (nc, 8); ukn, ukt (nc,) m/s;
    gap_rate (nc,) m/s = g_m / (theta h); mu (nc,);
    nd, dof_off, g_off (ns,) int64; G flat compliances (1/(kg/m));
    vfree flat contact-space free velocities (m/s);
    theta_h : theta h, s (end-of-step gap = theta_h (u_n + gap_rate)), or
        None when unknown (then no penetration test, see :func:`solve_nlgs`).
    body_part : (ns,) int64 stripe of each solver body, -1 shared
        (:func:`deckrun.solver.partition.body_parts`), or None; nparts: the
        number of stripes. With both, sweeps update the stripes' contacts
        in parallel (:mod:`deckrun.solver.partition`).
    """

    sb: np.ndarray
    ld: np.ndarray
    cn: np.ndarray
    ct: np.ndarray
    ukn: np.ndarray
    ukt: np.ndarray
    gap_rate: np.ndarray
    mu: np.ndarray
    nd: np.ndarray
    dof_off: np.ndarray
    g_off: np.ndarray
    G: np.ndarray
    vfree: np.ndarray
    theta_h: float | None = None
    body_part: np.ndarray | None = None
    nparts: int = 1
    #: contacts below which the problem is swept whole (``solver nlgs_split_min``)
    split_min: int = 0

    @property
    def nc(self):
        return int(self.sb.shape[0])


@dataclass
class NLGSResult:
    """r (nc, 2) N s/m impulses; status (nc,) 0 open / 1 stick / 2 slip;
    vc flat contact-space velocities after the solve (m/s); sweeps; error
    (the chosen norm at the last check); converged; tangential_updates
    (number of local updates that changed a tangential impulse);
    penetration: deepest end-of-step penetration at the last check, m
    (negative: every contact ends open or touching; nan when not checked).
    """

    r: np.ndarray
    status: np.ndarray
    vc: np.ndarray
    sweeps: int
    error: float
    converged: bool
    tangential_updates: int
    penetration: float = float("nan")


def solve_nlgs(prob: ContactProblem, r0=None, tol=1e-4, norm="quad", max_sweeps=1000,
               check_every=10, relax=1.0, scramble=True, rng_state=None, penetration_tol=None,
               anderson=0, vary_order=False, blocks=False):
    """Solve the contact problem by NLGS.

    Parameters
    ----------
    r0 : (nc, 2) warm-start impulses (N s/m) or None.
    tol : convergence tolerance on the chosen norm (see
        :func:`deckrun.solver.nlgs_kernels.convergence_error`).
    norm : "quad" (default), "maxm" or "qm16" (LMGC90's Quad, Maxm, QM/16).
    max_sweeps : cap; hitting it returns ``converged=False`` (the caller
        reports it).
    check_every : sweeps between convergence checks.
    relax : relaxation omega in (0, 2), default 1.
    scramble : reshuffle the contact order before every sweep.
    rng_state : ndarray(shape=[1], dtype=uint64) xorshift state, updated.
    penetration_tol : m or None; with ``prob.theta_h`` set, converged also
        requires that no contact ends the step deeper inside than this
        (checked once the norm is below tol; see
        :func:`deckrun.solver.nlgs_kernels.nlgs_loop_kernel` for why).
    anderson : 0, or the memory m of Anderson mixing over the sweeps
        (:func:`deckrun.solver.nlgs_kernels.anderson_loop_kernel`); the
        sweeps then run in the detection order (``scramble`` is not used).
    blocks : a frictionless problem is swept by blocks, one per pair of
        solver bodies, each solved exactly
        (:mod:`deckrun.solver.block_nlgs_kernels`; ``scramble`` and
        ``relax`` are then not used, ``anderson`` > 0 mixes the block
        sweeps: :func:`~deckrun.solver.block_nlgs_kernels.block_loop_kernel`;
        a split problem (``prob.nparts``) sweeps its parts' blocks at the
        same time: :func:`~deckrun.solver.block_nlgs_kernels.block_order`);
        a problem with friction is swept contact by contact whatever this says.
    """
    nc = prob.nc
    frictionless = bool(np.all(prob.mu == 0.0))
    vc = prob.vfree.copy()
    r = np.zeros((nc, 2)) if r0 is None else np.array(r0, float).reshape(nc, 2)
    if frictionless:
        r[:, 1] = 0.0
    status = np.zeros(nc, np.int8)
    if nc == 0:
        return NLGSResult(r, status, vc, 0, 0.0, True, 0)
    if norm not in NORMS:
        raise ValueError(f"convergence norm {norm!r} must be one of {', '.join(NORMS)}")
    W = np.empty((nc, 3))
    K.local_delassus(prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.g_off, prob.G, W)
    if np.any(~(W[:, 0] > 0.0)):
        c = int(np.flatnonzero(~(W[:, 0] > 0.0))[0])
        from deckrun.errors import NumericalFailure
        raise NumericalFailure(f"contact {c} has a non-positive normal compliance W_nn = {W[c, 0]:g}; "
                               "a body without mass or stiffness is in contact")
    if np.any(r != 0.0):
        K.apply_all_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.dof_off,
                           prob.g_off, prob.G, vc, not frictionless)
    rate_tol = np.inf
    if penetration_tol is not None and prob.theta_h:
        rate_tol = float(penetration_tol) / float(prob.theta_h)
    if blocks and frictionless:
        block_off, block_contacts = BK.pair_blocks(prob.sb)
        wb_off, WB = BK.block_delassus(block_off, block_contacts, prob.sb, prob.ld, prob.cn,
                                       prob.nd, prob.g_off, prob.G)
        border, bseg = BK.block_order(block_off, block_contacts, prob.sb, prob.body_part,
                                      prob.nparts, prob.split_min)
        ws = BK.BlockScratch(int(np.diff(block_off).max()), parts=bseg.size - 1)
        sweeps, err, converged, n_t, pen_rate, _ = BK.block_loop_kernel(
            border, bseg, block_off, block_contacts, wb_off, WB, prob.sb, prob.ld, prob.cn,
            prob.ct, prob.ukn, prob.ukt, prob.gap_rate, W, prob.nd, prob.dof_off, prob.g_off,
            prob.G, vc, r, status, NORMS[norm], float(tol), int(max_sweeps), int(check_every),
            rate_tol, int(anderson), ws.b, ws.z, ws.z0, ws.act, ws.trial, ws.idx, ws.A, ws.y)
        pen = float(pen_rate) * float(prob.theta_h) if prob.theta_h and np.isfinite(pen_rate) \
            else float("nan")
        return NLGSResult(r, status, vc, sweeps, float(err), converged, n_t, pen)
    order, seg = split_order(prob.sb, prob.body_part, prob.nparts, prob.split_min)
    state = np.array([0x9E3779B97F4A7C15], np.uint64) if rng_state is None else rng_state
    if anderson and scramble and vary_order:
        for a, b in zip(seg[:-1], seg[1:]):
            shift = np.empty(b - a, np.int64)
            K.vary_order(shift, state)
            order[a:b] = order[a:b][shift]
    if anderson:
        # the detection order (or a shift of it; within each part when the
        # problem is split), fixed: Anderson needs the
        # same map every sweep, and consecutive contacts then share bodies, whose
        # compliance rows stay in cache (at N = 500 a sweep in a random
        # order costs twice one in detection order: docs/speed_accuracy.md)
        sweeps, err, converged, n_t, pen_rate, _ = K.anderson_loop_kernel(
            order, seg, prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt, prob.gap_rate, W,
            prob.mu, float(relax), prob.nd, prob.dof_off, prob.g_off, prob.G, vc, r, status,
            frictionless, NORMS[norm], float(tol), int(max_sweeps), int(check_every), rate_tol,
            int(anderson))
    else:
        sweeps, err, converged, n_t, pen_rate = K.nlgs_loop_kernel(
            order, seg, prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt, prob.gap_rate, W,
            prob.mu, float(relax), prob.nd, prob.dof_off, prob.g_off, prob.G, vc, r, status,
            frictionless, NORMS[norm], float(tol), int(max_sweeps), int(check_every),
            bool(scramble), state, rate_tol)
    pen = float(pen_rate) * float(prob.theta_h) if prob.theta_h and np.isfinite(pen_rate) \
        else float("nan")
    return NLGSResult(r, status, vc, sweeps, float(err), converged, n_t, pen)


def solve_reference(Wfull, ufree, gap_rate, mu, tol=1e-12, max_sweeps=100000):
    """Pure-numpy projected Gauss-Seidel on an explicitly formed
    ``u = ufree + W r`` (Wfull (2nc, 2nc), rows [n0, t0, n1, t1, ...]) with
    the same local solve; for tests on small problems. Returns r (nc, 2)."""
    nc = ufree.shape[0] // 2
    r = np.zeros(2 * nc)
    for _ in range(max_sweeps):
        r_old = r.copy()
        for c in range(nc):
            i = 2 * c
            u = ufree + Wfull @ r
            wnn, wnt, wtt = Wfull[i, i], Wfull[i, i + 1], Wfull[i + 1, i + 1]
            ufn = u[i] - wnn * r[i] - wnt * r[i + 1] + gap_rate[c]
            uft = u[i + 1] - wnt * r[i] - wtt * r[i + 1]
            rn, rt, _ = K.local_solve(ufn, uft, wnn, wnt, wtt, mu[c])
            r[i], r[i + 1] = rn, rt
        if np.max(np.abs(r - r_old)) <= tol * max(np.max(np.abs(r)), 1e-300):
            break
    return r.reshape(nc, 2)
