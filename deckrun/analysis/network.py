"""The contact network: nodal contacts grouped into pairs, rattlers, Z, P_c.

Between two deformable particles there are many nodal contacts along their
common interface; the paper's "contact" is the *pair*, whose force is the
vector sum of its nodal forces. Every network statistic (Z, P_c, Gamma,
force PDF, local strain) is computed on pairs, never on nodal contacts.
Pairs and their forces are :class:`deckrun.contact.pairs.PairForces`, the
same records as the force-chain dump's: ``first`` is always a particle
(``first < second`` for a particle pair, ``second = -1 - w < 0`` for a
particle-wall pair), ``force`` acts on ``first``, ``normal`` points from
``second`` into ``first``, so ``f_n > 0`` is compressive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.analysis.snapshot import Snapshot
from deckrun.contact.pairs import PairForces, orient_contacts, pair_forces

#: Default relative threshold: a pair bears force when
#: f_n > REL_FORCE_TOL * mean(f_n over pairs with f_n > 0). It only guards
#: against round-off (nodal forces of an open pair summing to 1e-20); the
#: solver's projection gives exact zeros for open contacts.
REL_FORCE_TOL = 1e-10


def oriented_contacts(snapshot: Snapshot):
    """Nodal contacts re-oriented as their pairs (:func:`deckrun.contact.pairs.orient_contacts`):
    body i is a particle, i < j for two particles.

    Returns
    -------
    i, j : ndarray(shape=[nc], int)
    force : ndarray(shape=[nc, 2])   force on i (N/m)
    normal : ndarray(shape=[nc, 2])  unit normal from j into i
    """
    i, j, sign = orient_contacts(snapshot.contact_body_a, snapshot.contact_body_b)
    sign = sign[:, None]
    return i, j, sign * snapshot.contact_force, sign * snapshot.contact_normal


def contact_pairs(snapshot: Snapshot) -> PairForces:
    """Group the nodal contacts of a snapshot by body pair.

    :func:`deckrun.contact.pairs.pair_forces` of the snapshot's contacts:
    F = sum_c f^c, the pair normal n the nodal normals weighted by their
    normal reactions, f_n = F . n, f_t = F . t. Open nodal contacts are
    included (they add zero force); ``gap`` is NaN (a snapshot has no gaps).
    """
    return pair_forces(snapshot.contact_body_a, snapshot.contact_body_b,
                       snapshot.contact_normal, snapshot.contact_force,
                       status=snapshot.contact_status)


def force_bearing(pairs: PairForces, rel_tol: float = REL_FORCE_TOL) -> np.ndarray:
    """ndarray(shape=[np], bool): pairs with a non-zero compressive normal force.

    f_n > rel_tol * mean(f_n over pairs with f_n > 0); see ``REL_FORCE_TOL``.
    """
    positive = pairs.f_n[pairs.f_n > 0]
    if positive.size == 0:
        return np.zeros(len(pairs), dtype=bool)
    return pairs.f_n > rel_tol * positive.mean()


@dataclass(frozen=True, eq=False)
class ForceNetwork:
    """Force-bearing pairs after iterative removal of rattlers.

    Attributes
    ----------
    pairs : PairForces                 all pairs of the snapshot
    bearing : ndarray(shape=[np], bool)   pair has non-zero normal force
    active : ndarray(shape=[np], bool)    bearing and both ends non-rattlers
    rattler : ndarray(shape=[N], bool)    particle removed as a rattler
    n_contacts : ndarray(shape=[N], int)  force-bearing contacts of each particle
                                          to non-rattlers and walls (0 for rattlers)
    """

    pairs: PairForces
    bearing: np.ndarray
    active: np.ndarray
    rattler: np.ndarray
    n_contacts: np.ndarray

    @property
    def n_nonrattlers(self) -> int:
        """N_p, the number of non-rattler particles."""
        return int((~self.rattler).sum())

    @property
    def n_particle_pairs(self) -> int:
        """N_pp, force-bearing particle pairs between non-rattlers."""
        return int((self.active & ~self.pairs.is_wall).sum())

    @property
    def n_wall_pairs(self) -> int:
        """N_pw, force-bearing particle-wall pairs of non-rattlers."""
        return int((self.active & self.pairs.is_wall).sum())


def force_network(snapshot: Snapshot, min_contacts: int = 2,
                  rel_tol: float = REL_FORCE_TOL,
                  pairs: PairForces | None = None) -> ForceNetwork:
    """Force-bearing contact network with rattlers removed iteratively.

    A particle is a rattler when it has fewer than ``min_contacts``
    force-bearing contacts (particle or wall pairs, each counted once). It
    is removed, its neighbours lose that contact, and the test is repeated
    until no particle falls below the threshold (walls are never removed).
    """
    if pairs is None:
        pairs = contact_pairs(snapshot)
    n = snapshot.n_particles
    bearing = force_bearing(pairs, rel_tol)
    i, j = pairs.first, pairs.second
    is_pp = j >= 0
    rattler = np.zeros(n, dtype=bool)
    while True:
        alive = bearing & ~rattler[i] & np.where(is_pp, ~rattler[np.maximum(j, 0)], True)
        count = np.bincount(i[alive], minlength=n)
        count += np.bincount(j[alive & is_pp], minlength=n)
        new = ~rattler & (count < min_contacts)
        if not new.any():
            break
        rattler |= new
    return ForceNetwork(pairs, bearing, alive, rattler, np.where(rattler, 0, count))


def coordination(network: ForceNetwork) -> dict:
    """Coordination numbers over non-rattlers (REFERENCE.md §A).

    Z = (2 N_pp + N_pw) / N_p, the mean number of contacts of a particle (a
    wall contact counts for its particle), Z_pp = 2 N_pp / N_p (particle
    pairs only) and Z_Nc = 2 N_c / N_p with N_c = N_pp + N_pw (the paper's
    formula Z = 2 N_c / N_p with every contact in N_c: a wall contact
    counts twice; the number of contact constraints per particle, twice
    the contacts per degree of freedom of frictionless disks, so 4 at
    their isostatic jamming). N_pp are the force-bearing particle pairs,
    N_pw the force-bearing particle-wall pairs (each counted once, not per
    node) and N_p the non-rattlers. Without walls the three agree. NaN when
    every particle is a rattler.

    Returns
    -------
    dict with Z, Z_pp, Z_Nc (dimensionless), N_p, N_pp, N_pw, n_rattlers (int)
    """
    n_p, n_pp, n_pw = network.n_nonrattlers, network.n_particle_pairs, network.n_wall_pairs
    nan = float("nan")
    z = (2 * n_pp + n_pw) / n_p if n_p else nan
    z_pp = 2 * n_pp / n_p if n_p else nan
    z_nc = 2 * (n_pp + n_pw) / n_p if n_p else nan
    return {"Z": z, "Z_pp": z_pp, "N_p": n_p, "N_pp": n_pp, "N_pw": n_pw,
            "n_rattlers": int(network.rattler.sum()), "Z_Nc": z_nc}


def bearing_particle_pairs(network: ForceNetwork) -> np.ndarray:
    """ndarray(shape=[k, 2], int): the force-bearing particle-particle pairs
    (i, j), i < j, rattlers' included (the pairs the local strain averages over)."""
    pairs = network.pairs
    select = network.bearing & ~pairs.is_wall
    return np.column_stack([pairs.first[select], pairs.second[select]]).astype(np.int64)


def touching_wall(network: ForceNetwork) -> np.ndarray:
    """ndarray(shape=[N], bool): particles with a force-bearing contact with a wall.

    The complement, among the non-rattlers, is the interior of the packing
    that :func:`connectivity` reports on with ``interior=True``.
    """
    pairs = network.pairs
    wall = network.bearing & pairs.is_wall
    touching = np.zeros(network.rattler.shape[0], dtype=bool)
    touching[pairs.first[wall]] = True
    return touching


def connectivity(network: ForceNetwork, c_max: int | None = None, interior: bool = False):
    """Connectivity P_c: fraction of non-rattlers with exactly c contacts.

    Contacts count particle and wall pairs, as in Z, so sum_c c P_c = Z and
    sum_c P_c = 1. With ``interior`` the fractions run over the interior
    non-rattlers only, those with no force-bearing wall contact
    (:func:`touching_wall`); their contacts are all particle pairs, so
    there sum_c c P_c is the interior particles' mean number of contacts.

    Returns
    -------
    c : ndarray(shape=[k], int)      0..c_max (c_max default: the largest c found
                                     among all non-rattlers, interior or not)
    count : ndarray(shape=[k], int)  particles (of the set) with c contacts
    P_c : ndarray(shape=[k])         count / their number (NaN when the set is empty)
    """
    alive = ~network.rattler
    top = int(network.n_contacts[alive].max()) if alive.any() else 0
    if c_max is not None:
        top = max(top, int(c_max))
    if interior:
        alive = alive & ~touching_wall(network)
    counts = network.n_contacts[alive]
    hist = np.bincount(counts, minlength=top + 1)
    n_p = counts.size
    p_c = hist / n_p if n_p else np.full(hist.shape, np.nan)
    return np.arange(top + 1), hist.astype(np.int64), p_c
