"""Pair aggregation, rattlers, coordination and connectivity."""

import numpy as np
import pytest

from deckrun.analysis import Snapshot, connectivity, contact_pairs, coordination, force_network
from deckrun.testing import snapshots


def test_pair_force_is_vector_sum_whatever_the_orientation():
    # two nodal contacts of one pair, the second written with A and B swapped
    snap = Snapshot(
        centre=[[0.0, 0.0], [1.0, 0.0]], area=[0.5, 0.5], box=[-1, 2, -1, 1],
        contact_body_a=[1, 0], contact_body_b=[0, 1],
        contact_point=[[0.5, 0.1], [0.5, -0.1]],
        contact_normal=[[1.0, 0.0], [-1.0, 0.0]],
        contact_force=[[2.0, 0.5], [-3.0, 0.0]])
    pairs = contact_pairs(snap)
    assert len(pairs) == 1
    assert (pairs.first[0], pairs.second[0]) == (0, 1)
    # force on 0: -(2, 0.5) from the first contact, (-3, 0) from the second
    np.testing.assert_allclose(pairs.force[0], [-5.0, -0.5])
    np.testing.assert_allclose(pairs.normal[0], [-1.0, 0.0])
    assert pairs.f_n[0] == pytest.approx(5.0)
    assert pairs.f_t[0] == pytest.approx(0.5)      # t = (-n_y, n_x) = (0, -1)
    assert pairs.n_nodes[0] == 2


def test_wall_pairs_keep_the_particle_first():
    snap = snapshots.pair_snapshot(2, [(0, -1), (1, -3), (0, 1)], [1.0, 2.0, 3.0])
    pairs = contact_pairs(snap)
    got = sorted(zip(pairs.first.tolist(), pairs.second.tolist(), pairs.f_n.tolist()))
    assert got == [(0, -1, 1.0), (0, 1, 3.0), (1, -3, 2.0)]
    assert pairs.is_wall.sum() == 2


@pytest.mark.parametrize("nodes", [1, 3])
def test_square_lattice_coordination(nodes):
    net = force_network(snapshots.square_lattice(4, 4, nodes_per_contact=nodes))
    z = coordination(net)
    assert z == {"Z": 4.0, "Z_pp": 3.0, "N_p": 16, "N_pp": 24, "N_pw": 16, "n_rattlers": 0,
                 "Z_Nc": 5.0}
    # every disk has 4 contacts counting walls; the 4 interior ones only particles
    assert np.all(net.n_contacts == 4)
    interior = [5, 6, 9, 10]
    pp = net.active & ~net.pairs.is_wall
    deg = np.bincount(np.r_[net.pairs.first[pp], net.pairs.second[pp]], minlength=16)
    assert np.all(deg[interior] == 4)


def test_rattler_removal_cascades():
    # a triangle 0-1-2 braced to walls, and a dangling chain 2-3-4-5
    pairs = [(0, 1), (1, 2), (2, 0), (0, -1), (1, -2), (2, 3), (3, 4), (4, 5)]
    snap = snapshots.pair_snapshot(7, pairs, np.ones(len(pairs)))
    net = force_network(snap)
    np.testing.assert_array_equal(net.rattler, [0, 0, 0, 1, 1, 1, 1])
    z = coordination(net)
    # non-rattlers 0, 1, 2: 3 pairs among them, 2 wall pairs
    assert (z["N_p"], z["N_pp"], z["N_pw"]) == (3, 3, 2)
    assert z["Z"] == pytest.approx((2 * 3 + 2) / 3)
    np.testing.assert_array_equal(net.n_contacts, [3, 3, 2, 0, 0, 0, 0])


def test_zero_force_pairs_do_not_count():
    pairs = [(0, 1), (1, 2), (2, 0), (0, 3)]
    snap = snapshots.pair_snapshot(4, pairs, [1.0, 1.0, 1.0, 0.0])
    net = force_network(snap)
    assert net.rattler.tolist() == [False, False, False, True]
    assert coordination(net)["Z"] == pytest.approx(2.0)


def test_connectivity_sums_to_one_and_gives_z():
    rng = np.random.default_rng(3)
    n = 40
    centre = rng.uniform(0, 10, (n, 2))
    pairs = {tuple(sorted(rng.choice(n, 2, replace=False))) for _ in range(120)}
    pairs = sorted(pairs) + [(k, -1 - k % 4) for k in range(0, n, 5)]
    forces = rng.exponential(1.0, len(pairs)) * (rng.uniform(size=len(pairs)) > 0.1)
    net = force_network(snapshots.pair_snapshot(n, pairs, forces, centre=centre))
    c, count, p_c = connectivity(net)
    assert p_c.sum() == pytest.approx(1.0)
    assert count.sum() == net.n_nonrattlers
    assert np.sum(c * p_c) == pytest.approx(coordination(net)["Z"])
    assert p_c[:2].sum() == 0.0          # rattlers (< 2 contacts) are gone


def test_all_rattlers_gives_nan():
    net = force_network(snapshots.pair_snapshot(2, [(0, 1)], [1.0]))
    assert np.isnan(coordination(net)["Z"])
    c, count, p_c = connectivity(net)
    assert count.sum() == 0
