"""Contact solver kernels against pure-numpy references."""

import numpy as np
import pytest

from deckrun.contact.contact_set import ContactSet
from deckrun.fem.material import Material
from deckrun.solver import condensation_kernels as CK
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.engine import Engine, _Layout
from deckrun.solver.nlgs import ContactProblem, solve_nlgs, solve_reference
from deckrun.testing.contact_problems import dense_operators, random_problem, random_spd
from deckrun.testing.meshes import structured_disk


# ------------------------------------------------------------------ local solve
def test_local_solve_satisfies_signorini_coulomb():
    rng = np.random.default_rng(1)
    for _ in range(3000):
        W = random_spd(rng, 2, cond=rng.uniform(1, 20))
        uf = rng.normal(size=2)
        mu = rng.choice([0.0, 0.1, 0.5, 1.0, 10.0])
        rn, rt, st = NK.local_solve(uf[0], uf[1], W[0, 0], W[0, 1], W[1, 1], mu)
        u = uf + W @ np.array([rn, rt])
        tol = 1e-10 * (1 + np.abs(uf).max())
        assert rn >= 0 and abs(rt) <= mu * rn * (1 + 1e-12) + 1e-300
        if st == NK.OPEN:
            assert rn == 0 and rt == 0 and u[0] >= -tol
        elif st == NK.STICK:
            assert np.abs(u).max() < tol
        else:
            assert abs(u[0]) < tol
            if mu > 0 and abs(u[1]) > tol:
                assert abs(abs(rt) - mu * rn) <= 1e-10 * rn
                assert rt * u[1] <= 0  # friction opposes sliding


def test_frictionless_local_solve_has_no_tangential_impulse():
    rn, rt, st = NK.local_solve(-1.0, 5.0, 2.0, 0.5, 1.0, 0.0)
    assert rt == 0.0 and rn == pytest.approx(0.5)


# ------------------------------------------------------------------ a random problem
def problem_with_reference(mu, seed=7):
    """A random problem, its dense H, G, W and the dense reference solution."""
    prob, H, Gd, uf = random_problem(np.random.default_rng(seed), mu=mu)
    W = H @ Gd @ H.T
    return prob, H, Gd, W, solve_reference(W, uf, prob.gap_rate, prob.mu, tol=1e-13)


@pytest.mark.parametrize("mu", [0.0, 0.4, 5.0])
def test_nlgs_matches_dense_reference(mu):
    prob, H, Gd, W, r_ref = problem_with_reference(mu)
    out = solve_nlgs(prob, tol=1e-12, max_sweeps=20000, check_every=1, scramble=True)
    assert out.converged
    np.testing.assert_allclose(out.r, r_ref, atol=1e-7 * np.abs(r_ref).max())
    # the in-place velocity updates equal vfree + G H^T r
    np.testing.assert_allclose(out.vc, prob.vfree + Gd @ H.T @ out.r.ravel(), atol=1e-10)
    # local Delassus blocks equal the diagonal 2x2 blocks of W
    Wl = np.empty((prob.nc, 3))
    NK.local_delassus(prob.sb, prob.ld, prob.cn, prob.ct, prob.nd, prob.g_off, prob.G, Wl)
    np.testing.assert_allclose(Wl[:, 0], np.diag(W)[0::2], rtol=1e-12)
    np.testing.assert_allclose(Wl[:, 1], np.diag(W, 1)[0::2], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Wl[:, 2], np.diag(W)[1::2], rtol=1e-12)
    if mu == 0.0:
        assert out.tangential_updates == 0 and np.all(out.r[:, 1] == 0.0)


@pytest.mark.parametrize("relax", [0.7, 1.3, 1.6])
@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_relaxed_nlgs_converges_to_the_same_solution(mu, relax):
    # over-relaxation (omega > 1) pushes impulses outside the friction cone
    # before they are projected back: the fixed point must be the
    # Signorini-Coulomb solution all the same
    prob, *_, r_ref = problem_with_reference(mu)
    out = solve_nlgs(prob, tol=1e-12, max_sweeps=40000, check_every=1, relax=relax)
    assert out.converged
    assert np.all(out.r[:, 0] >= 0.0)
    assert np.all(np.abs(out.r[:, 1]) <= mu * out.r[:, 0] * (1 + 1e-12) + 1e-300)
    np.testing.assert_allclose(out.r, r_ref, atol=1e-7 * np.abs(r_ref).max())


def test_warm_start_and_cap_reporting():
    rng = np.random.default_rng(3)
    prob, *_ = random_problem(rng)
    out = solve_nlgs(prob, tol=1e-12, max_sweeps=20000, check_every=1)
    warm = solve_nlgs(prob, r0=out.r, tol=1e-10, check_every=1)
    assert warm.converged and warm.sweeps == 1
    capped = solve_nlgs(prob, tol=1e-14, max_sweeps=3, check_every=10)
    assert not capped.converged and capped.sweeps == 3 and np.isfinite(capped.error)


def test_convergence_norms():
    sums = np.array([4.0, 3.0, 100.0, 0.0])
    assert NK.convergence_error(NK.NORM_QUAD, sums, 10) == pytest.approx(0.2)
    assert NK.convergence_error(NK.NORM_MAXM, sums, 10) == pytest.approx(np.sqrt(3.0 / 10.0))
    assert NK.convergence_error(NK.NORM_QM16, sums, 10) == pytest.approx(0.2)
    assert NK.convergence_error(NK.NORM_QUAD, np.zeros(4), 10) == 0.0


# ------------------------------------------------------------------ condensation
@pytest.mark.parametrize("parallel", [False, True])
def test_boundary_compliance_matches_inverse(parallel):
    rng = np.random.default_rng(0)
    B, n, nbd = 3, 20, 12
    perm = CK.boundary_last_permutation(n, np.arange(6, 12))
    A = np.stack([random_spd(rng, 2 * n, 1e3) for _ in range(B)])
    K = A.copy()
    mass = np.zeros((B, n))
    Ap = np.empty_like(A)
    (CK.build_keff_kernel if parallel else CK.build_keff_serial)(K, mass, 1.0, perm, Ap)
    ref = [CK.boundary_compliance_reference(A[b][np.ix_(perm, perm)], nbd) for b in range(B)]
    G = np.empty((B, nbd, nbd))
    info = np.empty(B, np.int64)
    L = Ap.copy()
    (CK.factor_boundary_compliance_kernel if parallel else CK.factor_boundary_compliance_serial)(
        L, nbd, G, np.empty_like(G), info)
    assert np.all(info == -1)
    for b in range(B):
        np.testing.assert_allclose(G[b], ref[b], rtol=1e-9, atol=1e-12)
    rhs = rng.normal(size=(B, 2 * n))
    x = rhs.copy()
    CK.cholesky_solve(L, x)
    for b in range(B):
        np.testing.assert_allclose(x[b], np.linalg.solve(A[b][np.ix_(perm, perm)], rhs[b]), rtol=1e-9)
    # LAPACK path (large bodies) gives the same
    L2 = Ap.copy()
    G2 = np.empty_like(G)
    CK.factor_boundary_compliance(L2, nbd, G2, info, lapack_above=0)
    np.testing.assert_allclose(G2, G, rtol=1e-9, atol=1e-12)


def test_not_positive_definite_is_flagged():
    A = np.array([[[1.0, 2.0], [2.0, 1.0]]])
    G = np.empty((1, 1, 1))
    info = np.empty(1, np.int64)
    CK.factor_boundary_compliance_serial(A, 1, G, np.empty_like(G), info)
    assert info[0] == 1


# ------------------------------------------------------------------ contact map
def test_contact_map_gives_relative_velocity_at_contact_points():
    """u = v_A(point) - v_B(point_B) through H equals the direct evaluation,
    for soft-node A, rigid A, soft-segment B, rigid B, kinematic and
    force-driven walls."""
    rng = np.random.default_rng(5)
    eng = Engine()
    mesh = structured_disk(2)
    soft = eng.add_soft_group(mesh, Material("linear", 1.0, 0.3, 1.0), "T3",
                              [(0.0, 0.0), (1.0, 0.0)], 1.0)
    disk = eng.add_rigid_disk((0.0, 1.0), 0.5, 1.0)
    poly = eng.add_rigid_polygon((1.0, 1.0), 1.0, n_sides=5, diameter=1.0)
    w_kin = eng.add_wall((-5, -0.5), (5, -0.5), (0, 1), velocity=(0.3, -0.2))
    w_frc = eng.add_force_wall((-0.5, 5), (-0.5, -5), (1, 0), force=1.0, mass=2.0, velocity=0.7)
    st = eng.store
    grp = st.groups[0]
    grp.v = rng.normal(size=grp.v.shape)
    st.rigid.velocity = rng.normal(size=st.rigid.velocity.shape)
    nb = grp.nb
    # hand-built contacts (geometry need not be realistic for the map)
    body_a = np.array([soft[0], disk, poly, soft[1], soft[0]])
    body_b = np.array([soft[1], soft[0], disk, -1 - w_kin, -1 - w_frc])
    node_a = np.array([2, -1, 3, 4, 1])
    seg_b = np.array([nb - 1, 5, -1, -1, -1])
    xi_b = np.array([0.3, 0.6, 0.0, 0.2, 0.5])
    point = rng.normal(size=(5, 2))
    ang = rng.uniform(0, 2 * np.pi, 5)
    normal = np.stack([np.cos(ang), np.sin(ang)], 1)
    gap = rng.normal(size=5) * 0.01
    cs = ContactSet(body_a, body_b, node_a, seg_b, xi_b, point, normal, gap)
    lay = _Layout(st)
    for gi, g in enumerate(st.groups):
        lay.group_dofs(gi, g, lay.vfree)[...] = g.v[:, g.boundary, :].reshape(len(g), -1)
    for i, gid in enumerate(st.rigid.ids):
        o = lay.dof_off[lay.body_sbody[gid]]
        lay.vfree[o:o + 3] = st.rigid.velocity[i]
    sbw = lay.wall_sbody[w_frc]
    lay.vfree[lay.dof_off[sbw]] = st.walls[w_frc].normal_speed
    prob = eng.build_problem(lay, cs, st.rigid.position, 1.0, 0.3, 0.3, theta=eng.settings.theta)

    def vel(body, p, node=None, seg=None, xi=None):
        if body < 0:
            return st.walls[-1 - body].velocity
        if st.kind[body] == 1:
            vb = grp.v[st.local[body]][grp.boundary]
            if node is not None:
                return vb[node]
            return (1 - xi) * vb[seg] + xi * vb[(seg + 1) % nb]
        i = st.local[body]
        v = st.rigid.velocity[i]
        r = p - st.rigid.position[i]
        return v[:2] + v[2] * np.array([-r[1], r[0]])

    for c in range(5):
        n, t = normal[c], np.array([-normal[c, 1], normal[c, 0]])
        pb = point[c] - gap[c] * n
        va = vel(body_a[c], point[c], node=node_a[c] if node_a[c] >= 0 else None)
        if body_b[c] >= 0 and st.kind[body_b[c]] == 1:
            vb = vel(body_b[c], pb, seg=seg_b[c], xi=xi_b[c])
        else:
            vb = vel(body_b[c], pb)
        un, ut = NK.contact_velocity(c, prob.sb, prob.ld, prob.cn, prob.ct, prob.ukn, prob.ukt,
                                     lay.dof_off, lay.vfree, True)
        print(c, un, (va - vb) @ n, ut, (va - vb) @ t)
        assert un == pytest.approx((va - vb) @ n, abs=1e-12)
        assert ut == pytest.approx((va - vb) @ t, abs=1e-12)


def end_of_step_penetration(prob, H, Gd, r, theta_h):
    """Deepest -theta_h (u_n + gap_rate) of the dense problem at impulses r, m."""
    nc = prob.nc
    uk = np.stack([prob.ukn, prob.ukt], 1).ravel()
    u = H @ (prob.vfree + Gd @ H.T @ r.ravel()) + uk
    return float(np.max(-theta_h * (u[0::2] + prob.gap_rate)))


@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_penetration_test_keeps_sweeping_until_no_contact_ends_deep_inside(mu):
    # a loose norm stops Gauss-Seidel while contacts would still end the
    # step inside (what happened in compressed packings, where the
    # relative impulse change per sweep is small long before the
    # solution); with penetration_tol the solve goes on until none is
    # deeper than it, and the penetration it reports is the dense one
    prob, H, Gd, uf = random_problem(np.random.default_rng(11), mu=mu)
    prob.theta_h = 1e-3
    loose = solve_nlgs(prob, tol=0.3, max_sweeps=20000, check_every=1, scramble=False)
    deep = end_of_step_penetration(prob, H, Gd, loose.r, prob.theta_h)
    assert loose.converged and deep > 1e-6
    assert loose.penetration == pytest.approx(deep, rel=1e-9)
    tol_pen = deep / 100.0
    held = solve_nlgs(prob, tol=0.3, max_sweeps=20000, check_every=1, scramble=False,
                      penetration_tol=tol_pen)
    assert held.converged and held.sweeps > loose.sweeps
    assert end_of_step_penetration(prob, H, Gd, held.r, prob.theta_h) <= tol_pen
    assert held.penetration == pytest.approx(
        end_of_step_penetration(prob, H, Gd, held.r, prob.theta_h), rel=1e-9, abs=1e-15)
    # without theta_h (a problem built by hand) there is nothing to test against
    prob.theta_h = None
    assert solve_nlgs(prob, tol=0.3, check_every=1, scramble=False,
                      penetration_tol=tol_pen).sweeps == loose.sweeps


# ------------------------------------------------------------------ Anderson acceleration
@pytest.mark.parametrize("memory", [1, 5])
@pytest.mark.parametrize("mu", [0.0, 0.4, 5.0])
def test_anderson_nlgs_converges_to_the_same_solution(mu, memory):
    # the mixed iterates leave the cone before they are projected back; the
    # fixed point must be the Signorini-Coulomb solution of plain NLGS and
    # the velocities must follow the impulses exactly
    prob, H, Gd, W, r_ref = problem_with_reference(mu)
    out = solve_nlgs(prob, tol=1e-12, max_sweeps=20000, check_every=1, anderson=memory)
    assert out.converged
    assert np.all(out.r[:, 0] >= 0.0)
    assert np.all(np.abs(out.r[:, 1]) <= mu * out.r[:, 0] * (1 + 1e-12) + 1e-300)
    np.testing.assert_allclose(out.r, r_ref, atol=1e-7 * np.abs(r_ref).max())
    np.testing.assert_allclose(out.vc, prob.vfree + Gd @ H.T @ out.r.ravel(), atol=1e-10)
    if mu == 0.0:
        assert np.all(out.r[:, 1] == 0.0)


def compressed_chain(n, stiffness):
    """n two-node bodies in a row between a wall pushing at 1 m/s (left)
    and a fixed wall (right), frictionless: the elastic network on which
    Gauss-Seidel is slowest (its smooth mode), with a closed-form solution,
    every contact closed: r = W^-1 (-u_free).

    Each body's effective stiffness is [[1 + k, -k], [-k, 1 + k]] (unit
    mass per node, k = ``stiffness``); contact c = 0 is the pushing wall on
    body 0's left node, c = 1..n-1 joins body c-1's right node to body c's
    left node, c = n is body n-1's right node on the fixed wall."""
    nd = np.full(n, 2, np.int64)
    dof_off = np.concatenate([[0], np.cumsum(nd)]).astype(np.int64)
    g_off = np.concatenate([[0], np.cumsum(nd ** 2)]).astype(np.int64)
    compliance = np.linalg.inv(np.array([[1.0 + stiffness, -stiffness],
                                         [-stiffness, 1.0 + stiffness]]))
    nc = n + 1
    sb = np.full((nc, NK.MAX_ENTRIES), -1, np.int64)
    ld = np.zeros((nc, NK.MAX_ENTRIES), np.int64)
    cn = np.zeros((nc, NK.MAX_ENTRIES))
    ukn = np.zeros(nc)
    sb[0, 0], ld[0, 0], cn[0, 0], ukn[0] = 0, 0, 1.0, -1.0
    for c in range(1, n):
        sb[c, :2], ld[c, :2], cn[c, :2] = (c, c - 1), (0, 1), (1.0, -1.0)
    sb[n, 0], ld[n, 0], cn[n, 0] = n - 1, 1, -1.0
    prob = ContactProblem(sb, ld, cn, np.zeros_like(cn), ukn, np.zeros(nc), np.zeros(nc),
                          np.zeros(nc), nd, dof_off, g_off, np.tile(compliance.ravel(), n),
                          np.zeros(dof_off[-1]))
    H = np.zeros((nc, dof_off[-1]))
    for c in range(nc):
        for e in range(NK.MAX_ENTRIES):
            if sb[c, e] >= 0:
                H[c, dof_off[sb[c, e]] + ld[c, e]] += cn[c, e]
    W = H @ np.kron(np.eye(n), compliance) @ H.T
    return prob, np.linalg.solve(W, -ukn)


def test_anderson_nlgs_solves_the_smooth_mode_gauss_seidel_damps_last():
    # a compressed chain of 30 stiff bodies: plain NLGS needs ~1200 sweeps
    # to tol 1e-10 (its error falls by a near-constant factor per sweep,
    # the regime mixing is for); Anderson(5) reaches the same tol in < 100
    # and is closer to the closed form
    prob, r_exact = compressed_chain(30, 100.0)
    assert np.all(r_exact > 0.0)
    plain = solve_nlgs(prob, tol=1e-10, max_sweeps=100000, check_every=1)
    mixed = solve_nlgs(prob, tol=1e-10, max_sweeps=100000, check_every=1, anderson=5)
    assert plain.converged and mixed.converged
    assert mixed.sweeps * 10 < plain.sweeps
    err = lambda r: np.abs(r[:, 0] - r_exact).max() / r_exact.max()
    assert err(plain.r) < 1e-8 and err(mixed.r) < 1e-8
    assert err(mixed.r) <= err(plain.r)


def test_a_sweep_cap_hit_names_what_held_the_solve():
    # at N = 500 every cap hit had its norm met and was held by the
    # penetration test; the message used to claim "error > tol" regardless
    from deckrun.solver.moreau_jean import cap_reason

    eng = Engine(tol=1e-4, penetration_tol=1e-6)
    assert cap_reason(eng, 3e-4, float("nan")) == "error 0.0003 > tol 0.0001"
    held = cap_reason(eng, 3.2e-5, 1.12e-5)
    assert "error 3.2e-05 <= tol 0.0001" in held
    assert "1.12e-05 m inside, > penetration_tol 1e-06 m" in held


def test_a_capped_solve_is_kept_only_with_its_norm_met_and_a_shallow_penetration():
    from deckrun.solver.step_policies import PenetrationGrace

    grace = PenetrationGrace(3.0)
    assert grace.keeps(3e-5, 2.9e-6, 1e-4, 1e-6)
    assert not grace.keeps(3e-5, 3.1e-6, 1e-4, 1e-6)      # too deep
    assert not grace.keeps(2e-4, 1e-7, 1e-4, 1e-6)        # norm not met
    assert not grace.keeps(3e-5, float("nan"), 1e-4, 1e-6)
    assert not grace.keeps(3e-5, 2e-6, 1e-4, None)        # no penetration test


def test_vary_order_is_a_shifted_or_reversed_detection_order():
    # the rigid preparation's Anderson sweeps (EngineSettings.anderson_order
    # "varied"): each solve a cyclic shift of the detection order, forward
    # or backward, so that neighbours stay neighbours but no two solves
    # share a bias
    n = 37
    state = np.array([0x9E3779B97F4A7C15], np.uint64)
    seen = set()
    for _ in range(40):
        order = np.empty(n, np.int64)
        NK.vary_order(order, state)
        assert sorted(order.tolist()) == list(range(n))
        step = (order[1] - order[0]) % n
        assert step in (1, n - 1)
        assert np.all((np.diff(order) % n) == step)
        seen.add((int(order[0]), int(step)))
    assert len(seen) > 20
    assert {s for _, s in seen} == {1, n - 1}
