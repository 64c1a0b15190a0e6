"""Pair table: nodal contacts grouped by particle pair; pair forces are sums."""

import numpy as np

from deckrun.contact import GeometrySnapshot, box_walls, detect_contacts, pair_forces, pair_table
from deckrun.contact.synthetic_scenes import lattice_scene


def square(x0, y0, side=1.0):
    return np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]])


def test_two_pass_contacts_of_one_pair_are_grouped_with_orientation():
    snap = GeometrySnapshot.from_bodies(polylines=[square(0, 0.01), square(1.01, 0.01)],
                                        walls=box_walls(-1, 0, 3, 3), alert=0.05)
    c = detect_contacts(snap)
    t = pair_table(c)
    assert list(zip(t.first.tolist(), t.second.tolist())) == [(0, -1), (0, 1), (1, -1)]
    np.testing.assert_array_equal(np.diff(t.offsets), [2, 4, 2])
    p = 1
    members = t.contacts_of(p)
    np.testing.assert_array_equal(np.sort(members), np.flatnonzero(c.body_b >= 0))
    np.testing.assert_array_equal(t.orientation[members], np.where(c.body_a[members] == 0, 1.0, -1.0))
    # unit normal reaction at every node: the pair's force on body 0 is 2 x (-1, 0) + 2 x -(1, 0)
    f = pair_forces(t, c, np.ones(c.nc), np.zeros(c.nc))
    np.testing.assert_allclose(f[p], [-4.0, 0.0])
    np.testing.assert_allclose(f[0], [0.0, 2.0])                        # bottom wall pushes up


def test_pair_sums_equal_per_contact_sums_on_a_dense_scene():
    snap = lattice_scene(50, disk_fraction=0.2, seed=2)
    c = detect_contacts(snap)
    t = pair_table(c)
    rng = np.random.default_rng(0)
    rn, rt = rng.uniform(0, 1, c.nc), rng.uniform(-1, 1, c.nc)
    f = pair_forces(t, c, rn, rt)
    fa = rn[:, None] * c.normal + rt[:, None] * c.tangent
    for p in range(t.npair):
        k = t.contacts_of(p)
        sign = np.where(c.body_a[k] == t.first[p], 1.0, -1.0)
        np.testing.assert_allclose(f[p], (sign[:, None] * fa[k]).sum(axis=0), atol=1e-12)
        assert set(np.minimum(c.body_a[k], np.where(c.body_b[k] < 0, 10**9, c.body_b[k]))) == {t.first[p]}
    assert np.all(np.diff(t.first) >= 0)
    np.testing.assert_array_equal(np.sort(t.contact_index), np.arange(c.nc))
    assert np.all(t.first[t.pair_of_contact] == np.where(c.body_b < 0, c.body_a,
                                                         np.minimum(c.body_a, c.body_b)))


def test_empty_contact_set():
    snap = GeometrySnapshot.from_bodies([((0, 0), 1.0), ((5, 0), 1.0)], alert=0.1)
    t = pair_table(detect_contacts(snap))
    assert t.npair == 0 and t.offsets.tolist() == [0]
