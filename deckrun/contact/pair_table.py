"""Nodal contacts grouped by particle pair (and particle-wall pair).

The force between two particles is the sum of their nodal contact forces
(as in the paper). Two-pass node-to-segment gives contacts in both orders
(A = i, B = j and A = j, B = i), so each contact carries an ``orientation``
that says whether its A is the pair's ``first`` body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.contact.contact_set import ContactSet


@dataclass(frozen=True)
class PairTable:
    """Unique interacting pairs with the indices of their contacts (CSR).

    Attributes
    ----------
    first : ndarray(shape=[npair], dtype=int64)
        the pair's first body: the smaller index of two particles, or the
        particle of a particle-wall pair.
    second : ndarray(shape=[npair], dtype=int64)
        the larger particle index, or the wall code ``-1 - wall``.
    offsets : ndarray(shape=[npair + 1], dtype=int64)
        pair ``p``'s contacts are ``contact_index[offsets[p]:offsets[p + 1]]``.
    contact_index : ndarray(shape=[nc], dtype=int64)
        indices into the ContactSet.
    orientation : ndarray(shape=[nc], dtype=float64)
        per contact (in ContactSet order): +1 when its body A is ``first``,
        -1 when it is ``second``.
    pair_of_contact : ndarray(shape=[nc], dtype=int64)
        per contact (in ContactSet order): its pair.
    """

    first: np.ndarray
    second: np.ndarray
    offsets: np.ndarray
    contact_index: np.ndarray
    orientation: np.ndarray
    pair_of_contact: np.ndarray

    @property
    def npair(self) -> int:
        return int(self.first.shape[0])

    @property
    def with_wall(self) -> np.ndarray:
        """Mask of the particle-wall pairs, ndarray(shape=[npair], dtype=bool)."""
        return self.second < 0

    def contacts_of(self, p: int) -> np.ndarray:
        """Contact indices of pair ``p``."""
        return self.contact_index[self.offsets[p]:self.offsets[p + 1]]

    def sum(self, values: np.ndarray, oriented: bool = False) -> np.ndarray:
        """Per-pair sum of a per-contact quantity.

        values : ndarray(shape=[nc, ...]); with ``oriented=True`` each row is
        multiplied by the contact's orientation first (for vectors acting on
        A, so that the sum acts on ``first``). Returns (npair, ...).
        """
        values = np.asarray(values, dtype=float)
        if oriented:
            values = values * self.orientation.reshape((-1,) + (1,) * (values.ndim - 1))
        out = np.zeros((self.npair,) + values.shape[1:])
        np.add.at(out, self.pair_of_contact, values)
        return out


def pair_table(contacts: ContactSet) -> PairTable:
    """Group the contacts by unordered particle pair / particle-wall pair.

    Pairs are sorted by (first, second). Cost O(nc log nc).
    """
    a, b = contacts.body_a, contacts.body_b
    wall = b < 0
    first = np.where(wall, a, np.minimum(a, b))
    second = np.where(wall, b, np.maximum(a, b))
    orientation = np.where(a == first, 1.0, -1.0)
    if contacts.nc == 0:
        z = np.zeros(0, np.int64)
        return PairTable(z, z.copy(), np.zeros(1, np.int64), z.copy(), np.zeros(0), z.copy())
    order = np.lexsort((second, first))
    f, s = first[order], second[order]
    new = np.ones(order.shape[0], bool)
    new[1:] = (f[1:] != f[:-1]) | (s[1:] != s[:-1])
    starts = np.flatnonzero(new)
    offsets = np.append(starts, order.shape[0]).astype(np.int64)
    pair_sorted = np.cumsum(new) - 1
    pair_of_contact = np.empty(order.shape[0], np.int64)
    pair_of_contact[order] = pair_sorted
    return PairTable(f[starts].astype(np.int64), s[starts].astype(np.int64), offsets,
                     order.astype(np.int64), orientation, pair_of_contact)


def pair_forces(table: PairTable, contacts: ContactSet, r_n: np.ndarray, r_t: np.ndarray) -> np.ndarray:
    """Total force on each pair's ``first`` body from its ``second`` (N, or N/m in 2D).

    r_n, r_t : ndarray(shape=[nc]) nodal reactions on A along n and t.
    Returns ndarray(shape=[npair, 2]) in the global frame.
    """
    f = r_n[:, None] * contacts.normal + r_t[:, None] * contacts.tangent
    return table.sum(f, oriented=True)
