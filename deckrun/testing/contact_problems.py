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
