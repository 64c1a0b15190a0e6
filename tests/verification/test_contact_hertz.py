"""2D Hertz: a soft disk (linear, nu = 0.3) pressed on a rigid frictionless
wall (REFERENCE.md §B "2D Hertz"; the §D table is for nu = 0.495, here the
same formula at nu = 0.3): half-width b and peak pressure p_0 within 5 %.

The load is the disk's weight (a body force of total F); for b << R the
contact width depends only on F, R and E* (Johnson ch. 4).  theta = 1 with
h far above the disk's period reaches the static state in a few steps.
Also checked here: wall force = load, no interpenetration, and
action-reaction (body contact force + wall force = 0).
"""

import numpy as np
import pytest

from deckrun.fem.material import Material
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import graded_disk

NU = 0.3
E = 1.0
R = 0.5


def hertz(F):
    Es = E / (1 - NU ** 2)
    b = np.sqrt(4 * F * R / (np.pi * Es))
    return b, 2 * F / (np.pi * b)


@pytest.mark.parametrize("F_over_E, h_fine, fine_radius", [(1e-3, 0.003, 0.05), (1e-2, 0.006, 0.1)])
def test_hertz_half_width_and_peak_pressure(F_over_E, h_fine, fine_radius):
    mesh = graded_disk(h_fine=h_fine, h_coarse=0.08, fine_radius=fine_radius, grading=0.3)
    eng = Engine(theta=1.0, tol=1e-6, max_sweeps=20000, alert=0.05)
    eng.add_wall((-1, 0), (1, 0), (0, 1))
    eng.add_soft_group(mesh, Material("linear", E, NU, 1.0), "T3", [(0.0, R)], 1.0)
    F = F_over_E * E
    eng.set_gravity((0.0, -F / eng.store.groups[0].mass.sum()))
    for _ in range(6):
        st = eng.step(10.0)
    assert st.converged and not st.cap_hit
    cf = eng.contact_forces()
    fn, x = cf.f_n, cf.point[:, 0]
    active = fn > 0
    b_ref, p0_ref = hertz(F)
    assert active.sum() >= 10, "need >= 10 boundary nodes across the contact"
    # equilibrium and action-reaction
    assert fn.sum() == pytest.approx(F, rel=1e-4)
    assert eng.wall_normal_forces()[0] == pytest.approx(F, rel=1e-4)
    tot = eng.body_contact_forces().sum(0) + eng.wall_forces().sum(0)
    assert np.abs(tot).max() <= 1e-10 * F
    # half-width from the second moment of the pressure (b^2 / 4 for Hertz)
    b_fit = 2 * np.sqrt((fn * x ** 2).sum() / fn.sum())
    assert b_fit == pytest.approx(b_ref, rel=0.05)
    # the contact edge lies within one segment (+5 % of b) of the outermost loaded node
    xb = eng.soft_positions(0)[mesh.boundary]
    seg = np.linalg.norm(np.roll(xb, -1, 0) - xb, axis=1)
    k = cf.node_a
    assert abs(np.abs(x[active]).max() - b_ref) <= seg[k[active]].max() + 0.05 * b_ref
    # peak pressure: nodal force over tributary length at the pole
    nb = mesh.boundary.size
    trib = 0.5 * (seg[k] + seg[(k - 1) % nb])
    p0 = (fn / trib).max()
    assert p0 == pytest.approx(p0_ref, rel=0.05)
    # no interpenetration beyond 1e-6 of the diameter
    assert cf.gap_end.min() > -1e-6
    assert (eng.soft_positions(0)[:, 1] - 0.0).min() > -1e-6
