"""Homogeneous neo-Hookean states solved with the static Newton:
plane-strain uniaxial compression (REFERENCE.md §D table) and equibiaxial
follower pressure (§D area loss), for every element formulation."""

import numpy as np
import pytest
from scipy.optimize import brentq

from deckrun.fem import Material, element_fields
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]

# REFERENCE §D, E = 1, nu = 0.495: l1 -> (l2, J, P_11, sigma_11, sigma_33)
UNIAXIAL_TABLE = {
    0.9: (1.10855, 0.99769, -0.15566, -0.14042, -0.07672),
    0.8: (1.24313, 0.99451, -0.37850, -0.30448, -0.18341),
    0.7: (1.41421, 0.98995, -0.72145, -0.51014, -0.33784),
}


def uniaxial_closed_form(mat, l1):
    mu, lam = mat.mu, mat.lam
    l2 = brentq(lambda s: mu * (s * s - 1) + lam * np.log(l1 * s), 0.5, 3.0, xtol=1e-15, rtol=1e-15)
    J = l1 * l2
    P11 = mu * (l1 ** 2 - l2 ** 2) / l1
    return l2, J, P11, P11 * l1 / J, lam * np.log(J) / J


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("l1", sorted(UNIAXIAL_TABLE))
def test_uniaxial_compression_table(form, et, l1):
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    m = unit_square(3, element_type=et, perturb=0.25, seed=3)      # distorted patch
    X = m.nodes
    left, right, bottom, top = (m.sides[s] for s in ("left", "right", "bottom", "top"))
    # x prescribed on left/right faces (frictionless grips), one y pinned,
    # top and bottom free: sigma_22 = 0
    fixed = np.concatenate([2 * left, 2 * right, [2 * bottom[0] + 1]])
    vals = np.concatenate([0 * left, (l1 - 1) * X[right, 0], [0.0]])
    r = solve_static(form, mat, X, m.elements, fixed_dofs=fixed, fixed_values=vals, n_steps=2)
    fl = element_fields(form, mat, X, m.elements, r.u[None])
    l2 = 1.0 + (r.u[top, 1] - r.u[bottom[0], 1]).mean()
    P11 = r.reaction[2 * right].sum() / 1.0              # reference face length 1
    got = np.array([l2, fl["J"].mean(), P11, fl["cauchy"][0, :, 0, 0].mean(),
                    fl["cauchy"][0, :, 2, 2].mean()])
    exact = np.array(uniaxial_closed_form(mat, l1))
    # the state is homogeneous, so every element is exact up to the Newton
    # tolerance (rtol 1e-10 on O(lambda) forces): 1e-8 leaves two digits
    assert np.abs(got - exact).max() < 1e-8
    assert np.ptp(fl["cauchy"][0, :, 0, 0]) < 1e-9 and np.abs(fl["cauchy"][0, :, 1, 1]).max() < 1e-9
    # the §D numbers are printed with 5 decimals: half a unit of the last digit
    assert np.abs(got - np.array(UNIAXIAL_TABLE[l1])).max() <= 5e-6 + 1e-12


def equibiaxial_J(mat, P):
    """Root of [mu (J - 1) + lambda ln J] / J = -P (REFERENCE §D)."""
    return brentq(lambda J: (mat.mu * (J - 1) + mat.lam * np.log(J)) / J + P, 1e-3, 1.0,
                  xtol=1e-15, rtol=1e-15)


# (nu, P/E, printed area loss %, printed decimals)
EQUIBIAXIAL = [(0.495, 0.3, 0.885, 3), (0.499, 0.3, 0.179, 3), (0.4999, 0.3, 0.018, 3),
               (0.495, 0.5, 1.46, 2)]


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("nu,P,loss,dec", EQUIBIAXIAL)
def test_equibiaxial_pressure_area_loss(form, et, nu, P, loss, dec):
    mat = Material("neohookean", 1.0, nu, 1.0)
    m = unit_square(2, element_type=et, perturb=0.25, seed=9)
    # quarter of a square: rollers on x = 0 and y = 0, follower pressure on
    # the two other faces
    fixed = np.concatenate([2 * m.sides["left"], 2 * m.sides["bottom"] + 1])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed,
                     pressure=[(m.sides["right"], P), (m.sides["top"], P)], n_steps=2)
    fl = element_fields(form, mat, m.nodes, m.elements, r.u[None])
    J_exact = equibiaxial_J(mat, P)
    # homogeneous state: Newton tolerance level; 1e-10 on J ~ 1
    assert np.abs(fl["J"] - J_exact).max() < 1e-10
    assert np.abs(fl["cauchy"][0, :, :2, :2] + P * np.eye(2)).max() < 1e-9
    area = 1.0 + np.sum(r.u[m.sides["right"], 0]) / len(m.sides["right"])
    assert abs(area ** 2 - J_exact) < 1e-10          # square stays a square
    # printed precision of §D
    assert abs(100 * (1 - J_exact) - loss) <= 0.5 * 10.0 ** -dec + 1e-12
