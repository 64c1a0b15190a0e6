"""The contact problem split into stripes swept in parallel
(deckrun.solver.partition, nlgs_kernels.partitioned_sweep)."""

import numba
import numpy as np
import pytest

from deckrun.solver import block_nlgs_kernels as BK
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver import partition as PT
from deckrun.solver.nlgs import ContactProblem, solve_nlgs, solve_reference
from deckrun.testing.contact_problems import dense_operators


def random_spd(rng, n, cond):
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (q * np.geomspace(1.0, cond, n)) @ q.T


def lattice_problem(nx, ny, mu, per_pair=2, nd=6, seed=5):
    """Bodies on an nx x ny grid (unit spacing), ``per_pair`` contacts
    between each body and its right and upper neighbour, three H entries
    on each body: a packing's contact graph in miniature, with random
    compliances. Returns (prob, centres (ns, 2), dense W, dense u_free)."""
    rng = np.random.default_rng(seed)
    ns = nx * ny
    centres = np.array([[i, j] for j in range(ny) for i in range(nx)], float)
    nd_arr = np.full(ns, nd, np.int64)
    dof_off = np.concatenate([[0], np.cumsum(nd_arr)]).astype(np.int64)
    g_off = np.concatenate([[0], np.cumsum(nd_arr ** 2)]).astype(np.int64)
    Gs = [random_spd(rng, nd, 5.0) for _ in range(ns)]
    pairs = [(j * nx + i, j * nx + i + 1) for j in range(ny) for i in range(nx - 1)]
    pairs += [(j * nx + i, (j + 1) * nx + i) for j in range(ny - 1) for i in range(nx)]
    pairs = [p for p in pairs for _ in range(per_pair)]
    nc = len(pairs)
    sb = np.full((nc, NK.MAX_ENTRIES), -1, np.int64)
    ld = np.zeros((nc, NK.MAX_ENTRIES), np.int64)
    cn = np.zeros((nc, NK.MAX_ENTRIES))
    ct = np.zeros((nc, NK.MAX_ENTRIES))
    for c, (a, b) in enumerate(pairs):
        sb[c, :3], sb[c, 3:6] = a, b
        ld[c, :3] = rng.choice(nd, 3, replace=False)
        ld[c, 3:6] = rng.choice(nd, 3, replace=False)
        cn[c, :6] = rng.normal(size=6)
        ct[c, :6] = rng.normal(size=6)
    vfree = rng.normal(size=dof_off[-1])
    ukn = rng.normal(size=nc) * 0.1
    ukt = rng.normal(size=nc) * 0.1
    gap = rng.uniform(-0.1, 0.3, nc)
    prob = ContactProblem(sb, ld, cn, ct, ukn, ukt, gap, np.full(nc, mu), nd_arr, dof_off,
                          g_off, np.concatenate([g.ravel() for g in Gs]), vfree)
    H, Gd = dense_operators(prob, Gs)
    return prob, centres, H @ Gd @ H.T, H @ vfree + np.stack([ukn, ukt], 1).ravel()


def test_stripes_cut_the_longer_side_into_equal_counts():
    rng = np.random.default_rng(0)
    centres = rng.uniform(0, 1, (301, 2)) * [1.0, 3.0]        # taller than wide
    shared = np.zeros(301, bool)
    shared[-1] = True                                       # a force-driven wall
    part = PT.body_parts(centres, shared, 3)
    assert part[-1] == -1
    counts = np.bincount(part[:-1])
    assert counts.tolist() == [100, 100, 100]
    # stripes along y: every body of stripe p lies below every body of p + 1
    for p in range(2):
        assert centres[part == p, 1].max() < centres[part == p + 1, 1].min()
    assert np.all(PT.body_parts(centres, shared, 1)[:-1] == 0)


def test_each_part_holds_only_contacts_all_of_whose_bodies_are_in_it():
    prob, centres, *_ = lattice_problem(8, 5, 0.4)
    part = PT.body_parts(centres, np.zeros(len(centres), bool), 2)
    order, seg = PT.split_order(prob.sb, part, 2, min_contacts=10)
    assert seg.tolist()[0] == 0 and seg[-1] == prob.nc and len(seg) == 4
    assert np.array_equal(np.sort(order), np.arange(prob.nc))       # a permutation
    for p in range(3):
        chunk = order[seg[p]:seg[p + 1]]
        assert np.all(np.diff(chunk) > 0)                            # detection order kept
        for c in chunk:
            bodies = prob.sb[c][prob.sb[c] >= 0]
            if p < 2:
                assert np.all(part[bodies] == p)
            else:
                assert len(set(part[bodies])) > 1
    # the 8 x 5 grid cut across x: the interface is one column of pairs
    assert seg[3] - seg[2] == 2 * 5
    # small problems, or one part, are swept whole
    assert PT.split_order(prob.sb, part, 2, min_contacts=prob.nc + 1)[1].tolist() == [0, prob.nc]


@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_a_split_sweep_is_the_sequential_sweep_in_the_same_order(mu):
    # the parts share no body, so updating them at once gives, bit for bit,
    # what one thread sweeping order[seg[0]:seg[-1]] gives
    prob, centres, *_ = lattice_problem(9, 6, mu)
    part = PT.body_parts(centres, np.zeros(len(centres), bool), 3)
    order, seg = PT.split_order(prob.sb, part, 3, min_contacts=10)
    W = np.empty((prob.nc, 3))
    NK.local_delassus(prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.g_off, prob.G, W)
    results = []
    for split in (True, False):
        r = np.zeros((prob.nc, 2))
        vc = prob.vfree.copy()
        status = np.zeros(prob.nc, np.int8)
        sums = np.zeros(4)
        args = (prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt, prob.gap_rate, W, prob.mu,
                1.0, prob.nd, prob.dof_off, prob.g_off, prob.G, vc, r, status, mu == 0.0, sums)
        for _ in range(3):
            if split:
                NK.partitioned_sweep(order, seg, *args)
            else:
                NK.nlgs_sweep_kernel(order, *args)
        results.append((r, vc, status, sums))
    (r1, v1, s1, sum1), (r2, v2, s2, sum2) = results
    assert np.array_equal(r1, r2) and np.array_equal(v1, v2) and np.array_equal(s1, s2)
    np.testing.assert_allclose(sum1, sum2, rtol=1e-12)


def test_body_pair_blocks_are_split_by_the_stripes_of_their_bodies():
    prob, centres, *_ = lattice_problem(8, 4, 0.0)
    part = PT.body_parts(centres, np.zeros(len(centres), bool), 2)
    block_off, block_contacts = BK.pair_blocks(prob.sb)
    order, seg = BK.block_order(block_off, block_contacts, prob.sb, part, 2)
    assert sorted(order) == list(range(block_off.size - 1))
    for p in range(3):
        for k in order[seg[p]:seg[p + 1]]:
            bodies = {int(b) for c in block_contacts[block_off[k]:block_off[k + 1]]
                      for b in prob.sb[c] if b >= 0}
            stripes = {int(part[b]) for b in bodies}
            # parts 0 and 1 hold the blocks inside their stripe, the
            # interface (segment 2) the pairs across the cut
            assert stripes == {p} if p < 2 else len(stripes) == 2
    assert seg[2] < seg[3]
    # below the size the split starts at, one piece in the pair order
    whole, seg1 = BK.block_order(block_off, block_contacts, prob.sb, part, 2,
                                 min_contacts=prob.nc + 1)
    assert list(whole) == list(range(block_off.size - 1)) and list(seg1) == [0, block_off.size - 1]


@pytest.mark.parametrize("anderson", [0, 5])
@pytest.mark.parametrize("mu, blocks", [(0.0, False), (0.4, False), (0.0, True)])
def test_split_solves_converge_to_the_dense_reference(mu, blocks, anderson):
    # (at mu = 5 Gauss-Seidel cycles on this random problem, split or not)
    prob, centres, W, uf = lattice_problem(6, 4, mu)
    prob.split_min = 10
    r_ref = solve_reference(W, uf, prob.gap_rate, prob.mu, tol=1e-13)
    prob.body_part = PT.body_parts(centres, np.zeros(len(centres), bool), 2)
    prob.nparts = 2
    out = solve_nlgs(prob, tol=1e-12, max_sweeps=40000, check_every=1, anderson=anderson,
                     blocks=blocks)
    assert out.converged
    np.testing.assert_allclose(out.r, r_ref, atol=1e-7 * np.abs(r_ref).max())


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
@pytest.mark.parametrize("mu, blocks", [(0.4, False), (0.0, True)])
def test_the_answer_does_not_depend_on_the_number_of_threads(mu, blocks):
    prob, centres, *_ = lattice_problem(12, 8, mu)
    prob.split_min = 10
    prob.body_part = PT.body_parts(centres, np.zeros(len(centres), bool), 2)
    prob.nparts = 2
    before = numba.get_num_threads()
    outs = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            outs.append(solve_nlgs(prob, tol=1e-6, max_sweeps=5000, anderson=5, blocks=blocks))
    finally:
        numba.set_num_threads(before)
    assert outs[0].sweeps == outs[1].sweeps
    assert np.array_equal(outs[0].r, outs[1].r) and np.array_equal(outs[0].vc, outs[1].vc)


def test_nlgs_parts_out_of_range_is_refused():
    from deckrun.settings import EngineSettings
    for bad in (0, 65):
        with pytest.raises(ValueError, match="nlgs_parts must be in"):
            EngineSettings(nlgs_parts=bad).validate()
    EngineSettings(nlgs_parts=1).validate()
