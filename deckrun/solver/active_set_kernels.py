"""Numba kernels of the active-set contact solve (:mod:`deckrun.solver.active_set`).

The layout is that of :mod:`deckrun.solver.nlgs_kernels` (solver bodies,
flat compliances ``G``, contact entries ``sb, ld, cn, ct``). The matrix of
one active set is assembled body by body: two closed contacts touching the
same solver body s are coupled by the 2x2 block ``H_cs G_s H_c's^T``; a
pair of contacts sharing both bodies gets both blocks (summed when the COO
triplets are converted).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from deckrun.solver.nlgs_kernels import SLIP, STICK, contact_velocity


@njit(cache=True)
def _first_entry_of_body(sb, c, e):
    """True when entry e of contact c is the first of its solver body."""
    s = sb[c, e]
    if s < 0:
        return False
    for f in range(e):
        if sb[c, f] == s:
            return False
    return True


@njit(cache=True)
def body_contacts(sb, active, nbodies):
    """Contacts of every solver body among the ``active`` ones (nc,) bool:
    (ptr (nbodies + 1,), con (ptr[-1],)), each contact listed once per
    body it touches, in contact order."""
    nc = sb.shape[0]
    count = np.zeros(nbodies + 1, np.int64)
    for c in range(nc):
        if active[c]:
            for e in range(sb.shape[1]):
                if _first_entry_of_body(sb, c, e):
                    count[sb[c, e] + 1] += 1
    ptr = np.cumsum(count)
    fill = ptr[:-1].copy()
    con = np.empty(ptr[-1], np.int64)
    for c in range(nc):
        if active[c]:
            for e in range(sb.shape[1]):
                if _first_entry_of_body(sb, c, e):
                    s = sb[c, e]
                    con[fill[s]] = c
                    fill[s] += 1
    return ptr, con


@njit(cache=True)
def active_set_triplets(sb, ld, cn, ct, nd, g_off, G, status, sign, mu, idx_n, idx_t, ptr, con):
    """COO triplets (rows, cols, vals) of the matrix of one active set.

    status (nc,) int8: 0 open, 1 stick, 2 slip; sign (nc,) the slip signs
    (r_t = sign mu r_n); idx_n (nc,) the unknown (and equation) index of
    the normal impulse of a closed contact, idx_t (nc,) that of the
    tangential impulse of a sticking one (-1 elsewhere). The equations are
    u_n = 0 of closed contacts and u_t = 0 of sticking ones; a sliding
    contact's r_t = sign mu r_n enters its r_n column. ptr, con: the active
    contacts of each body (:func:`body_contacts`). Duplicates are left for
    the conversion to sum.

    For each contact c on body s the columns ``a = G_s H_cs^T`` (nd_s, 2)
    are formed once; a pair's block is then ``H_c's a`` (its <= 4 entries
    on s), not a double loop over both contacts' entries.
    """
    total = 0
    kmax = 0
    mmax = 0
    for s in range(ptr.shape[0] - 1):
        k = ptr[s + 1] - ptr[s]
        total += 4 * k * k
        if k > 0:
            kmax = max(kmax, k)
            mmax = max(mmax, nd[s])
    rows = np.empty(total, np.int64)
    cols = np.empty(total, np.int64)
    vals = np.empty(total)
    ne = sb.shape[1]
    ent = np.zeros((kmax, ne), np.int64)
    nent = np.zeros(kmax, np.int64)
    a_n = np.zeros((kmax, mmax))
    a_t = np.zeros((kmax, mmax))
    at = 0
    for s in range(ptr.shape[0] - 1):
        k = ptr[s + 1] - ptr[s]
        if k == 0:
            continue
        m = nd[s]
        # the entries of each listed contact on s, and G_s H_cs^T (scratch
        # sized for the largest body, allocated once)
        nent[:k] = 0
        a_n[:k, :m] = 0.0
        a_t[:k, :m] = 0.0
        for i in range(k):
            c = con[ptr[s] + i]
            for e in range(ne):
                if sb[c, e] != s:
                    continue
                ent[i, nent[i]] = e
                nent[i] += 1
                base = g_off[s] + ld[c, e] * m
                for j in range(m):
                    g = G[base + j]      # G_s symmetric: row ld = column ld
                    a_n[i, j] += g * cn[c, e]
                    a_t[i, j] += g * ct[c, e]
        for i in range(k):
            ci = con[ptr[s] + i]
            stick_i = status[ci] == STICK
            for j in range(k):
                cj = con[ptr[s] + j]
                bnn = 0.0
                bnt = 0.0
                btn = 0.0
                btt = 0.0
                for q in range(nent[i]):
                    e = ent[i, q]
                    dof = ld[ci, e]
                    bnn += cn[ci, e] * a_n[j, dof]
                    bnt += cn[ci, e] * a_t[j, dof]
                    btn += ct[ci, e] * a_n[j, dof]
                    btt += ct[ci, e] * a_t[j, dof]
                fj = sign[cj] * mu[cj] if status[cj] == SLIP else 0.0
                rows[at] = idx_n[ci]
                cols[at] = idx_n[cj]
                vals[at] = bnn + fj * bnt
                at += 1
                if status[cj] == STICK:
                    rows[at] = idx_n[ci]
                    cols[at] = idx_t[cj]
                    vals[at] = bnt
                    at += 1
                if stick_i:
                    rows[at] = idx_t[ci]
                    cols[at] = idx_n[cj]
                    vals[at] = btn + fj * btt
                    at += 1
                    if status[cj] == STICK:
                        rows[at] = idx_t[ci]
                        cols[at] = idx_t[cj]
                        vals[at] = btt
                        at += 1
    return rows[:at], cols[:at], vals[:at]


@njit(cache=True)
def contact_velocities(sb, ld, cn, ct, ukn, ukt, dof_off, vc, u):
    """u (nc, 2) = (u_n, u_t) of every contact at the contact-space
    velocities vc (kinematic walls' ukn, ukt included)."""
    for c in range(sb.shape[0]):
        u[c, 0], u[c, 1] = contact_velocity(c, sb, ld, cn, ct, ukn, ukt, dof_off, vc, True)
