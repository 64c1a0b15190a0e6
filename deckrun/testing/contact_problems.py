"""Dense forms of a small NLGS contact problem, for tests that check the
solver against a direct reference (deckrun.solver.nlgs.solve_reference)."""

from __future__ import annotations

import numpy as np


def dense_operators(prob, blocks):
    """(H, G) of ``prob`` (a :class:`deckrun.solver.nlgs.ContactProblem`):
    H (2 nc, ndof) the contact map, rows [n0, t0, n1, t1, ...]; G (ndof,
    ndof) block diagonal with ``blocks[s]`` (nd[s], nd[s]) the compliance of
    solver body s. Then W = H G H^T and u_free = H vfree + (ukn, ukt)."""
    ndof = int(prob.dof_off[-1])
    H = np.zeros((2 * prob.nc, ndof))
    for c in range(prob.nc):
        for e in range(prob.sb.shape[1]):
            s = prob.sb[c, e]
            if s < 0:
                continue
            H[2 * c, prob.dof_off[s] + prob.ld[c, e]] += prob.cn[c, e]
            H[2 * c + 1, prob.dof_off[s] + prob.ld[c, e]] += prob.ct[c, e]
    G = np.zeros((ndof, ndof))
    for s, block in enumerate(blocks):
        a, b = prob.dof_off[s], prob.dof_off[s + 1]
        G[a:b, a:b] = block
    return H, G


def random_spd(rng, n, cond=10.0):
    """A random symmetric positive definite (n, n) matrix of condition number cond."""
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (q * np.geomspace(1.0, cond, n)) @ q.T


def random_problem(rng, n_bodies=6, nd=6, nc=14, mu=0.4):
    """A random ContactProblem (n_bodies bodies of nd dofs with SPD
    compliances, nc contacts of 3 entries on each of two bodies, gaps in
    [-0.1, 0.3]) and its dense (H, G, u_free): W = H G H^T."""
    from deckrun.solver.nlgs import ContactProblem
    nd_arr = np.full(n_bodies, nd, np.int64)
    dof_off = np.concatenate([[0], np.cumsum(nd_arr)]).astype(np.int64)
    g_off = np.concatenate([[0], np.cumsum(nd_arr ** 2)]).astype(np.int64)
    Gs = [random_spd(rng, nd, 5.0) for _ in range(n_bodies)]
    G = np.concatenate([g.ravel() for g in Gs])
    sb = np.full((nc, 6), -1, np.int64)
    ld = np.zeros((nc, 6), np.int64)
    cn = np.zeros((nc, 6))
    ct = np.zeros((nc, 6))
    for c in range(nc):
        a, b = rng.choice(n_bodies, 2, replace=False)
        sb[c, :3] = a
        sb[c, 3:] = b
        ld[c, :3] = rng.choice(nd, 3, replace=False)
        ld[c, 3:] = rng.choice(nd, 3, replace=False)
        cn[c] = rng.normal(size=6)
        ct[c] = rng.normal(size=6)
    vfree = rng.normal(size=dof_off[-1])
    ukn = rng.normal(size=nc) * 0.1
    ukt = rng.normal(size=nc) * 0.1
    gap = rng.uniform(-0.1, 0.3, nc)
    prob = ContactProblem(sb, ld, cn, ct, ukn, ukt, gap, np.full(nc, mu), nd_arr, dof_off, g_off,
                          G, vfree)
    # dense reference: W = H G H^T, ufree = H vfree + uk
    H, Gd = dense_operators(prob, Gs)
    uf = H @ vfree + np.stack([ukn, ukt], 1).ravel()
    return prob, H, Gd, uf
