"""Pure bending of a plane-strain beam (small strain, linear material):
the linear triangle's excess bending stiffness, and how much of it the
edge-smoothed shear of T3-ES removes.

A beam 0 < x < L = 4, |y| < H/2 = 1/2: u_x = 0 on the left end, u_x =
-theta y on the right end (u_y free on both ends, one node pinned at the
left end's mid-height). The elasticity solution is pure bending,
u_x = -k x y, u_y = k (x^2 + nu' y^2) / 2 with k = theta / L and nu' =
nu / (1 - nu), free of shear stress, so the rollers carry no tangential
force; its end moment is M = E' I theta / L, E' = E / (1 - nu^2), I = H^3 / 12
(Timoshenko & Goodier, plane strain). The moment is read from the internal
forces at the right end's nodes.
"""

import numpy as np
import pytest

from deckrun.fem import Material, internal_force_and_tangent
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import unit_square

L, H, THETA = 4.0, 1.0, 1e-3


def moment_error(form: str, nx: int, ny: int, nu: float) -> float:
    """M_h / M - 1 of formulation ``form`` on an nx x ny cell mesh of the beam."""
    m = unit_square(nx, ny, element_type="T6" if form.startswith("T6") else "T3", size=(L, H))
    X = m.nodes - np.array([0.0, H / 2])
    mat = Material("linear", 1.0, nu, 1.0)
    left, right = m.sides["left"], m.sides["right"]
    pin = left[np.argmin(np.abs(X[left, 1]))]
    fixed = np.concatenate([2 * left, 2 * right, [2 * pin + 1]])
    values = np.concatenate([np.zeros(left.size), -THETA * X[right, 1], [0.0]])
    r = solve_static(form, mat, X, m.elements, fixed_dofs=fixed, fixed_values=values,
                     follower=False)
    f, _ = internal_force_and_tangent(form, mat, X[None], m.elements, r.u[None],
                                      need_tangent=False)
    M = -np.sum(f[0].reshape(-1, 2)[right, 0] * X[right, 1])
    return M / (H ** 3 / 12 / (1 - nu ** 2) * THETA / L) - 1


@pytest.mark.parametrize("nu", [0.3, 0.495])
def test_edge_smoothing_halves_the_linear_triangles_bending_error(nu):
    coarse, fine = moment_error("T3-ES", 16, 4, nu), moment_error("T3-ES", 32, 8, nu)
    # too stiff, converging as h^2 (measured 4.3-4.4x per halving)
    assert 0 < fine < coarse and coarse / fine > 3.5
    # measured: 1.0 % (nu 0.3) and 1.3 % (0.495) on 32 x 8 cells
    assert fine < 0.02
    # measured: 0.39x (nu 0.3) and 0.51x (0.495) T3-ANP's error on the same mesh
    assert fine < 0.6 * moment_error("T3-ANP", 32, 8, nu)
