"""Energy behaviour of the theta scheme, elastic bar impact, and a stack of
three soft disks under gravity (REFERENCE.md §B "Impact", §D "Theta
method" and "Bar impact").
"""

import numpy as np
import pytest
import scipy.linalg as sl

from deckrun.contact.detection import detect_contacts
from deckrun.fem.assembly import internal_force_and_tangent
from deckrun.fem.material import Material
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import rectangle, structured_disk

LINEAR = Material("linear", 1.0, 0.3, 1.0)


def first_elastic_mode(eng):
    """(omega rad/s, mode shape (n, 2)) of the first non-rigid mode of body 0."""
    grp = eng.store.groups[0]
    _, K = internal_force_and_tangent("T3", LINEAR, grp.X, grp.elements, np.zeros_like(grp.X))
    w2, phi = sl.eigh(K[0], np.diag(np.repeat(grp.mass[0], 2)))
    return np.sqrt(w2[3]), phi[:, 3].reshape(-1, 2)


def free_disk(theta):
    eng = Engine(theta=theta)
    eng.add_soft_group(structured_disk(4), LINEAR, "T3", [(0.0, 0.0)], 1.0)
    w, phi = first_elastic_mode(eng)
    eng.store.groups[0].v[0] = 1e-3 * phi
    return eng, w


def energy(eng):
    return eng.kinetic_energy() + eng.strain_energy()


def test_theta_half_conserves_energy_of_a_vibrating_disk():
    eng, w = free_disk(0.5)
    h = 0.3 / w
    n = int(round(2 * np.pi / (w * h)))  # one period
    e0 = energy(eng)
    for _ in range(n):
        st = eng.step(h)
        assert st.n_contacts == 0
    assert abs(energy(eng) / e0 - 1.0) < 1e-8


@pytest.mark.parametrize("theta, ratio", [(1.0, 0.5), (0.55, 0.9232)])
def test_theta_dissipation_rate(theta, ratio):
    # per step on a mode: (1 + (1-theta)^2 w^2 h^2) / (1 + theta^2 w^2 h^2), here w h = 1
    eng, w = free_disk(theta)
    e0 = energy(eng)
    eng.step(1.0 / w)
    assert energy(eng) / e0 == pytest.approx(ratio, abs=1e-4)
    exact = (1 + (1 - theta) ** 2) / (1 + theta ** 2)
    assert energy(eng) / e0 == pytest.approx(exact, rel=1e-10)


def test_elastic_bar_impact():
    """nu = 0 bar (length L, height H) hits a rigid wall at v0: contact lasts
    2L/c, mean force rho c v0 H, no energy gain."""
    L, H, v0 = 1.0, 0.05, 0.01
    rho = E = 1.0
    c = np.sqrt(E / rho)
    eng = Engine(theta=0.5, tol=1e-8, max_sweeps=5000, alert=0.01)
    eng.add_wall((0, 1), (0, -1), (1, 0))
    eng.add_soft_group(rectangle(40, 2, L, H), Material("linear", E, 0.0, rho), "T3",
                       [(L / 2, 0)], 1.0, velocities=[(-v0, 0)])
    e0 = energy(eng)
    h = 0.01
    force, emax = [], e0
    for _ in range(300):
        st = eng.step(h)
        assert st.converged
        force.append(eng.wall_normal_forces()[0])
        emax = max(emax, energy(eng))
        assert eng.contact_forces().gap_end.min() > -1e-9
    force = np.array(force)
    on = np.flatnonzero(force > 0)
    duration = (on[-1] - on[0] + 1) * h
    assert duration == pytest.approx(2 * L / c, rel=0.03)
    assert force[on].mean() == pytest.approx(rho * c * v0 * H, rel=0.03)
    # impulse = change of momentum: the bar leaves at most at v0
    assert force.sum() * h == pytest.approx(rho * L * H * v0 * 2, rel=0.03)
    assert emax <= e0 * (1 + 1e-8)  # no energy gain
    assert energy(eng) > 0.95 * e0  # and little numerical loss


def test_stack_of_three_soft_disks_on_a_wall():
    """Static stack: bottom wall force = total weight within solver tolerance,
    action-reaction to 1e-10, no interpenetration."""
    mesh = structured_disk(4)
    # linear: with h far above the period a neo-Hookean K_eff = M + (theta h)^2 K_t
    # loses definiteness (compressive prestress makes K_t's rotation mode
    # negative); quasi-static stepping needs an objective-free linear law here
    mat = LINEAR
    eng = Engine(theta=1.0, tol=1e-6, max_sweeps=20000, alert=0.05)
    eng.add_wall((-2, 0), (2, 0), (0, 1))
    eng.add_wall((0.51, -1), (0.51, 4), (-1, 0))
    eng.add_wall((-0.51, 4), (-0.51, -1), (1, 0))
    eng.set_friction(0.3, 0.0)
    eng.add_soft_group(mesh, mat, "T3-ANP", [(0, 0.5), (0, 1.5), (0, 2.5)], 1.0)
    g = 1e-3
    eng.set_gravity((0, -g))
    weight = eng.store.groups[0].mass.sum() * g
    for _ in range(12):
        st = eng.step(10.0)
        assert st.converged and not st.cap_hit
    assert eng.wall_normal_forces()[0] == pytest.approx(weight, rel=1e-4)
    # global action-reaction: contact forces on bodies and walls sum to zero
    tot = eng.body_contact_forces().sum(0) + eng.wall_forces().sum(0)
    assert np.abs(tot).max() <= 1e-10 * weight
    # each disk: contact forces balance its weight
    fb = eng.body_contact_forces()
    per = eng.store.groups[0].mass.sum(1) * g
    np.testing.assert_allclose(fb[:, 1], per, rtol=1e-4)
    # pair forces are sums of nodal forces; disk 1 - disk 2 carries one weight
    pf = eng.pair_forces()
    k = np.flatnonzero((pf.first == 1) & (pf.second == 2))[0]
    assert pf.force[k, 1] == pytest.approx(-per[2], rel=1e-4)
    # no interpenetration at the final configuration
    final = detect_contacts(eng.store.snapshot(0.05))
    assert final.gap.min() > -1e-5
