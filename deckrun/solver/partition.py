"""Spatial split of a contact problem, for NLGS sweeps on several cores.

Gauss-Seidel is sequential: each local update reads the velocities the
previous ones wrote. Two contacts that share no body, though, can be
updated in either order or at once. So the solver bodies are cut into
``P`` stripes of equal count along the longer side of the packing
(:func:`body_parts`); a contact whose bodies all lie in stripe p belongs to
part p, and one that spans two stripes (or touches a force-driven wall, a
body every stripe shares) to the interface (:func:`split_order`). A sweep
then updates the P parts at the same time, one thread each, and the
interface after them (:func:`deckrun.solver.nlgs_kernels.partitioned_sweep`).

It is still a Gauss-Seidel sweep, in another order: the parts' contacts
keep their detection order, the interface comes last. The order depends on
P (the deck's ``solver nlgs_parts``), never on the number of threads, so a
run gives the same answer on one core or two. A stripe's interface is one
row of contacts across the packing: at N = 500 3 % of the contacts (186 of
6072 just after jamming, 384 of 12 305 at P/E 0.2).

Problems with fewer than ``solver nlgs_split_min`` contacts are swept in
one piece: there the threads' start-up would cost more than they save, and
the small scenes the tests check keep their order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

def body_parts(centres: np.ndarray, shared: np.ndarray, nparts: int) -> np.ndarray:
    """Stripe of every solver body.

    centres : (ns, 2) m, a point of each solver body (its centroid);
    shared : (ns,) bool, bodies every part touches (force-driven walls);
    nparts : P >= 1.
    Returns (ns,) int64: 0..P-1, -1 for the shared bodies. The stripes are
    cut across the longer extent of the centres, with equal numbers of
    bodies (ties in position go by body index, so the cut is reproducible).
    """
    ns = centres.shape[0]
    part = np.full(ns, -1, np.int64)
    own = np.flatnonzero(~shared)
    if own.size == 0 or nparts <= 1:
        part[own] = 0
        return part
    c = centres[own]
    axis = int(np.argmax(c.max(0) - c.min(0)))
    rank = np.empty(own.size, np.int64)
    rank[np.lexsort((own, c[:, axis]))] = np.arange(own.size)
    part[own] = rank * nparts // own.size
    return part


@njit(cache=True)
def contact_parts(sb, body_part):
    """(nc,) int64: the part all the solver bodies of each contact are in,
    or -1 (bodies in different parts, or a shared one). sb (nc, E) as in
    :mod:`deckrun.solver.nlgs_kernels` (-1: unused entry)."""
    nc = sb.shape[0]
    out = np.empty(nc, np.int64)
    for c in range(nc):
        p = -2
        for e in range(sb.shape[1]):
            s = sb[c, e]
            if s < 0:
                continue
            q = body_part[s]
            if p == -2:
                p = q
            elif q != p:
                p = -1
        out[c] = -1 if p < 0 else p
    return out


def split_order(sb: np.ndarray, body_part: np.ndarray | None, nparts: int, min_contacts: int = 0):
    """The sweep order and its part boundaries.

    Returns (order (nc,) int64, seg int64): ``order[seg[p]:seg[p+1]]`` are
    the contacts of part p in detection order, the last segment the
    interface; seg = [0, nc] (one piece) when ``body_part`` is None, P < 2
    or the problem has fewer than ``min_contacts`` contacts (``solver
    nlgs_split_min``).
    """
    nc = sb.shape[0]
    order = np.arange(nc, dtype=np.int64)
    if body_part is None or nparts < 2 or nc < min_contacts:
        return order, np.array([0, nc], np.int64)
    cp = contact_parts(sb, body_part)
    cp = np.where(cp < 0, nparts, cp)
    order = np.argsort(cp, kind="stable").astype(np.int64)
    seg = np.concatenate([[0], np.cumsum(np.bincount(cp, minlength=nparts + 1))]).astype(np.int64)
    return order, seg
