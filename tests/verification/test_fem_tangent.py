"""Consistent tangent = central finite difference of the internal force, and
internal force = finite difference of the strain energy, at a strongly
deformed state (J ~ 0.7) for every element and material."""

import numpy as np
import pytest

from deckrun.fem import Material, element_jacobians, internal_force_and_tangent, strain_energy
from deckrun.testing.meshes import unit_square

FORMS = [("T3", "T3"), ("T3-ANP", "T3"), ("T3-ES", "T3"), ("T6", "T6"), ("T6-ANP", "T6")]


def deformed_state(et):
    m = unit_square(2, element_type=et, perturb=0.25, seed=4)
    X = m.nodes
    A = np.array([[0.75, 0.2], [0.05, 0.95]])          # det 0.7025
    u = X @ (A - np.eye(2)).T + 0.02 * np.column_stack(
        [np.sin(3 * X[:, 1] + 1), np.cos(2 * X[:, 0])])
    return m, u


@pytest.mark.parametrize("form,et", FORMS)
@pytest.mark.parametrize("kind,nu", [("linear", 0.3), ("neohookean", 0.3),
                                     ("neohookean", 0.4999), ("linear", 0.4999)])
def test_tangent_is_derivative_of_force(form, et, kind, nu):
    m, u = deformed_state(et)
    J = element_jacobians(form, m.nodes, m.elements, u[None])
    assert 0.6 < J.min() and J.max() < 0.8           # strongly compressed
    mat = Material(kind, 1.0, nu, 1.0)
    f0, K = internal_force_and_tangent(form, mat, m.nodes, m.elements, u[None])
    K = K[0]
    ndof = K.shape[0]
    h = 1e-6      # central differences: truncation ~h^2 |f'''| ~ 1e-12, round-off ~1e-16 |f|/h
    Kfd = np.empty_like(K)
    Wfd = np.empty(ndof)
    ub = np.empty((2, 1) + u.shape)
    for j in range(ndof):
        ub[:] = u
        ub[0, 0].reshape(-1)[j] += h
        ub[1, 0].reshape(-1)[j] -= h
        fp, _ = internal_force_and_tangent(form, mat, m.nodes, m.elements, ub[:, 0],
                                           need_tangent=False)
        Kfd[:, j] = (fp[0] - fp[1]) / (2 * h)
        W = strain_energy(form, mat, m.nodes, m.elements, ub[:, 0])
        Wfd[j] = (W[0] - W[1]) / (2 * h)
    # 1e-6 relative (the brief's bound); observed ~1e-10
    assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(K).max()
    assert np.abs(f0[0] - Wfd).max() <= 1e-6 * np.abs(f0[0]).max()
    assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
