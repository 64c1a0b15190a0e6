"""Pairs: nodal contacts grouped by particle pair; pair forces are sums, f_n and f_t
the components of the sum on the load-weighted pair normal."""

import numpy as np
import pytest

from deckrun.contact import GeometrySnapshot, box_walls, detect_contacts, group_pairs, pair_forces
from deckrun.testing.scenes import lattice_scene


def square(x0, y0, side=1.0):
    return np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]])


def test_two_pass_contacts_of_one_pair_are_grouped_with_orientation():
    snap = GeometrySnapshot.from_bodies(polylines=[square(0, 0.01), square(1.01, 0.01)],
                                        walls=box_walls(-1, 0, 3, 3), alert=0.05)
    c = detect_contacts(snap)
    t = group_pairs(c.body_a, c.body_b)
    assert list(zip(t.first.tolist(), t.second.tolist())) == [(0, -3), (0, 1), (1, -3)]  # -3: bottom
    np.testing.assert_array_equal(np.diff(t.offsets), [2, 4, 2])
    p = 1
    members = t.contacts_of(p)
    np.testing.assert_array_equal(np.sort(members), np.flatnonzero(c.body_b >= 0))
    np.testing.assert_array_equal(t.orientation[members], np.where(c.body_a[members] == 0, 1.0, -1.0))
    # unit normal reaction at every node: the pair's force on body 0 is 2 x (-1, 0) + 2 x -(1, 0)
    pf = pair_forces(c.body_a, c.body_b, c.normal, c.normal * 1.0)
    np.testing.assert_array_equal(pf.first, t.first)
    np.testing.assert_array_equal(pf.second, t.second)
    np.testing.assert_allclose(pf.force[p], [-4.0, 0.0])
    np.testing.assert_allclose(pf.force[0], [0.0, 2.0])                  # bottom wall pushes up
    np.testing.assert_allclose(pf.normal[p], [-1.0, 0.0])
    assert pf.f_n[p] == pytest.approx(4.0) and pf.f_t[p] == 0.0
    np.testing.assert_array_equal(pf.n_nodes, [2, 4, 2])


def test_pair_sums_equal_per_contact_sums_on_a_dense_scene():
    snap = lattice_scene(50, disk_fraction=0.2, seed=2)
    c = detect_contacts(snap)
    t = group_pairs(c.body_a, c.body_b)
    rng = np.random.default_rng(0)
    rn, rt = rng.uniform(0, 1, c.nc), rng.uniform(-1, 1, c.nc)
    fa = rn[:, None] * c.normal + rt[:, None] * c.tangent
    f = t.sum(fa, oriented=True)
    pf = pair_forces(c.body_a, c.body_b, c.normal, fa, f_n=rn)
    np.testing.assert_array_equal(pf.force, f)
    tangent = np.column_stack([-pf.normal[:, 1], pf.normal[:, 0]])
    np.testing.assert_allclose(pf.f_n[:, None] * pf.normal + pf.f_t[:, None] * tangent, f,
                               atol=1e-12)                           # components of F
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
    c = detect_contacts(snap)
    t = group_pairs(c.body_a, c.body_b)
    assert t.npair == 0 and t.offsets.tolist() == [0]


def _engine_pair_forces_before(body_a, body_b, force, f_n, f_t, gap_end, status):
    """Engine.pair_forces as it was before the pairs were defined once
    (deckrun/solver/engine.py, 2026): what pair_forces must keep."""
    a, b = body_a, body_b
    swap = (b >= 0) & (b < a)
    first = np.where(swap, b, a)
    second = np.where(swap, a, b)
    sign = np.where(swap, -1.0, 1.0)
    uniq, inv = np.unique(np.stack([first, second], 1), axis=0, return_inverse=True)
    inv = inv.ravel()
    npair = uniq.shape[0]
    total = np.zeros((npair, 2))
    np.add.at(total, inv, sign[:, None] * force)
    fn = np.zeros(npair)
    np.add.at(fn, inv, f_n)
    gap = np.full(npair, np.inf)
    np.minimum.at(gap, inv, gap_end)
    nn = np.bincount(inv, minlength=npair)
    na = np.bincount(inv, weights=(status > 0).astype(float), minlength=npair).astype(np.int64)
    ns = np.bincount(inv, weights=(status == 2).astype(float), minlength=npair)
    st = np.where(na == 0, 0, np.where(ns > 0, 2, 1)).astype(np.int8)
    return uniq[:, 0], uniq[:, 1], total, fn, gap, nn, na, st


def test_solver_pair_records_are_reproduced():
    # the solver's nodal contacts: walls always B, two-pass pairs in both orders
    snap = lattice_scene(40, disk_fraction=0.2, wobble=0.01, seed=5)
    c = detect_contacts(snap)
    rng = np.random.default_rng(1)
    fn = rng.uniform(0, 1, c.nc) * (rng.uniform(size=c.nc) > 0.3)
    ft = rng.uniform(-0.5, 0.5, c.nc) * fn
    force = fn[:, None] * c.normal + ft[:, None] * c.tangent
    status = np.where(fn > 0, np.where(np.abs(ft) >= 0.45 * fn, 2, 1), 0).astype(np.int8)
    gap_end = rng.uniform(-1e-6, 1e-3, c.nc)
    pf = pair_forces(c.body_a, c.body_b, c.normal, force, f_n=fn, gap_end=gap_end, status=status)
    first, second, total, sum_fn, gap, nn, na, st = _engine_pair_forces_before(
        c.body_a, c.body_b, force, fn, ft, gap_end, status)
    for got, want in ((pf.first, first), (pf.second, second), (pf.force, total), (pf.gap, gap),
                      (pf.n_nodes, nn), (pf.n_active, na), (pf.status, st)):
        np.testing.assert_array_equal(got, want)                    # bit for bit
    assert pf.first.dtype == np.int64 and pf.status.dtype == np.int8
    # f_n, f_t are the components of F on the pair normal (not the nodal sums)
    t = np.column_stack([-pf.normal[:, 1], pf.normal[:, 0]])
    np.testing.assert_allclose(pf.f_n[:, None] * pf.normal + pf.f_t[:, None] * t, total,
                               atol=1e-12)


def test_straight_interface_projection_equals_nodal_sum():
    # three nodes on a flat interface, normal (0, 1), friction along it
    n = np.tile([0.0, 1.0], (3, 1))
    fn = np.array([1.0, 2.0, 0.5])
    ft = np.array([0.1, -0.3, 0.05])
    t = np.column_stack([-n[:, 1], n[:, 0]])
    pf = pair_forces([1, 1, 0], [0, 0, 1], n * [[1], [1], [-1]],
                     (fn[:, None] * n + ft[:, None] * t) * [[1], [1], [-1]])
    # contacts 0, 1 have A = 1 (second), contact 2 has A = 0 (first)
    assert pf.f_n[0] == pytest.approx(3.5, rel=1e-15)
    assert pf.f_t[0] == pytest.approx(-0.15, rel=1e-14)
    np.testing.assert_allclose(pf.normal[0], [0.0, -1.0])


def test_curved_interface_projection_is_a_component_of_the_pair_force():
    # frictionless nodes on an arc: normals fan out by +-0.3 rad
    ang = np.array([-0.3, 0.0, 0.3]) + 0.5 * np.pi
    n = np.column_stack([np.cos(ang), np.sin(ang)])
    fn = np.array([1.0, 1.0, 1.0])
    pf = pair_forces([0, 0, 0], [1, 1, 1], n, fn[:, None] * n, f_n=fn)
    F = (fn[:, None] * n).sum(0)
    assert pf.f_n[0] == pytest.approx(np.hypot(*F), rel=1e-15)
    assert pf.f_n[0] < 0.98 * fn.sum()           # 1 + 2 cos 0.3 < 3: the nodal sum counts what cancels
    assert pf.f_t[0] == 0.0                                         # exactly: frictionless
    np.testing.assert_allclose(pf.f_n[0] * pf.normal[0], F, rtol=1e-15)


def test_open_pairs_and_wall_as_a():
    pf = pair_forces([-1, 2], [3, 0], [[1.0, 0.0], [0.0, 1.0]], np.zeros((2, 2)))
    assert pf.first.tolist() == [0, 3] and pf.second.tolist() == [2, -1]
    assert pf.status.tolist() == [0, 0] and pf.n_active.tolist() == [0, 0]
    assert np.all(pf.f_n == 0) and np.all(np.isnan(pf.gap))
    np.testing.assert_allclose(pf.normal, [[0.0, -1.0], [-1.0, 0.0]])
