"""The product's Moreau–Jean theta step on one body without contacts
(REFERENCE.md §D), driven through :class:`deckrun.solver.engine.Engine`:

* energy ratio per step on a linear mode, (1 + (1-theta)^2 w^2 h^2) /
  (1 + theta^2 w^2 h^2), for every formulation;
* the modal coordinate against the closed-form discrete solution of the
  scalar scheme, and second-order convergence at theta = 1/2 (first order
  at theta = 1);
* linear momentum of a free neo-Hookean body, and a quadratic Newton.

The engine lumps the mass of every formulation (T6 included) and has no
prescribed displacements, so the modes are those of a free body under the
lumped mass: its first three are rigid (w = 0), the fourth is the first
elastic one. On a linear material the lumped system decouples exactly into
its modes, each stepped by the scalar theta scheme on y'' = -w^2 y, which
is what makes the closed forms below exact rather than asymptotic.
"""

import numpy as np
import pytest
from scipy.linalg import eigh

from deckrun.fem import Material, internal_force_and_tangent
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import structured_disk, unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]
LINEAR = Material("linear", 1.0, 0.3, 2.0)

#: Newton tolerance of these engines. The product's default (1e-4 relative
#: residual) suits contact runs; the closed forms below are checked to 1e-9,
#: so Newton must be converged well below that (a linear problem converges in
#: one iteration whatever the tolerance; the neo-Hookean body needs a few).
NEWTON_TOL = 1e-11


def vibrating_body(mesh, formulation, theta, material=LINEAR):
    """An engine with one free soft body (d = 1 at the origin) and the first
    elastic mode of its lumped system: (engine, omega rad/s, mode (n, 2),
    lumped mass matrix diagonal (2n,)). The mode is M-orthonormal."""
    eng = Engine(theta=theta, adaptive=False, newton_tol=NEWTON_TOL)
    eng.add_soft_group(mesh, material, formulation, [(0.0, 0.0)], 1.0)
    grp = eng.store.groups[0]
    _, K = internal_force_and_tangent(formulation, material, grp.X, grp.elements,
                                      np.zeros_like(grp.X))
    m = np.repeat(grp.mass[0], 2)
    w2, modes = eigh(K[0], np.diag(m))
    # three rigid modes (w^2 ~ roundoff), then the first elastic one
    assert np.all(np.abs(w2[:3]) < 1e-8 * w2[3]) and w2[3] > 0
    return eng, float(np.sqrt(w2[3])), modes[:, 3].reshape(-1, 2), m


def energy(eng):
    return eng.kinetic_energy() + eng.strain_energy()


def energy_ratio(theta, wh):
    """Closed-form energy ratio of one theta step on a linear mode."""
    return (1 + (1 - theta) ** 2 * wh ** 2) / (1 + theta ** 2 * wh ** 2)


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("theta,expected", [(0.5, 1.0), (0.55, 0.9232), (1.0, 0.5)])
def test_energy_ratio_on_a_mode(form, et, theta, expected):
    mesh = unit_square(2, element_type=et, perturb=0.2, seed=3)
    eng, w, mode, _ = vibrating_body(mesh, form, theta)
    eng.store.groups[0].v[0] = 1e-2 * mode
    e0 = energy(eng)
    st = eng.step(1.0 / w)                             # w h = 1
    assert st.n_contacts == 0
    exact = energy_ratio(theta, 1.0)
    # linear problem: exact up to the Newton tolerance and roundoff (1e-9)
    assert abs(energy(eng) / e0 - exact) < 1e-9
    assert abs(exact - expected) < 5e-5               # §D values (4 digits)
    assert st.newton_iterations <= 2                  # linear: one Newton step


def test_modal_coordinate_follows_the_discrete_closed_form():
    """From a = 0, a' = 1 the scalar theta = 1/2 scheme keeps the energy and
    advances the phase by 2 atan(w h / 2) a step: a_k = sin(k phi) / w."""
    eng, w, mode, m = vibrating_body(structured_disk(3), "T3", 0.5)
    eng.store.groups[0].v[0] = mode
    h = 0.4 / w
    phase = 2 * np.arctan(w * h / 2)
    for k in range(1, 21):
        eng.step(h)
        a = (m * mode.ravel()) @ eng.store.groups[0].u[0].ravel()
        # exact discrete solution: Newton tolerance and roundoff only
        assert a == pytest.approx(np.sin(k * phase) / w, abs=1e-9 / w)


def scalar_theta_state(theta, wh, steps):
    """(w a, a') of the scalar theta scheme on y'' = -w^2 y after ``steps``
    steps from w a = 0, a' = 1: x_{k+1} = (I - theta wh S)^-1 (I + (1-theta) wh S) x_k,
    S the quarter turn (w a, a') -> (a', -w a)."""
    S = np.array([[0.0, 1.0], [-1.0, 0.0]])
    step = np.linalg.solve(np.eye(2) - theta * wh * S, np.eye(2) + (1 - theta) * wh * S)
    return np.linalg.matrix_power(step, steps) @ np.array([0.0, 1.0])


@pytest.mark.parametrize("theta,order", [(0.5, 2), (1.0, 1)])
def test_convergence_order(theta, order):
    """Error of the modal state at t = T/8 (T = 2 pi / w the period) from
    a = 0, a' = 1, in 8, 16 and 32 steps (w h = pi/32 .. pi/128), against the
    exact (w a, a') = (sin w t, cos w t). The engine's error equals the scalar
    scheme's (the lumped linear system decouples into its modes; 1e-6 of the
    error, which is >= 1e-5 here, covers the Newton tolerance), and each
    halving of h divides it by 2^order up to the next term of its expansion:
    measured on the scalar scheme, 3.996 then 3.999 at theta 1/2 and 1.977
    then 1.989 at theta 1, hence the bands (2.5 % below 2^order)."""
    errors = []
    for n in (8, 16, 32):
        eng, w, mode, m = vibrating_body(structured_disk(3), "T3", theta)
        eng.store.groups[0].v[0] = mode
        t_end = 2 * np.pi / w / 8
        for _ in range(n):
            eng.step(t_end / n)
        a = (m * mode.ravel()) @ eng.store.groups[0].u[0].ravel()
        v = (m * mode.ravel()) @ eng.store.groups[0].v[0].ravel()
        exact = np.array([np.sin(w * t_end), np.cos(w * t_end)])
        error = np.hypot(*(np.array([w * a, v]) - exact))
        scalar = np.hypot(*(scalar_theta_state(theta, w * t_end / n, n) - exact))
        assert error == pytest.approx(scalar, rel=1e-6)
        errors.append(error)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 0.975 * 2 ** order) & (ratios < 2 ** order)), ratios


@pytest.mark.parametrize("form,et", FORMS)
def test_free_body_momentum_and_quadratic_newton(form, et):
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    mesh = unit_square(3, element_type=et, perturb=0.2, seed=5)
    n = mesh.nodes.shape[0]
    rng = np.random.default_rng(1)
    v0 = 0.3 * rng.standard_normal((n, 2)) + (0.5, -0.2)
    eng = Engine(theta=0.5, adaptive=False, newton_tol=NEWTON_TOL)
    eng.add_soft_group(mesh, mat, form, [(0.0, 0.0)], 1.0)
    grp = eng.store.groups[0]
    grp.v[0] = v0
    mass = grp.mass[0]
    P0 = (mass[:, None] * v0).sum(axis=0)
    iters = []
    for _ in range(5):
        st = eng.step(0.05)
        iters.append(st.newton_iterations)
    v = eng.soft_velocities(0)
    # internal forces sum to zero and the lumped mass is diagonal: linear
    # momentum is conserved to the Newton tolerance (angular momentum is
    # not exactly: the theta scheme is a trapezoidal, not a midpoint, rule)
    assert np.abs((mass[:, None] * v).sum(axis=0) - P0).max() < 1e-10
    assert max(iters) <= 8 and np.all(np.isfinite(eng.soft_positions(0)))


def test_follower_pressure_load_stiffness_keeps_newton_fast():
    """A ring-like loading (pressure on the whole boundary of a square): the
    load stiffness of ``deckrun.fem.statics.applied_force`` in K_eff keeps
    Newton quadratic at a large step. The Engine has no pressure loads, so
    this one check steps the body with the single-body fixture
    :func:`deckrun.testing.theta_step.theta_step`, whose loads and internal
    forces are the product's (``deckrun.fem.statics``)."""
    from deckrun.fem import lumped_mass
    from deckrun.testing.theta_step import theta_step

    mat = Material("neohookean", 1.0, 0.45, 1.0)
    m = unit_square(3, perturb=0.2, seed=2)
    X, el = m.nodes, m.elements
    n = X.shape[0]
    loop = np.append(m.sides["boundary"], m.sides["boundary"][0])
    mass = lumped_mass("T3-ANP", X, el, 1.0)
    res = theta_step("T3-ANP", mat, X, el, mass, np.zeros((n, 2)), np.zeros((n, 2)),
                     h=0.5, theta=1.0, pressure=[(loop, 0.2)])
    assert res.iterations <= 7
    # a closed-loop pressure has no resultant: the centre of mass stays put
    assert np.abs((mass[:, None] * res.v).sum(axis=0)).max() < 1e-12
