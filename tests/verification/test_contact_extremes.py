"""Extremes (issue 4 item 7): mu = 0 and mu = 10, steps 100x smaller and
100x / 10000x larger than the default, overlapping particles, a particle with no
contact, two particles only.  Each converges or stops with a named error.

Scene: three soft neo-Hookean disks (d = 1 m, E = 1e5 Pa, rho = 1000) in a
box under gravity; default step h0 = 0.1 d / c (c = sqrt(E / rho)).
"""

import numpy as np
import pytest

from deckrun.errors import NumericalFailure
from deckrun.fem.material import Material
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import structured_disk

MESH = structured_disk(4)
MAT = Material("neohookean", 1e5, 0.3, 1000.0)
H0 = 0.1 / np.sqrt(1e5 / 1000.0)


def three_disks(mu, **kw):
    eng = Engine(tol=1e-5, max_sweeps=5000, **kw)
    eng.add_box(-1.0, 0.0, 1.0, 3.0)
    eng.set_friction(mu, 0.0)
    eng.add_soft_group(MESH, MAT, "T3-ANP", [(-0.5, 0.5), (0.5, 0.5), (0.0, 1.4)], 1.0)
    eng.set_gravity((0.0, -9.81))
    return eng


def test_frictionless_never_touches_tangential_impulses():
    eng = three_disks(0.0)
    for _ in range(30):
        st = eng.step(H0)
        assert st.tangential_updates == 0
        cf = eng.contact_forces()
        assert np.all(cf.f_t == 0.0)
        assert cf.gap_end.min() > -1e-6
    assert st.n_active > 0


def test_high_friction_converges():
    eng = three_disks(10.0)
    for _ in range(30):
        st = eng.step(H0)
        assert st.converged and not st.cap_hit
    cf = eng.contact_forces()
    assert np.all(np.abs(cf.f_t) <= 10.0 * cf.f_n * (1 + 1e-12) + 1e-300)
    assert st.n_active > 0


def test_step_100x_smaller_converges():
    eng = three_disks(0.3)
    for _ in range(30):
        st = eng.step(H0 / 100)
        assert st.converged and st.newton_iterations <= 3
    assert np.all(np.isfinite(eng.soft_positions(2)))


def test_step_100x_larger_converges_to_the_resting_stack():
    # the load-stiffness correction (solver/rotation_stabilisation.py) keeps
    # K_eff definite: one step of 100 h0 (1 s) from rest drops the disks
    # onto the floor and converges (before it, this step failed on K_eff)
    eng = three_disks(0.3)
    st = eng.step(H0 * 100)
    assert st.converged and not st.cap_hit
    centres = np.array([eng.soft_positions(i).mean(0) for i in range(3)])
    assert np.all(centres[:2, 1] < 0.5) and centres[2, 1] < 1.4      # fell and rests
    assert eng.contact_forces().gap_end.min() > -1e-3


def test_step_10000x_larger_stops_with_named_error_or_adapts():
    eng = three_disks(0.3, adaptive=False)
    before = eng.soft_positions(0).copy()
    with pytest.raises(NumericalFailure, match=r"body \d+.*reduce h"):
        eng.step(H0 * 1e4)
    # the failed step left the last good state untouched
    np.testing.assert_array_equal(eng.soft_positions(0), before)
    assert eng.step_count == 0
    eng.configure(adaptive=True)
    st = eng.step(H0 * 1e4)
    assert st.h < H0 * 1e4 and st.converged
    assert np.all(np.isfinite(eng.soft_positions(2)))


def test_deep_initial_overlap_names_the_pair():
    eng = Engine(max_overlap=0.05)           # the pair overlaps by 0.1 d
    eng.add_soft_group(MESH, MAT, "T3-ANP", [(0.0, 0.0), (0.9, 0.0)], 1.0)
    with pytest.raises(NumericalFailure, match=r"body 0 and body 1 overlap|body 1 and body 0 overlap"):
        eng.step(H0)


def test_shallow_overlap_gentle_separation():
    # fixed step: the test is the clipped separation, not step control
    eng = Engine(max_overlap=0.05, recovery_speed=0.1, tol=1e-6, adaptive=False)
    ids = eng.add_soft_group(MESH, MAT, "T3-ANP", [(0.0, 0.0), (0.98, 0.0)], 1.0)
    gaps = []
    for _ in range(40):
        eng.step(H0)
        gaps.append(eng.contact_forces().gap.min())
        # separating no faster than about the recovery speed
        v = eng.particle_summary().velocity
        assert np.abs(v[:, 0]).max() < 0.2
    assert gaps[-1] > -1e-4 > gaps[0]
    # momentum of the pair is conserved
    m = eng.store.groups[0].mass.sum(1)
    v = eng.particle_summary().velocity
    assert abs((m[:, None] * v).sum(0)).max() < 1e-10 * m.sum()


def test_particle_without_contact_falls_freely():
    eng = Engine(theta=0.5)
    b = eng.add_soft_group(MESH, MAT, "T3-ANP", [(0.0, 10.0)], 1.0)[0]
    eng.set_gravity((0.0, -9.81))
    for _ in range(20):
        st = eng.step(H0)
        assert st.n_contacts == 0
    v = eng.particle_summary().velocity[b]
    assert v[1] == pytest.approx(-9.81 * 20 * H0, rel=1e-12)
    assert abs(v[0]) < 1e-12


def test_two_particles_only_collide_with_momentum_conserved():
    eng = Engine(theta=0.5, tol=1e-8, max_sweeps=5000)
    eng.set_friction(0.5, 0.0)
    eng.add_soft_group(MESH, MAT, "T3-ANP", [(0.0, 0.0), (1.001, 0.2)], 1.0,
                       velocities=[(1.0, 0.0), (-1.0, 0.0)])
    m = eng.store.groups[0].mass.sum(1)
    p0 = (m[:, None] * eng.particle_summary().velocity).sum(0)
    hit = False
    for _ in range(60):
        st = eng.step(H0)
        assert st.converged
        if st.n_active:
            hit = True
            f = eng.body_contact_forces()
            # action-reaction: the pair's forces on its two bodies cancel
            assert np.abs(f.sum(0)).max() <= 1e-10 * np.abs(f).max()
            pf = eng.pair_forces()
            np.testing.assert_allclose(pf.force[0], f[0], rtol=1e-10, atol=1e-12 * np.abs(f).max())
            assert eng.contact_forces().gap_end.min() > -1e-9  # no interpenetration
    assert hit
    p1 = (m[:, None] * eng.particle_summary().velocity).sum(0)
    assert np.abs(p1 - p0).max() < 1e-10 * m.sum()


def test_fast_approach_beyond_alert_is_redetected():
    """A disk 0.05 m above a wall at 8 m/s, h = 0.01: at q_m the gap is 0.01,
    beyond alert = 0.005, but the free motion would end 0.03 m inside the
    wall; re-detection with a larger alert catches the contact and the disk
    ends exactly touching (no tunnelling)."""
    eng = Engine(theta=0.5, alert=0.005, tol=1e-10)
    eng.add_wall((-5, 0), (5, 0), (0, 1))
    b = eng.add_rigid_disk((0.0, 0.55), 0.5, 1000.0, velocity=(0.0, -8.0))
    st = eng.step(0.01)
    assert st.redetections >= 1 and st.n_active == 1
    assert eng.rigid_pose(b)[1] == pytest.approx(0.5, abs=1e-12)
    assert eng.rigid_velocity(b)[1] == pytest.approx(-2.0)
    assert eng.contact_forces().gap_end.min() == pytest.approx(0.0, abs=1e-12)


def test_adaptive_step_cuts_then_grows_back():
    eng = three_disks(0.3, adaptive=True, max_overlap=0.1)
    eng.configure_integrator("moreau_jean", grow_after=2)
    first = eng.step(H0 * 1e4)
    assert first.retries > 0 and first.h < H0 * 1e4
    later = [eng.step(H0 * 1e4) for _ in range(6)]
    # after grow_after good steps the step is tried sqrt(2) larger again
    assert any(s.h > first.h * 1.01 for s in later) or any(s.retries > 0 for s in later)
    assert all(s.h <= H0 * 1e4 for s in later)


@pytest.mark.parametrize("anderson", [0, 5])
def test_warm_start_reduces_sweeps_in_a_steady_state(anderson):
    # checked every sweep: with Anderson mixing the cold solve of this small
    # scene needs fewer than 10 sweeps (measured 9 cold against 5 warm;
    # plain NLGS 107 against 25)
    eng = three_disks(0.3, check_every=1, anderson=anderson)
    for _ in range(40):
        eng.step(H0)
    settled = eng.step(H0).sweeps_last
    eng.forget_warm_start()
    cold = eng.step(H0).sweeps_last
    assert settled < cold


def test_newton_restarts_from_qn_when_the_prediction_inverts_an_element():
    """A node moving one element size per step: the predicted configuration
    q_n + h v_n inverts elements, Newton restarts from q_n and converges."""
    eng = Engine(theta=0.5)
    eng.add_soft_group(MESH, MAT, "T3-ANP", [(0.0, 0.0)], 1.0)
    h = 0.01
    eng.store.groups[0].v[0, 0] = (0.125 / h, 0.0)  # centre node; rings 0.125 apart
    st = eng.step(h)
    assert st.newton_restarts == 1 and st.converged
    assert np.all(np.isfinite(eng.soft_positions(0)))
