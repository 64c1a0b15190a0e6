"""Nodal contacts grouped by particle pair: the one definition of a pair force.

Between two deformable particles there are many nodal contacts along their
common interface; the physical "contact" of the force network is the pair.
Every consumer of pair quantities -- the force-chain dump (``normal_force``,
``strong``), Z, P_c, Gamma and the force PDF of :mod:`deckrun.analysis` --
takes them from :func:`pair_forces` here, so they cannot disagree.

Orientation (:func:`orient_contacts`): a pair's ``first`` body is always a
particle, the smaller index of two particles, or the particle of a
particle-wall pair; ``second`` is the other particle or the wall code
``-1 - w``. Two-pass node-to-segment gives contacts of one pair in both
orders (A = i, B = j and A = j, B = i); each contact's ``sign`` is +1 when
its A is ``first`` and -1 otherwise, so ``sign * force`` acts on ``first``
and ``sign * normal`` points from ``second`` into ``first``.

Definitions, per pair p with nodal contacts c (forces on A, normals B -> A,
both turned by the contact's sign):

* ``force`` F = sum_c f^c: the vector sum of the nodal forces, the paper's
  "total contact force between two deformable particles" (N/m);
* ``normal`` n = w / |w| with w = sum_c max(f_n^c, 0) n^c: the mean nodal
  normal weighted by the nodal normal reactions (the plain mean of the
  nodal normals when no node bears load);
* ``f_n`` = F . n and ``f_t`` = F . t with t = (-n_y, n_x): the components
  of F, so f_n n + f_t t = F exactly.

Why the projection and not the sum of the nodal normal components
sum_c f_n^c (each in its own contact frame): the two agree on a straight
interface, but on a curved one (soft disks, a corner pressed into a side)
the nodal normals fan out and sum_c f_n^c counts the parts of the nodal
forces that cancel each other across the interface; it is not a component
of any force acting between the two particles, and f_n n + f_t t != F.
The paper defines the pair force as the vector sum and the force network
(strong/weak, PDF, Gamma) on its normal part; the granular stress
sigma = (1/V) sum_p F_p (x) l_p decomposes into strong and weak parts only
with components of F. For frictionless contacts F is parallel to n, so
``f_t`` is exactly zero (w and F are the same sum when the nodal normal
forces are given; see :func:`pair_forces`).

Units: SI per unit thickness (forces N/m, gaps m). Shapes: ``nc`` nodal
contacts, ``npair`` pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def orient_contacts(body_a, body_b):
    """Pair orientation of each nodal contact.

    Parameters
    ----------
    body_a, body_b : ndarray(shape=[nc], int)
        bodies of each contact; walls are ``-1 - w`` (usually B).

    Returns
    -------
    first : ndarray(shape=[nc], int64)   the pair's particle (smaller index of two)
    second : ndarray(shape=[nc], int64)  the other particle, or the wall code
    sign : ndarray(shape=[nc], float64)  +1 where A is ``first``, -1 where it is ``second``
    """
    a = np.asarray(body_a, dtype=np.int64)
    b = np.asarray(body_b, dtype=np.int64)
    swap = (a < 0) | ((b >= 0) & (b < a))
    first = np.where(swap, b, a)
    second = np.where(swap, a, b)
    return first, second, np.where(swap, -1.0, 1.0)


@dataclass(frozen=True, eq=False)
class PairTable:
    """Unique interacting pairs with the indices of their contacts (CSR).

    Attributes
    ----------
    first : ndarray(shape=[npair], dtype=int64)
        the pair's first body (a particle), see :func:`orient_contacts`.
    second : ndarray(shape=[npair], dtype=int64)
        the other particle, or the wall code ``-1 - wall``.
    offsets : ndarray(shape=[npair + 1], dtype=int64)
        pair ``p``'s contacts are ``contact_index[offsets[p]:offsets[p + 1]]``.
    contact_index : ndarray(shape=[nc], dtype=int64)
        contact indices, grouped by pair (in input order within a pair).
    orientation : ndarray(shape=[nc], dtype=float64)
        per contact (in input order): +1 when its body A is ``first``, else -1.
    pair_of_contact : ndarray(shape=[nc], dtype=int64)
        per contact (in input order): its pair.

    Pairs are sorted by (first, second).
    """

    first: np.ndarray
    second: np.ndarray
    offsets: np.ndarray
    contact_index: np.ndarray
    orientation: np.ndarray
    pair_of_contact: np.ndarray

    @property
    def npair(self) -> int:
        """Number of pairs."""
        return int(self.first.shape[0])

    @property
    def with_wall(self) -> np.ndarray:
        """Mask of the particle-wall pairs, ndarray(shape=[npair], dtype=bool)."""
        return self.second < 0

    def contacts_of(self, p: int) -> np.ndarray:
        """Contact indices of pair ``p``, ndarray(shape=[k], int64)."""
        return self.contact_index[self.offsets[p]:self.offsets[p + 1]]

    def sum(self, values, oriented: bool = False) -> np.ndarray:
        """Per-pair sum of a per-contact quantity.

        values : ndarray(shape=[nc, ...]); with ``oriented=True`` each row is
        multiplied by the contact's orientation first (vectors acting on A,
        or normals B -> A, so that the sum belongs to ``first``). The terms
        of a pair are added in contact order. Returns (npair, ...).
        """
        values = np.asarray(values, dtype=float)
        if oriented:
            values = self.orientation.reshape((-1,) + (1,) * (values.ndim - 1)) * values
        out = np.zeros((self.npair,) + values.shape[1:])
        np.add.at(out, self.pair_of_contact, values)
        return out


def group_pairs(body_a, body_b) -> PairTable:
    """Group nodal contacts by unordered particle pair / particle-wall pair.

    body_a, body_b : ndarray(shape=[nc], int), walls ``-1 - w``.
    Pairs are sorted by (first, second). Cost O(nc log nc).
    """
    first, second, orientation = orient_contacts(body_a, body_b)
    nc = first.shape[0]
    if nc == 0:
        z = np.zeros(0, np.int64)
        return PairTable(z, z.copy(), np.zeros(1, np.int64), z.copy(), np.zeros(0), z.copy())
    order = np.lexsort((second, first))          # stable: input order within a pair
    f, s = first[order], second[order]
    new = np.ones(nc, bool)
    new[1:] = (f[1:] != f[:-1]) | (s[1:] != s[:-1])
    starts = np.flatnonzero(new)
    offsets = np.append(starts, nc).astype(np.int64)
    pair_of_contact = np.empty(nc, np.int64)
    pair_of_contact[order] = np.cumsum(new) - 1
    return PairTable(f[starts].copy(), s[starts].copy(), offsets, order.astype(np.int64),
                     orientation, pair_of_contact)


@dataclass(frozen=True, eq=False)
class PairForces:
    """Forces per interacting pair (particle pair or particle-wall pair).

    Attributes
    ----------
    first : ndarray(shape=[npair], int64)     a particle (smaller index of two)
    second : ndarray(shape=[npair], int64)    the other particle, or wall code -1-w
    force : ndarray(shape=[npair, 2])         F, total force on ``first`` from
                                              ``second``: the sum of the nodal forces (N/m)
    normal : ndarray(shape=[npair, 2])        unit pair normal from ``second`` into
                                              ``first`` (load-weighted mean nodal normal)
    f_n : ndarray(shape=[npair])              F . normal (N/m), > 0 compressive
    f_t : ndarray(shape=[npair])              F . t, t = (-n_y, n_x) (N/m)
    gap : ndarray(shape=[npair])              smallest end-of-step nodal gap (m);
                                              NaN when the gaps were not given
    n_nodes : ndarray(shape=[npair], int64)   nodal contacts of the pair
    n_active : ndarray(shape=[npair], int64)  load-bearing nodal contacts (status > 0)
    status : ndarray(shape=[npair], int8)     0 open (no node bears load), 2 slip
                                              (some node slips), 1 stick otherwise
    """

    first: np.ndarray
    second: np.ndarray
    force: np.ndarray
    normal: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    gap: np.ndarray
    n_nodes: np.ndarray
    n_active: np.ndarray
    status: np.ndarray

    @property
    def is_wall(self) -> np.ndarray:
        """ndarray(shape=[npair], bool): True for particle-wall pairs."""
        return self.second < 0

    def __len__(self) -> int:
        return int(self.first.shape[0])


def pair_forces(body_a, body_b, normal, force, f_n=None, gap_end=None,
                status=None) -> PairForces:
    """Group nodal contacts into pairs and compute each pair's force record.

    Parameters
    ----------
    body_a, body_b : ndarray(shape=[nc], int)
        bodies of each nodal contact, walls ``-1 - w``.
    normal : ndarray(shape=[nc, 2])
        unit normal of each contact, from B to A.
    force : ndarray(shape=[nc, 2])
        force on A (N/m), global frame.
    f_n : ndarray(shape=[nc]) or None
        nodal normal force ``force . normal`` (N/m) when the caller has it
        exactly (the solver's reaction); None: computed from ``force``.
    gap_end : ndarray(shape=[nc]) or None
        end-of-step gap estimate (m); None: ``gap`` is NaN.
    status : ndarray(shape=[nc], int) or None
        0 open, 1 stick, 2 slip; None: 1 where ``force`` is non-zero, else 0.

    Returns
    -------
    PairForces, pairs sorted by (first, second); the definitions are in the
    module docstring. Sums over a pair run in contact order.
    """
    body_a = np.asarray(body_a, dtype=np.int64).reshape(-1)
    normal = np.asarray(normal, dtype=np.float64).reshape(-1, 2)
    force = np.asarray(force, dtype=np.float64).reshape(-1, 2)
    nc = body_a.shape[0]
    if normal.shape[0] != nc or force.shape[0] != nc:
        raise ValueError(f"pair_forces: {nc} contacts but normal {normal.shape} and "
                         f"force {force.shape} (need (nc, 2))")
    table = group_pairs(body_a, body_b)
    npair = table.npair
    inv = table.pair_of_contact
    sign = table.orientation[:, None]
    total = np.zeros((npair, 2))
    np.add.at(total, inv, sign * force)
    if f_n is None:
        f_n = np.einsum("ij,ij->i", force, normal)
    load = np.maximum(np.asarray(f_n, dtype=np.float64).reshape(-1), 0.0)
    oriented_normal = sign * normal
    weighted = np.zeros((npair, 2))
    np.add.at(weighted, inv, oriented_normal * load[:, None])
    plain = np.zeros((npair, 2))
    np.add.at(plain, inv, oriented_normal)
    w_norm = np.hypot(weighted[:, 0], weighted[:, 1])
    w = np.where((w_norm > 0)[:, None], weighted, plain)
    norm = np.hypot(w[:, 0], w[:, 1])
    norm = np.where(norm > 0, norm, 1.0)
    # components of F along w / |w| and its left normal; the cross product
    # is exactly zero when F and w are the same sum (frictionless contacts)
    pair_fn = (total[:, 0] * w[:, 0] + total[:, 1] * w[:, 1]) / norm
    pair_ft = (w[:, 0] * total[:, 1] - w[:, 1] * total[:, 0]) / norm
    unit = w / norm[:, None]

    if gap_end is None:
        gap = np.full(npair, np.nan)
    else:
        gap = np.full(npair, np.inf)
        np.minimum.at(gap, inv, np.asarray(gap_end, dtype=np.float64).reshape(-1))
    if status is None:
        status = (np.abs(force).sum(axis=1) > 0).astype(np.int8)
    status = np.asarray(status).reshape(-1)
    n_nodes = np.bincount(inv, minlength=npair).astype(np.int64)
    n_active = np.bincount(inv[status > 0], minlength=npair).astype(np.int64)
    n_slip = np.bincount(inv[status == 2], minlength=npair)
    pair_status = np.where(n_active == 0, 0, np.where(n_slip > 0, 2, 1)).astype(np.int8)
    return PairForces(table.first, table.second, total, unit, pair_fn, pair_ft, gap,
                      n_nodes, n_active, pair_status)


def pair_forces_of(contacts) -> PairForces:
    """:func:`pair_forces` of a record of nodal contacts.

    ``contacts`` has ``body_a``, ``body_b``, ``normal``, ``force`` and
    optionally ``f_n``, ``gap_end``, ``status`` (the fields of the solver's
    ``ContactForces``).
    """
    return pair_forces(contacts.body_a, contacts.body_b, contacts.normal, contacts.force,
                       f_n=getattr(contacts, "f_n", None),
                       gap_end=getattr(contacts, "gap_end", None),
                       status=getattr(contacts, "status", None))


__all__ = ["PairForces", "PairTable", "group_pairs", "orient_contacts", "pair_forces",
           "pair_forces_of"]
