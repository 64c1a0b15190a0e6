"""Block Gauss-Seidel of a frictionless contact problem, one block per pair
of bodies.

Two soft bodies pressed face to face touch at nodes of each on segments of
the other (the two-pass node-to-segment rule). Those constraints are nearly
redundant: their split of the pair's load barely changes any velocity, so
a contact-by-contact sweep moves along it slowly (docs/speed_accuracy.md,
"Where NLGS's remaining error sits"). Here every pair of solver bodies is
one block: its normal impulses are found together, exactly, as the small
linear complementarity problem

    u_B = b_B + W_BB r_B >= 0,   r_B >= 0,   u_B . r_B = 0

with W_BB = H_B G H_B^T the block's Delassus matrix and b_B the velocity
the rest of the problem leaves (plus the gap rate, see
:mod:`deckrun.solver.nlgs`), by a primal-dual active-set iteration, and the
bodies' contact-space velocities are updated as in the point sweep
(:func:`deckrun.solver.nlgs_kernels.apply_impulse`).

Layout: ``block_off`` (nblocks + 1,) int64 offsets into ``block_contacts``
(the contacts of each block, in detection order); ``wb_off`` (nblocks + 1,)
offsets into the flat ``WB`` holding each block's k x k matrix row-major.
Only normal impulses (frictionless problems); ``r[:, 1]`` stays 0.

Split sweeps: with the stripes of :mod:`deckrun.solver.partition`
(``solver nlgs_parts``), a block whose two bodies lie in one stripe belongs
to that stripe's part, the others (across stripes, or on a force-driven
wall) to the interface (:func:`block_order`). A sweep solves the parts'
blocks at the same time, one thread each, then the interface's: blocks of
two parts share no body, so this is a Gauss-Seidel sweep in another order,
one that depends on the number of parts and not of threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from deckrun.solver.nlgs_kernels import (OPEN, SLIP, _dot, apply_impulse, contact_velocity,
                                         prange_only, stop_test, sum_parts)
from deckrun.solver.partition import split_order

#: active-set iterations of one block solve before it falls back to
#: projected Gauss-Seidel on the block (a cycling set)
SET_ITERATIONS = 30
#: a pivot below this fraction of the block's largest diagonal entry makes
#: the active set's matrix singular (redundant constraints: the two-pass
#: contacts of matching nodes)
PIVOT_FRACTION = 1e-13
#: a singular set is solved again with this fraction of the largest
#: diagonal entry added to its diagonal: of the exact answers (they differ
#: only in the split of a load between redundant constraints) it picks the
#: one of least norm, the velocities off by this fraction of the impulses'
#: (a tie-break, not a compliance of the contact law)
SHIFT_FRACTION = 1e-10


def pair_blocks(sb: np.ndarray):
    """Contacts grouped by the pair of solver bodies they join.

    sb : (nc, MAX_ENTRIES) int64 solver body of each H entry (-1 unused;
        entry 0 is body A's).
    Returns (block_off (nblocks + 1,), block_contacts (nc,)) int64: the
    blocks in the order of their first contact, each block's contacts in
    detection order. A contact with a kinematic wall is a block of its own
    body and the wall.
    """
    nc = sb.shape[0]
    if nc == 0:
        return np.zeros(1, np.int64), np.zeros(0, np.int64)
    a = sb[:, 0]
    other = (sb >= 0) & (sb != a[:, None])
    b = np.where(other.any(axis=1), sb[np.arange(nc), np.argmax(other, axis=1)], -1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = (lo + 1) * (int(sb.max()) + 2) + (hi + 1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first, kind="stable"), kind="stable")   # blocks by first contact
    block = rank[inverse]
    order = np.argsort(block, kind="stable")
    counts = np.bincount(block, minlength=first.size)
    block_off = np.zeros(first.size + 1, np.int64)
    np.cumsum(counts, out=block_off[1:])
    return block_off, order.astype(np.int64)


def block_order(block_off, block_contacts, sb, body_part, nparts, min_contacts=0):
    """The block sweep order and its part boundaries.

    block_off, block_contacts : :func:`pair_blocks`'s; sb (nc, E) as there;
    body_part : (ns,) int64 stripe of each solver body (-1: shared), or None;
    nparts, min_contacts : as :func:`deckrun.solver.partition.split_order`
        (``nlgs_parts``, ``nlgs_split_min``; the count is of contacts).
    Returns (order (nblocks,) int64, seg int64): ``order[seg[p]:seg[p+1]]``
    are the blocks of part p in their :func:`pair_blocks` order, the last
    segment the interface; seg = [0, nblocks] when the problem is not split.
    All contacts of a block join the same bodies, so its first one says
    which part it is in.
    """
    nblocks = block_off.shape[0] - 1
    if body_part is None or nparts < 2 or sb.shape[0] < min_contacts or nblocks == 0:
        return np.arange(nblocks, dtype=np.int64), np.array([0, nblocks], np.int64)
    return split_order(sb[block_contacts[block_off[:-1]]], body_part, nparts)


@njit(parallel=prange_only(), cache=True)
def block_delassus(block_off, block_contacts, sb, ld, cn, nd, g_off, G):
    """(wb_off, WB): every block's normal Delassus matrix W_BB = H_B G H_B^T,
    1/(kg/m), flat row-major (see the module docstring); the blocks in
    parallel (each writes its own slice)."""
    nblocks = block_off.shape[0] - 1
    wb_off = np.zeros(nblocks + 1, np.int64)
    for k in range(nblocks):
        m = block_off[k + 1] - block_off[k]
        wb_off[k + 1] = wb_off[k] + m * m
    WB = np.zeros(wb_off[nblocks])
    ne = sb.shape[1]
    for k in prange(nblocks):
        a0 = block_off[k]
        m = block_off[k + 1] - a0
        base_k = wb_off[k]
        for i in range(m):
            ci = block_contacts[a0 + i]
            for j in range(i, m):
                cj = block_contacts[a0 + j]
                w = 0.0
                for e in range(ne):
                    s = sb[ci, e]
                    if s < 0:
                        continue
                    row = g_off[s] + ld[ci, e] * nd[s]
                    for f in range(ne):
                        if sb[cj, f] == s:
                            w += cn[ci, e] * G[row + ld[cj, f]] * cn[cj, f]
                WB[base_k + i * m + j] = w
                WB[base_k + j * m + i] = w
    return wb_off, WB


@njit(cache=True)
def _solve_active(M, b, act, z, pivot_tol, shift, idx, A, y):
    """z_A = -(M_AA + shift I)^-1 b_A on the active entries (z = 0
    elsewhere), by Gaussian elimination with partial pivoting; False when a
    pivot is below ``pivot_tol`` (a singular set). idx (>= m,) int64,
    A (>= m, >= m), y (>= m,): scratch."""
    m = b.shape[0]
    n = 0
    for i in range(m):
        if act[i]:
            idx[n] = i
            n += 1
    for i in range(m):
        z[i] = 0.0
    if n == 0:
        return True
    for i in range(n):
        y[i] = -b[idx[i]]
        for j in range(n):
            A[i, j] = M[idx[i] * m + idx[j]]
        A[i, i] += shift
    for col in range(n):
        piv = col
        best = abs(A[col, col])
        for i in range(col + 1, n):
            if abs(A[i, col]) > best:
                best = abs(A[i, col])
                piv = i
        if best <= pivot_tol:
            return False
        if piv != col:
            for j in range(n):
                t = A[col, j]
                A[col, j] = A[piv, j]
                A[piv, j] = t
            t = y[col]
            y[col] = y[piv]
            y[piv] = t
        for i in range(col + 1, n):
            f = A[i, col] / A[col, col]
            if f != 0.0:
                for j in range(col, n):
                    A[i, j] -= f * A[col, j]
                y[i] -= f * y[col]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, n):
            s -= A[i, j] * y[j]
        y[i] = s / A[i, i]
    for i in range(n):
        z[idx[i]] = y[i]
    return True


class BlockScratch:
    """Work arrays of :func:`block_lcp` for blocks of up to ``size``
    contacts, one row per part of a split sweep (``parts``: the parts plus
    the interface, 1 unsplit), made once per solve (the sweeps allocate
    nothing): b, z, z0, trial, y (parts, size) floats, act (parts, size)
    bool, idx (parts, size) int64, A (parts, size, size) floats."""

    def __init__(self, size: int, parts: int = 1):
        size = max(int(size), 1)
        parts = max(int(parts), 1)
        self.b = np.empty((parts, size))
        self.z = np.empty((parts, size))
        self.z0 = np.empty((parts, size))
        self.trial = np.empty((parts, size))
        self.act = np.empty((parts, size), np.bool_)
        self.idx = np.empty((parts, size), np.int64)
        self.A = np.empty((parts, size, size))
        self.y = np.empty((parts, size))


@njit(cache=True)
def block_lcp(M, b, z, act, trial, idx, A, y):
    """Solve u = b + M z >= 0, z >= 0, u.z = 0 for a small block (M (m*m,)
    row-major, symmetric positive semi-definite), z in/out (warm start in,
    answer out). Primal-dual active set from the warm start's set; a set
    that cycles (or stays singular) hands over to projected Gauss-Seidel on the
    block (200 passes from the warm start). A singular set (redundant
    constraints) is solved with the tie-break of ``SHIFT_FRACTION``. act
    (bool), trial, idx (int64), A (square), y: scratch of at least m
    entries (:class:`BlockScratch`). Returns the active-set iterations used
    (0 for m = 1)."""
    m = b.shape[0]
    if m == 1:
        z[0] = max(0.0, -b[0] / M[0]) if M[0] > 0.0 else 0.0
        return 0
    dmax = 0.0
    for i in range(m):
        dmax = max(dmax, M[i * m + i])
    pivot_tol = PIVOT_FRACTION * dmax
    for i in range(m):
        if z[i] > 0.0:
            act[i] = True
        else:
            u = b[i]
            for j in range(m):
                u += M[i * m + j] * z[j]
            act[i] = u < 0.0
    for it in range(1, SET_ITERATIONS + 1):
        if not _solve_active(M, b, act, trial, pivot_tol, 0.0, idx, A, y):
            if not _solve_active(M, b, act, trial, pivot_tol, SHIFT_FRACTION * dmax, idx, A, y):
                break
        changed = False
        for i in range(m):
            if act[i]:
                keep = trial[i] > 0.0
            else:
                u = b[i]
                for j in range(m):
                    u += M[i * m + j] * trial[j]
                keep = u < 0.0
            if keep != act[i]:
                act[i] = keep
                changed = True
        if not changed:
            for i in range(m):
                z[i] = max(trial[i], 0.0)
            return it
    # fallback: projected Gauss-Seidel on the block from the warm start
    for i in range(m):
        z[i] = max(z[i], 0.0)
    for _ in range(200):
        for i in range(m):
            if M[i * m + i] <= 0.0:
                continue
            u = b[i]
            for j in range(m):
                u += M[i * m + j] * z[j]
            z[i] = max(0.0, z[i] - u / M[i * m + i])
    return SET_ITERATIONS


@njit(cache=True)
def block_sweep(blocks, block_off, block_contacts, wb_off, WB, sb, ld, cn, ct, ukn, ukt,
                gap_rate, W, nd, dof_off, g_off, G, vc, r, status, sums, bs, zs, z0s, act, trial,
                idx, A, y):
    """One Gauss-Seidel pass over the blocks ``blocks`` (int64, in that
    order; r, status, vc updated in place); sums (4,) as
    :func:`deckrun.solver.nlgs_kernels.nlgs_sweep_kernel`'s (sum and max of
    dr W_nn dr, sum of r W_nn r; no tangential updates); bs ... y: one row
    of the scratch of :class:`BlockScratch`."""
    s_e = 0.0
    m_e = 0.0
    s_w = 0.0
    for q in range(blocks.shape[0]):
        k = blocks[q]
        a0 = block_off[k]
        m = block_off[k + 1] - a0
        M = WB[wb_off[k]:wb_off[k + 1]]
        b = bs[:m]
        z = zs[:m]
        z0 = z0s[:m]
        for i in range(m):
            c = block_contacts[a0 + i]
            un, _ = contact_velocity(c, sb, ld, cn, ct, ukn, ukt, dof_off, vc, False)
            z[i] = r[c, 0]
            b[i] = un + gap_rate[c]
        # b: the velocity without the block's own impulses
        for i in range(m):
            for j in range(m):
                b[i] -= M[i * m + j] * z[j]
        z0[:] = z
        block_lcp(M, b, z, act, trial, idx, A, y)
        for i in range(m):
            c = block_contacts[a0 + i]
            drn = z[i] - z0[i]
            if drn != 0.0:
                apply_impulse(c, drn, 0.0, sb, ld, cn, ct, nd, dof_off, g_off, G, vc, False)
            r[c, 0] = z[i]
            status[c] = SLIP if z[i] > 0.0 else OPEN
            e = W[c, 0] * drn * drn
            s_e += e
            if e > m_e:
                m_e = e
            s_w += W[c, 0] * z[i] * z[i]
    sums[0] = s_e
    sums[1] = m_e
    sums[2] = s_w
    sums[3] = 0.0


@njit(cache=True)
def _solve_gram(A, b, nh, gamma, M):
    """gamma[:nh] = A[:nh, :nh]^-1 b[:nh] by Gaussian elimination with
    partial pivoting on the copy M (>= nh, >= nh + 1; scratch); False when
    a pivot is zero or the answer is not finite."""
    for i in range(nh):
        for j in range(nh):
            M[i, j] = A[i, j]
        M[i, nh] = b[i]
    for col in range(nh):
        piv = col
        best = abs(M[col, col])
        for i in range(col + 1, nh):
            if abs(M[i, col]) > best:
                best = abs(M[i, col])
                piv = i
        if not best > 0.0:
            return False
        if piv != col:
            for j in range(nh + 1):
                t = M[col, j]
                M[col, j] = M[piv, j]
                M[piv, j] = t
        for i in range(col + 1, nh):
            f = M[i, col] / M[col, col]
            if f != 0.0:
                for j in range(col, nh + 1):
                    M[i, j] -= f * M[col, j]
    for i in range(nh - 1, -1, -1):
        s = M[i, nh]
        for j in range(i + 1, nh):
            s -= M[i, j] * gamma[j]
        gamma[i] = s / M[i, i]
        if not np.isfinite(gamma[i]):
            return False
    return True


# The loop holds its own prange over the parts, as the point sweeps'
# loops do (:mod:`deckrun.solver.nlgs_kernels`: a cached function that
# calls a parallel one crashes when loaded from the cache).
@njit(parallel=prange_only(), cache=True)
def block_loop_kernel(order, seg, block_off, block_contacts, wb_off, WB, sb, ld, cn, ct,
                               ukn, ukt, gap_rate, W, nd, dof_off, g_off, G, vc, r, status, norm,
                               tol, max_sweeps, check_every, penetration_rate_tol, memory,
                               bs, zs, z0s, act, trial, idx, A, y, revert=True):
    """Block sweeps (:func:`block_sweep`) until a checked one (every
    ``check_every``-th, and the last) meets ``tol`` on the norm and the
    penetration test, as :func:`deckrun.solver.nlgs_kernels.nlgs_loop_kernel`
    (same stop test and returns, plus the number of mixed iterates last).
    With ``memory`` > 0 each sweep's result is mixed with the last
    ``memory`` ones (Anderson), as
    :func:`deckrun.solver.nlgs_kernels.anderson_loop_kernel` mixes point
    sweeps (frictionless: only the normal impulses r[:, 0], N s); with 0
    the sweeps are plain.

    Why: the block solves leave the coupling between blocks, a smooth
    packing-wide mode whose error falls by a nearly constant factor per
    sweep -- the regime where a few past iterates predict the limit. With x
    (nc,) the normal impulses before a sweep, g(x) after it and the
    residual f = sqrt(W_nn) (g(x) - x) (W_nn (nc,) m/s per N s: |f|^2 is
    in J, the Quad norm's numerator), the next iterate is
    ``g_k - sum_a gamma_a (g_a+1 - g_a)``, gamma minimising
    ``|f_k - sum_a gamma_a (f_a+1 - f_a)|`` (type-II Anderson), then
    projected onto r_n >= 0.

    The contact-space velocities vc (nv,) m/s are affine in the impulses,
    so they are mixed with the same gamma from their own history, and only
    the contacts the projection moved are applied again
    (:func:`deckrun.solver.nlgs_kernels.apply_impulse`). The block order
    (``order``, ``seg``: :func:`block_order`'s; the parts' blocks at the
    same time, then the interface's) is fixed: the map must be the same
    every sweep. Safeguard: a sweep whose
    weighted change grew restarts the memory; with ``revert`` (the
    default), when that sweep started from a mixed iterate, its result is
    dropped and the next sweep starts again from the last plain sweep's
    result (impulses and velocities, kept for the differences anyway).
    Without it -- the point kernel's rule, the bad extrapolation kept --
    a captured N = 100 problem (step 3500, 1932 contacts) took 310 sweeps
    to tol 1e-4 against 80 unmixed (its iterates jumped back to 5-10 %
    error each time the active set moved), 50 with it; along the N = 100
    compaction stretch of docs/speed_accuracy.md: 287 steps, 10 cuts
    without, 243 steps, none with. The stop test is on the plain sweep's
    change, so ``tol`` means what it means without mixing; the returned
    impulses are the last sweep's. bs ... y: the scratch of
    :class:`BlockScratch`; the mixing's own arrays (memory x (nc + nv)
    floats) are made once per call. Returns (sweeps, error at the last
    check, converged, 0, deepest penetration rate m/s, mixed iterates).
    """
    nc = sb.shape[0]
    nv = vc.shape[0]
    sums = np.zeros(4)
    nparts = seg.shape[0] - 2
    part = np.zeros((nparts + 1, 4))
    w = np.empty(nc)
    for c in range(nc):
        w[c] = np.sqrt(W[c, 0])
    dF = np.zeros((memory, nc))             # weighted residual differences
    dG = np.zeros((memory, nc))             # sweep-result differences (N s)
    dV = np.zeros((memory, nv))             # the same in velocities (m/s)
    gram = np.zeros((memory, memory))       # dF[a] . dF[q]
    Ag = np.zeros((memory, memory))         # regularised gram (scratch)
    Mg = np.zeros((memory, memory + 1))     # its elimination (scratch)
    bg = np.zeros(memory)
    gamma = np.zeros(memory)
    f = np.zeros(nc)
    x = np.empty(nc)
    f_prev = np.zeros(nc)
    g_prev = np.zeros(nc)
    v_prev = np.zeros(nv)
    nh = 0
    head = 0
    fnorm_prev = np.inf
    have_prev = False
    sweeps = 0
    err = np.inf
    pen = -np.inf
    n_mixed = 0
    mixed_last = False
    converged = False
    while sweeps < max_sweeps:
        if memory > 0:
            for c in range(nc):
                x[c] = r[c, 0]
        sweeps += 1
        if nparts > 0:
            for p in prange(nparts):
                block_sweep(order[seg[p]:seg[p + 1]], block_off, block_contacts, wb_off, WB, sb,
                            ld, cn, ct, ukn, ukt, gap_rate, W, nd, dof_off, g_off, G, vc, r,
                            status, part[p], bs[p], zs[p], z0s[p], act[p], trial[p], idx[p],
                            A[p], y[p])
        # the interface (unsplit: the whole problem)
        block_sweep(order[seg[nparts]:seg[nparts + 1]], block_off, block_contacts, wb_off, WB,
                    sb, ld, cn, ct, ukn, ukt, gap_rate, W, nd, dof_off, g_off, G, vc, r, status,
                    part[nparts], bs[nparts], zs[nparts], z0s[nparts], act[nparts],
                    trial[nparts], idx[nparts], A[nparts], y[nparts])
        sum_parts(part, sums)
        err, pen, converged = stop_test(
            sb, ld, cn, ct, ukn, ukt, gap_rate, dof_off, vc, nc, sums, sweeps, max_sweeps,
            check_every, norm, tol, penetration_rate_tol, err, pen)
        if converged:
            break
        if sweeps == max_sweeps or memory == 0:
            continue
        fnorm = 0.0
        for c in range(nc):
            f[c] = w[c] * (r[c, 0] - x[c])
            fnorm += f[c] * f[c]
        if have_prev:
            if fnorm > fnorm_prev:
                nh = 0                      # the change grew: restart the memory
                head = 0
                if revert and mixed_last:
                    # and drop the mixed iterate: back to the last plain sweep's result
                    for c in range(nc):
                        r[c, 0] = g_prev[c]
                    vc[:] = v_prev
                    mixed_last = False
                    continue
            else:
                for c in range(nc):
                    dF[head, c] = f[c] - f_prev[c]
                    dG[head, c] = r[c, 0] - g_prev[c]
                for i in range(nv):
                    dV[head, i] = vc[i] - v_prev[i]
                nh = min(nh + 1, memory)
                for a in range(nh):
                    gram[head, a] = _dot(dF[head], dF[a])
                    gram[a, head] = gram[head, a]
                head = (head + 1) % memory
        for c in range(nc):
            g_prev[c] = r[c, 0]
        f_prev[:] = f
        v_prev[:] = vc
        fnorm_prev = fnorm
        have_prev = True
        mixed_last = False
        if nh == 0:
            continue
        # gamma = argmin |f - dF^T gamma|: the normal equations with a
        # Tikhonov term (successive differences turn nearly parallel)
        trace = 0.0
        for a in range(nh):
            bg[a] = _dot(dF[a], f)
            trace += gram[a, a]
            for q in range(nh):
                Ag[a, q] = gram[a, q]
        for a in range(nh):
            Ag[a, a] += 1e-10 * trace / nh + 1e-300
        if not _solve_gram(Ag, bg, nh, gamma, Mg):
            nh = 0
            head = 0
            continue
        n_mixed += 1
        mixed_last = True
        for a in range(nh):
            ga = gamma[a]
            for i in range(nv):
                vc[i] -= ga * dV[a, i]
        for c in range(nc):
            rn = r[c, 0]
            for a in range(nh):
                rn -= gamma[a] * dG[a, c]
            # vc now holds the mixed, unprojected impulses' velocities
            pn = max(rn, 0.0)
            if pn != rn:
                apply_impulse(c, pn - rn, 0.0, sb, ld, cn, ct, nd, dof_off, g_off, G, vc, False)
            r[c, 0] = pn
    return sweeps, err, converged, 0, pen, n_mixed
