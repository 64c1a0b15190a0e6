"""The Newton residual's floor (moreau_jean.residual_floor, ``solver
newton_floor``): a soft body at
rest with no load -- a rattler of a packing -- must converge.

Its momentum scale is then at the roundoff of its internal force, and a
relative residual against it is roundoff over roundoff: the first soft
step of T6 packings failed on exactly that without the floor (a rattler at
7e-11 m/s). Here one free body of the 92-triangle pentagon mesh at velocities of
1e-10 m/s (random) takes one step of the packings' default size."""

import numpy as np
import pytest

from deckrun.errors import NumericalFailure
from deckrun.fem import Material
from deckrun.mesh import reference_mesh
from deckrun.solver import moreau_jean as MJ
from deckrun.solver.engine import Engine

MAT = Material("neohookean", 1e6, 0.495, 1000.0)


def step_a_rattler(form, **settings):
    mesh = reference_mesh("polygon", 5, 92, "T6" if form.startswith("T6") else "T3")
    eng = Engine(theta=0.5, tol=1e-4, adaptive=False, **settings)
    eng.add_soft_group(mesh, MAT, form, [[0.0, 0.0]], [1e-3], angles=[0.3])
    grp = eng.store.groups[0]
    grp.v = 1e-10 * np.random.default_rng(1).standard_normal(grp.v.shape)
    return eng.step(2.3e-6)


@pytest.mark.parametrize("form", ["T3-ANP", "T6", "T6-ANP"])
def test_a_body_at_rest_converges_in_one_iteration(form):
    stats = step_a_rattler(form)
    assert stats.newton_iterations == 1 and stats.newton_error <= 1e-4


def test_without_the_floor_the_t6_rattler_fails():
    # the floor is what makes it converge, not a lucky state: measured
    # without it, T6 wanders at a relative residual ~4e-4 for 20 iterations
    with pytest.raises(NumericalFailure, match="Newton did not converge"):
        step_a_rattler("T6", newton_floor=0.0)


def test_the_floor_is_far_below_a_loaded_body():
    # 1e-11 of (lambda + 2 mu) d: at the study's material (nu 0.495,
    # lambda + 2 mu = 34 E) 3.4e-5 of the force of the smallest pressure
    # reported (P/E = 1e-5 over a diameter), below newton_tol itself, so a
    # loaded body's convergence test is not loosened
    mesh = reference_mesh("polygon", 5, 92, "T3")
    eng = Engine()
    eng.add_soft_group(mesh, MAT, "T3-ANP", [[0.0, 0.0]], [1e-3])
    floor = MJ.residual_floor(eng.store.groups[0], eng.settings.newton_floor)[0]
    assert floor == pytest.approx(1e-11 * (MAT.lam + 2 * MAT.mu) * 1e-3)
    assert floor < 1e-4 * (1e-5 * MAT.E * 1e-3)
