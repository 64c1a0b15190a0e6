"""Patch tests, rigid-rotation objectivity, masses, and numba-vs-numpy agreement.

Reference: REFERENCE.md §B (neo-Hookean stress sigma = (mu/J)(B - I) +
(lambda ln J / J) I); an affine displacement is in every element's space,
so it is reproduced to round-off by T3, T3-ANP, T3-ES (a smoothed gradient of
an affine field is that field's) and (isoparametric) T6.
"""

import numpy as np
import pytest

from deckrun.fem import (Material, consistent_mass, element_fields,
                         internal_force_and_tangent, lumped_mass, strain_energy)
from deckrun.fem import reference
from deckrun.fem.elements import formulation_data
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T3-ES", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]


def distorted_patch(element_type, seed=7):
    """3x3 patch, interior nodes moved by up to 30 % of the cell; for T6 the
    interior mid-side nodes are moved too (curved isoparametric edges)."""
    m = unit_square(3, element_type=element_type, perturb=0.3, seed=seed)
    if element_type == "T6":
        rng = np.random.default_rng(seed + 1)
        inner = np.setdiff1d(np.arange(16, m.nodes.shape[0]), m.sides["boundary"])
        m.nodes[inner] += 0.03 * rng.uniform(-1, 1, (inner.size, 2))
    return m


def cauchy_exact(mat, F):
    J = np.linalg.det(F)
    s = np.zeros((3, 3))
    if mat.model == "neohookean":
        s[:2, :2] = mat.mu / J * (F @ F.T - np.eye(2))
        s += mat.lam * np.log(J) / J * np.eye(3)
    else:
        eps = 0.5 * (F + F.T) - np.eye(2)
        s[:2, :2] = 2 * mat.mu * eps
        s += mat.lam * np.trace(eps) * np.eye(3)
    return s


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("kind", ["linear", "neohookean"])
def test_affine_patch_reproduced(form, et, kind):
    m = distorted_patch(et)
    mat = Material(kind, 1.0, 0.495, 1.0)
    A = np.array([[0.8, 0.3], [-0.1, 1.1]])          # J = 0.91, with shear
    c = np.array([0.05, -0.02])
    u_aff = m.nodes @ (A - np.eye(2)).T + c
    bnd = m.sides["boundary"]
    fixed = np.concatenate([2 * bnd, 2 * bnd + 1])
    vals = np.concatenate([u_aff[bnd, 0], u_aff[bnd, 1]])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed, fixed_values=vals,
                     n_steps=2)
    # 1e-10: Newton is converged to rtol 1e-10 on O(1) forces and the
    # stiffness is O(lambda) ~ 33, so the displacement error is ~1e-12.
    assert np.abs(r.u - u_aff).max() < 1e-10
    fl = element_fields(form, mat, m.nodes, m.elements, r.u[None])
    s_ex = cauchy_exact(mat, A)
    assert np.abs(fl["cauchy"][0] - s_ex).max() < 1e-10 * np.abs(s_ex).max() * 100
    assert np.allclose(fl["J"], np.linalg.det(A) if kind == "neohookean" else np.trace(A) - 1,
                       atol=1e-10)


@pytest.mark.parametrize("form,et", FORMS)
def test_rigid_rotation_is_stress_free(form, et):
    m = distorted_patch(et)
    mat = Material("neohookean", 1.0, 0.4999, 1.0)
    a = np.pi / 3                                      # 60 degrees
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    u = m.nodes @ (R - np.eye(2)).T + np.array([0.3, -0.7])
    f, K = internal_force_and_tangent(form, mat, m.nodes, m.elements, u[None])
    # reference force: that of a 1 % stretch (E * strain * side length)
    f_ref, _ = internal_force_and_tangent(form, mat, m.nodes, m.elements,
                                          (0.01 * m.nodes)[None], need_tangent=False)
    assert np.abs(f).max() < 1e-12 * np.abs(f_ref).max()
    fl = element_fields(form, mat, m.nodes, m.elements, u[None])
    # relative to the P-wave modulus lambda + 2 mu (the stress of a unit
    # strain): round-off in J (~1e-16) is amplified by lambda ~ 1.7e3 E
    modulus = mat.lam + 2 * mat.mu
    assert np.abs(fl["cauchy"]).max() < 1e-12 * modulus
    assert abs(strain_energy(form, mat, m.nodes, m.elements, u[None])[0]) < 1e-12 * modulus
    assert np.abs(K[0] - K[0].T).max() < 1e-12 * np.abs(K[0]).max()


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("kind", ["linear", "neohookean"])
def test_kernel_matches_numpy_reference(form, et, kind):
    """The batched numba kernel agrees with the independent numpy version for
    B = 3 bodies of different size/orientation (round-off, 1e-12 relative)."""
    m = unit_square(3, element_type=et, perturb=0.25, seed=2)
    mat = Material(kind, 2.0, 0.45, 1.0)
    rng = np.random.default_rng(5)
    Xs, us = [], []
    for b in range(3):
        ang = 0.7 * b
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        X = (0.5 + b) * m.nodes @ R.T + b
        Xs.append(X)
        us.append(X @ np.array([[-0.15, 0.1], [0.05, 0.08]]).T * (b + 1) / 3
                  + 0.02 * (0.5 + b) * rng.standard_normal(X.shape))
    X, u = np.array(Xs), np.array(us)
    f, K = internal_force_and_tangent(form, mat, X, m.elements, u)
    W = strain_energy(form, mat, X, m.elements, u)
    fd = formulation_data(form)
    for b in range(3):
        We, fr, Kr = reference.energy_force_tangent(fd, kind, mat.mu, mat.lam, X[b], m.elements, u[b])
        assert abs(W[b] - We) <= 1e-12 * abs(We)
        assert np.abs(f[b] - fr).max() <= 1e-12 * np.abs(fr).max()
        assert np.abs(K[b] - Kr).max() <= 1e-12 * np.abs(Kr).max()


@pytest.mark.parametrize("form,et", FORMS)
def test_masses(form, et):
    m = unit_square(2, element_type=et, perturb=0.2, seed=1, size=(2.0, 1.5))
    rho = 3.0
    area = 3.0
    lm = lumped_mass(form, m.nodes, m.elements, rho)
    M = consistent_mass(form, m.nodes, m.elements, rho)
    assert np.all(lm > 0)                  # HRZ: no zero corner masses for T6
    assert abs(lm.sum() - rho * area) < 1e-12
    ones_x = np.zeros(2 * m.nodes.shape[0])
    ones_x[0::2] = 1.0
    assert abs(ones_x @ M @ ones_x - rho * area) < 1e-12
    assert np.abs(M - M.T).max() == 0.0
    if et == "T6":
        # straight single element: HRZ gives corners 3/57, mid-sides 16/57
        X = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0.5]], float)
        lm1 = lumped_mass("T6", X, np.arange(6)[None], 1.0)
        assert np.allclose(lm1 / 0.5, [3 / 57] * 3 + [16 / 57] * 3, rtol=1e-12)


def test_material_validation():
    with pytest.raises(ValueError, match="Poisson"):
        Material("neohookean", 1.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="Young"):
        Material("linear", 0.0, 0.3, 1.0)
    with pytest.raises(ValueError, match="density"):
        Material("linear", 1.0, 0.3, -1.0)
    with pytest.raises(ValueError, match="model"):
        Material("mooney", 1.0, 0.3, 1.0)
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    # REFERENCE §D: mu = 0.334448, lambda = 33.1104
    assert abs(mat.mu - 0.334448) < 5e-7 and abs(mat.lam - 33.1104) < 5e-5
