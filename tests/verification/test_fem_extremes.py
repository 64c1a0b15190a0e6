"""Near-incompressible extremes and element inversion.

nu = 0.499 and 0.4999: oedometric compression to J = 0.5 and equibiaxial
follower pressure down to J = 0.5 (REFERENCE §D closed form) converge on
distorted meshes for every formulation.  (Strongly inhomogeneous states
at J ~ 0.5 and nu >= 0.499 need pressure gradients ~ lambda / L that
P0 / nodal pressures resolve only on fine meshes: see docs/validation.md.)  A single element driven through inversion raises a
NumericalFailure that names it, and nothing returned holds a NaN.
"""

import numpy as np
import pytest

from deckrun.errors import NumericalFailure
from deckrun.fem import (ElementInversion, Material, element_fields, element_jacobians,
                         internal_force_and_tangent, lumped_mass, strain_energy)
from deckrun.fem.statics import solve_static
from deckrun.testing.theta_step import theta_step
from deckrun.testing.meshes import unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("nu", [0.499, 0.4999])
def test_confined_compression_to_half_volume(form, et, nu):
    """Oedometric compression l1 = 0.5 (rollers on three sides, the top
    pushed down) on a distorted mesh: J = 0.5 in every element, the stress
    matches the closed form (P_22 = mu (l - 1/l) + lambda ln l / l)."""
    mat = Material("neohookean", 1.0, nu, 1.0)
    m = unit_square(4 if et == "T3" else 2, element_type=et, perturb=0.3, seed=11)
    X = m.nodes
    left, right, bottom, top = (m.sides[s] for s in ("left", "right", "bottom", "top"))
    fixed = np.concatenate([2 * left, 2 * right, 2 * bottom + 1, 2 * top + 1])
    vals = np.concatenate([0 * left, 0 * right, 0 * bottom, -0.5 + 0 * top])
    r = solve_static(form, mat, X, m.elements, fixed_dofs=fixed, fixed_values=vals, n_steps=5)
    assert np.all(np.isfinite(r.u))
    fl = element_fields(form, mat, X, m.elements, r.u[None])
    # homogeneous: Newton tolerance on forces O(lambda); 1e-9 on J ~ 0.5
    assert np.abs(fl["J"] - 0.5).max() < 1e-9
    l = 0.5
    P22 = mat.mu * (l - 1 / l) + mat.lam * np.log(l) / l
    # sigma_22 = P_22 (F_11 = 1); relative 1e-9 of |P22| ~ 1.4 lambda
    assert np.abs(fl["cauchy"][0, :, 1, 1] - P22).max() < 1e-9 * abs(P22)
    assert r.iterations < 60


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("nu", [0.499, 0.4999])
def test_equibiaxial_pressure_to_half_volume(form, et, nu):
    mat = Material("neohookean", 1.0, nu, 1.0)
    J_target = 0.5
    P = -(mat.mu * (J_target - 1) + mat.lam * np.log(J_target)) / J_target   # ~ 1.4 lambda
    m = unit_square(2, element_type=et, perturb=0.2, seed=12)
    fixed = np.concatenate([2 * m.sides["left"], 2 * m.sides["bottom"] + 1])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed,
                     pressure=[(m.sides["right"], P), (m.sides["top"], P)], n_steps=4)
    fl = element_fields(form, mat, m.nodes, m.elements, r.u[None])
    assert np.abs(fl["J"] - J_target).max() < 1e-9


def test_single_element_inversion_is_named():
    mat = Material("neohookean", 1.0, 0.3, 1.0)
    m = unit_square(1)                           # two triangles
    X, el = m.nodes, m.elements
    # node 2 = (0, 1) belongs only to element 1: push it across the diagonal
    assert [e for e in range(2) if 2 in el[e]] == [1]
    u = np.zeros_like(X)
    u[2] = (0.8, -0.9)
    with pytest.raises(ElementInversion) as info:
        internal_force_and_tangent("T3", mat, X, el, u[None])
    assert info.value.element == 1 and info.value.body == 0 and info.value.J <= 0
    assert "element 1" in str(info.value) and isinstance(info.value, NumericalFailure)
    with pytest.raises(ElementInversion, match="element 1"):
        strain_energy("T3", mat, X, el, u[None])
    # driven there by prescribed displacements: the static Newton stops
    fixed = np.arange(8)
    with pytest.raises(NumericalFailure, match="element 1") as info:
        solve_static("T3", mat, X, el, fixed_dofs=fixed, fixed_values=u.ravel(), n_steps=1)
    assert np.all(np.isfinite(info.value.state))
    assert element_jacobians("T3", X, el, info.value.state[None]).min() > 0
    # a batch: the failure names the body too
    ub = np.zeros((3,) + X.shape)
    ub[2] = u
    with pytest.raises(ElementInversion, match="body 2: element 1"):
        internal_force_and_tangent("T3", mat, X, el, ub)


def test_theta_step_toward_inversion_never_nan():
    """A T6 element thrown at high speed toward collapse: either the step
    converges with every J > 0 (the neo-Hookean energy is a barrier at
    J -> 0) or it raises a NumericalFailure; never a NaN state."""
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    X = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0.5]], float)
    el = np.arange(6)[None]
    mass = lumped_mass("T6", X, el, mat.density)
    v = np.zeros_like(X)
    v[2] = (0.0, -50.0)                            # apex toward the base
    fixed = np.array([0, 1, 2, 3])                  # base corners pinned
    try:
        res = theta_step("T6", mat, X, el, mass, np.zeros_like(X), v, h=0.05, theta=0.5,
                         fixed_dofs=fixed, max_iter=40)
    except NumericalFailure as exc:
        q, vv = exc.state
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(vv))
    else:
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.v))
        assert element_jacobians("T6", X, el, res.q[None]).min() > 0
