"""The body-pair block Gauss-Seidel (contact_solve blocks) against the dense
reference: the blocks, the exact small complementarity solve, and whole
frictionless problems, redundant constraints included."""

import itertools

import numpy as np
import pytest

from deckrun.solver import block_nlgs_kernels as BK
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.contact_solve import block_sweeps, resolve_method, solve_contacts
from deckrun.solver.nlgs import solve_nlgs, solve_reference
from deckrun.testing.contact_problems import random_problem


def test_contacts_are_grouped_by_the_pair_of_bodies_they_join():
    # entries: body A's first, then B's (-1 unused); contact 3 is A = 2 on a
    # kinematic wall, contacts 1 and 4 join 0 and 1 in the other order
    sb = np.array([[0, 0, 1, 1], [1, 1, 0, 0], [2, 2, 1, 1], [2, 2, -1, -1], [0, 0, 1, -1]])
    block_off, contacts = BK.pair_blocks(sb)
    blocks = [list(contacts[a:b]) for a, b in zip(block_off[:-1], block_off[1:])]
    assert blocks == [[0, 1, 4], [2], [3]]


def solve_block(M, b, z):
    """block_lcp on the dense block M (m, m) with its own scratch."""
    ws = BK.BlockScratch(b.size)
    return BK.block_lcp(M.ravel().copy(), b, z, ws.act[0], ws.trial[0], ws.idx[0], ws.A[0], ws.y[0])


def lcp_by_enumeration(M, b):
    """Every z of the LCP u = b + M z >= 0, z >= 0, z.u = 0, by trying each
    active set (small m only)."""
    m = b.size
    found = []
    for active in itertools.product([False, True], repeat=m):
        A = np.flatnonzero(active)
        z = np.zeros(m)
        if A.size:
            try:
                z[A] = np.linalg.solve(M[np.ix_(A, A)], -b[A])
            except np.linalg.LinAlgError:
                continue
        u = b + M @ z
        if z.min() >= -1e-12 and u.min() >= -1e-12:
            found.append(z)
    return found


@pytest.mark.parametrize("seed", range(8))
def test_the_block_solve_is_the_exact_complementarity_solution(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 6))
    R = rng.normal(size=(m, m))
    M = R @ R.T + 0.1 * np.eye(m)          # positive definite: one solution
    b = rng.normal(size=m)
    (z_ref,) = lcp_by_enumeration(M, b)
    z = np.abs(rng.normal(size=m)) * (rng.random(m) < 0.5)     # any warm start
    solve_block(M, b, z)
    assert np.abs(z - z_ref).max() <= 1e-12 * max(np.abs(z_ref).max(), 1.0)


def test_redundant_constraints_in_a_block_still_meet_the_laws():
    # two identical rows (the two-pass contacts of a matched face): M is
    # singular, the split of the load free; the velocities are unique
    h = np.array([1.0, 0.5, -0.3])
    H = np.stack([h, h, [0.2, -1.0, 0.4]])
    M = H @ H.T
    b = np.array([-1.0, -1.0, 0.3])
    z = np.zeros(3)
    solve_block(M, b, z)
    u = b + M @ z
    assert z.min() >= 0.0 and u.min() >= -1e-10
    assert np.abs(z * u).max() <= 1e-10
    assert abs(u[0]) <= 1e-10 and abs(u[1]) <= 1e-10


@pytest.mark.parametrize("seed", range(6))
def test_block_sweeps_solve_frictionless_problems(seed):
    prob, H, Gd, uf = random_problem(np.random.default_rng(seed), mu=0.0)
    W = H @ Gd @ H.T
    ref = solve_reference(W, uf, prob.gap_rate, prob.mu, tol=1e-14)
    out = solve_nlgs(prob, None, tol=1e-12, max_sweeps=100000, check_every=1, blocks=True)
    assert out.converged
    assert np.abs(out.r - ref).max() <= 1e-8 * np.abs(ref).max()
    assert np.all(out.r[:, 1] == 0.0)
    # the velocities it leaves are those of its impulses
    vc = prob.vfree + np.concatenate(
        [Gd[a:b, a:b] @ (H.T @ out.r.ravel())[a:b]
         for a, b in zip(prob.dof_off[:-1], prob.dof_off[1:])])
    assert np.allclose(out.vc, vc, rtol=0, atol=1e-12 * np.abs(vc).max())


def test_block_sweeps_take_fewer_sweeps_where_a_pair_is_nearly_redundant():
    """Two bodies joined by several contacts whose rows nearly coincide
    (a face-to-face contact): the point sweep drifts along their split,
    the block solve does not."""
    rng = np.random.default_rng(11)
    prob, H, Gd, uf = random_problem(rng, n_bodies=2, nd=6, nc=6, mu=0.0)
    # every contact joins bodies 0 and 1, with rows close to one another
    prob.sb[:, :3] = 0
    prob.sb[:, 3:] = 1
    base_ld = prob.ld[0].copy()
    base_cn = prob.cn[0].copy()
    for c in range(prob.nc):
        prob.ld[c] = base_ld
        prob.cn[c] = base_cn + 1e-3 * rng.normal(size=base_cn.size)
    prob.gap_rate[:] = -1.0
    kw = dict(tol=1e-8, max_sweeps=200000, check_every=1)
    point = solve_nlgs(prob, None, **kw)
    block = solve_nlgs(prob, None, blocks=True, **kw)
    assert point.converged and block.converged
    assert block.sweeps * 10 <= point.sweeps


def test_contact_solve_blocks_leaves_frictional_problems_to_nlgs():
    prob, *_ = random_problem(np.random.default_rng(2), mu=0.4)
    kw = dict(tol=1e-10, max_sweeps=100000, check_every=1, anderson=0)
    out, _ = solve_contacts(prob, None, "blocks", newton_after=3, newton_iterations=30, **kw)
    ref, _ = solve_contacts(prob, None, "nlgs", newton_after=3, newton_iterations=30, **kw)
    assert np.array_equal(out.r, ref.r) and out.sweeps == ref.sweeps
    assert np.any(out.status == NK.STICK) or np.any(out.r[:, 1] != 0.0)



def packed_grid(rng, side=4, nd=8, per_pair=2, noise=1e-2):
    """A frictionless problem shaped like a compressed packing's: side x
    side bodies on a periodic grid, each pressed on its four neighbours
    through ``per_pair`` contacts whose rows nearly coincide (the two-pass
    contacts of a face, rows 1 % apart), so that about half the contacts
    carry load and the load is shared packing-wide."""
    pairs = []
    for i in range(side):
        for j in range(side):
            a = i * side + j
            pairs.append((a, ((i + 1) % side) * side + j))
            pairs.append((a, i * side + (j + 1) % side))
    prob, *_ = random_problem(rng, n_bodies=side * side, nd=nd, nc=len(pairs) * per_pair, mu=0.0)
    c = 0
    for a, b in pairs:
        ld_a = rng.choice(nd, 3, replace=False)
        ld_b = rng.choice(nd, 3, replace=False)
        face = rng.normal(size=6)
        for _ in range(per_pair):
            prob.sb[c, :3] = a
            prob.sb[c, 3:] = b
            prob.ld[c, :3] = ld_a
            prob.ld[c, 3:] = ld_b
            prob.cn[c] = face + noise * rng.normal(size=6)
            prob.gap_rate[c] = -1.0 + 0.1 * rng.normal()      # pressed
            c += 1
    prob.vfree *= 0.1
    return prob


@pytest.mark.parametrize("seed", range(6))
def test_mixed_block_sweeps_reach_the_exact_solution(seed):
    """Anderson-mixed block sweeps (blocks, anderson 5) against the exact
    answer: the active-set solve from the plain block sweeps' answer, whose
    complementarity is checked on the dense W. Both sweeps stop at a
    relative change of 1e-12 per sweep; the error left is about that
    change times rho / (1 - rho) (rho the sweep's contraction, here
    ~0.5-0.6 a sweep) in the energy norm, at most a few 1e-13 in l2
    (W's closed-set condition number 15-200): measured <= 7e-13 on seeds
    0-5. 1e-10 leaves a margin of 100x, still six orders below the
    tolerances the solver is run at (1e-4 to 1e-6)."""
    from deckrun.solver.active_set import solve_active_set
    from deckrun.testing.contact_problems import dense_operators

    prob = packed_grid(np.random.default_rng(seed))
    Gs = [prob.G[prob.g_off[s]:prob.g_off[s + 1]].reshape(prob.nd[s], prob.nd[s])
          for s in range(prob.nd.size)]
    H, Gd = dense_operators(prob, Gs)
    Hn = H[0::2]
    W = Hn @ Gd @ Hn.T
    q = Hn @ prob.vfree + prob.ukn + prob.gap_rate
    kw = dict(tol=1e-12, max_sweeps=100000, check_every=1, blocks=True)
    plain = solve_nlgs(prob, None, anderson=0, **kw)
    mixed = solve_nlgs(prob, None, anderson=5, **kw)
    assert plain.converged and mixed.converged
    exact = solve_active_set(prob, plain.r, max_iterations=80)
    assert exact.converged
    rn = exact.r[:, 0]
    u = W @ rn + q
    assert rn.min() >= 0.0 and u.min() >= -1e-13 * np.abs(u).max()
    assert np.abs(rn * u).max() <= 1e-13 * np.abs(rn).max() * np.abs(u).max()
    assert np.linalg.norm(mixed.r[:, 0] - rn) <= 1e-10 * np.linalg.norm(rn)
    assert np.all(mixed.r[:, 1] == 0.0) and mixed.r[:, 0].min() >= 0.0
    # the mixing moves the velocities with the impulses: they stay those
    # of the returned impulses
    vc = prob.vfree + Gd @ (H.T @ mixed.r.ravel())
    assert np.allclose(mixed.vc, vc, rtol=0, atol=1e-10 * np.abs(vc).max())
    # and the packing-wide load sharing takes it fewer sweeps
    assert mixed.sweeps < plain.sweeps


@pytest.mark.parametrize("setting, soft, frictionless, quasistatic, method", [
    ("auto", True, True, True, "blocks"),     # the one case auto sends to the blocks
    ("auto", True, False, True, "nlgs"),
    ("auto", True, True, False, "nlgs"),      # dynamic steps keep NLGS
    ("auto", False, True, True, "nlgs"),      # rigid steps always NLGS
    ("newton", False, True, True, "nlgs"),
    ("newton", True, False, False, "newton"),
    ("blocks", True, False, False, "blocks"),  # NLGS inside, for a frictional problem
])
def test_contact_solve_setting_resolves_to_one_method(setting, soft, frictionless, quasistatic,
                                                      method):
    assert resolve_method(setting, soft=soft, frictionless=frictionless,
                          quasistatic=quasistatic) == method


def test_block_tol_applies_only_where_block_sweeps_solve():
    assert block_sweeps("blocks", True)
    assert not block_sweeps("blocks", False)     # swept point by point
    assert not block_sweeps("nlgs", True)
