"""Confined block under its own weight (oedometer), linear, small strain:
a volumetric-dominated inhomogeneous state with a linear pressure profile.

Closed form (rollers on the sides and the bottom, top free, body force b
downward, height H = 1): u_y(top) = -b H^2 / (2 (lambda + 2 mu)).  T3 and
T3-ANP (continuous nodal pressure) represent the linear pressure exactly up
to quadrature of the load, and so does T6-ANP (P2 displacement with a
continuous piecewise-linear dilatation, Taylor-Hood's pressure space) up
to its h^3 interpolation of the quadratic u_y; T6 with P2/P0 has a piecewise-constant pressure,
so the unbalanced part of the weight (~ b h) is carried by the shear
stiffness: an error ~ (lambda / mu) (h / H)^2 of the (tiny) volumetric
displacement that converges as h^2 but is large at nu -> 0.5 on coarse
meshes.  Measured and documented in docs/validation.md.
"""

import numpy as np
import pytest

from deckrun.fem import Material
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import unit_square


def top_error(form, nu, N):
    et = "T6" if form.startswith("T6") else "T3"
    mat = Material("linear", 1.0, nu, 1.0)
    m = unit_square(N, element_type=et)
    fixed = np.concatenate([2 * m.sides["left"], 2 * m.sides["right"], 2 * m.sides["bottom"] + 1])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed, body_force=(0.0, -3.0))
    exact = -3.0 / (2 * (mat.lam + 2 * mat.mu))
    return r.u[m.sides["top"], 1].mean() / exact - 1


@pytest.mark.parametrize("nu", [0.3, 0.495, 0.4999])
@pytest.mark.parametrize("form", ["T3", "T3-ANP"])
def test_linear_elements_carry_the_hydrostatic_gradient(form, nu):
    # measured <= 2.5e-4 at N = 8 (load quadrature / interpolation of the
    # quadratic u_y by linear elements); 1e-3 leaves margin
    assert abs(top_error(form, nu, 8)) < 1e-3


@pytest.mark.parametrize("nu,max_err_n8", [(0.3, 1e-3), (0.495, 3e-2)])
def test_t6_p2p0_pressure_gradient_error_converges(nu, max_err_n8):
    e4, e8 = abs(top_error("T6", nu, 4)), abs(top_error("T6", nu, 8))
    # measured nu = 0.495: 7.4e-2 (N = 4) -> 1.3e-2 (N = 8), order ~2.5
    assert e8 < max_err_n8
    assert e4 / e8 > 3.5


@pytest.mark.parametrize("nu", [0.3, 0.495, 0.4999])
def test_t6_anp_carries_the_gradient_within_one_percent(nu):
    # issue 10 item 1: the accurate element within 1 % at nu = 0.4999.
    # measured N = 4: -1.9e-4 / -9.7e-4 / -1.0e-3 (nu 0.3 / 0.495 / 0.4999),
    # N = 8: -2.5e-5 / -1.3e-4 / -1.4e-4 (order ~2.9); P2/P0 at N = 8 and
    # nu = 0.4999 is 65 % off
    e4, e8 = abs(top_error("T6-ANP", nu, 4)), abs(top_error("T6-ANP", nu, 8))
    assert e4 < 1e-2 and e8 < 1e-3
    assert e4 / e8 > 4.0


@pytest.mark.parametrize("form", ["T3-ANP", "T6-ANP"])
def test_element_stress_carries_the_gradient(form):
    # the dumps' stress (element_fields) uses the formulation's own volumetric
    # field: sigma_yy = -b (H - y) at the element centroids, nu = 0.4999;
    # measured max error / b H: T3-ANP 8e-6, T6-ANP 3e-6 (P2/P0: 1e-2)
    from deckrun.fem.assembly import element_fields
    et = "T6" if form.startswith("T6") else "T3"
    mat = Material("linear", 1.0, 0.4999, 1.0)
    m = unit_square(8 if et == "T6" else 16, element_type=et)
    fixed = np.concatenate([2 * m.sides["left"], 2 * m.sides["right"], 2 * m.sides["bottom"] + 1])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed, body_force=(0.0, -3.0))
    syy = element_fields(form, mat, m.nodes, m.elements, r.u[None])["cauchy"][0, :, 1, 1]
    y = m.nodes[m.elements[:, :3]].mean(axis=1)[:, 1]
    assert np.abs(syy + 3.0 * (1.0 - y)).max() < 1e-4 * 3.0
