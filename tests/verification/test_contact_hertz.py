"""2D Hertz: a soft disk (linear, nu = 0.3; T3 and T6-ANP) pressed on a rigid frictionless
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
from deckrun.testing.meshes import FixtureMesh, boundary_loop, graded_disk, to_quadratic

NU = 0.3
E = 1.0
R = 0.5


def hertz(F):
    Es = E / (1 - NU ** 2)
    b = np.sqrt(4 * F * R / (np.pi * Es))
    return b, 2 * F / (np.pi * b)


def hertz_mesh(form, h_fine, fine_radius):
    """The graded disk; for T6-ANP its T3 mesh made quadratic (straight
    mid-sides: the same polygon as the T3 boundary), twice as coarse for
    the same node spacing on the boundary."""
    if form == "T3":
        return graded_disk(h_fine=h_fine, h_coarse=0.08, fine_radius=fine_radius, grading=0.3)
    m3 = graded_disk(h_fine=h_fine, h_coarse=0.16, fine_radius=fine_radius, grading=0.3)
    nodes, elements = to_quadratic(m3.nodes, m3.elements)
    corners = boundary_loop(nodes, elements)
    # every boundary edge's mid-side node after its first corner (the
    # contact boundary of a T6 body, as in deckrun.mesh)
    mid = {}
    for el in elements:
        for (a, b), c in zip(((0, 1), (1, 2), (2, 0)), (3, 4, 5)):
            mid[(el[a], el[b])] = el[c]
    loop = np.ravel([(a, mid[(a, b)]) for a, b in zip(corners, np.roll(corners, -1))])
    return FixtureMesh(nodes, elements, "T6", loop.astype(np.int64))


@pytest.mark.parametrize("form, F_over_E, h_fine, fine_radius", [
    ("T3", 1e-3, 0.003, 0.05), ("T3", 1e-2, 0.006, 0.1),
    # T6-ANP (issue 10 item 1: the accurate element passes the closed forms);
    # measured b -1.0 % / -3.4 %, p0 -2.2 % / +0.6 % (25 / 27 loaded nodes)
    pytest.param("T6-ANP", 1e-3, 0.004, 0.05, marks=pytest.mark.slow),
    ("T6-ANP", 1e-2, 0.012, 0.1)])
def test_hertz_half_width_and_peak_pressure(form, F_over_E, h_fine, fine_radius):
    mesh = hertz_mesh(form, h_fine, fine_radius)
    eng = Engine(theta=1.0, tol=1e-6, max_sweeps=20000, alert=0.05)
    eng.add_wall((-1, 0), (1, 0), (0, 1))
    eng.add_soft_group(mesh, Material("linear", E, NU, 1.0), form, [(0.0, R)], 1.0)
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
    # peak pressure: nodal force over tributary length at the pole. On a
    # quadratic edge of length L a smooth pressure p gives the mid-side node
    # 2/3 L p; node-to-segment contact does not split the rest as the
    # consistent 1/6 L p per corner (measured mid / corner force 1.83, not
    # 2: the corners carry 10 % more), so for T6 p0 is read at the mid-side
    # nodes (odd loop positions), where it is within 1 % at the pole
    nb = mesh.boundary.size
    trib = 0.5 * (seg[k] + seg[(k - 1) % nb])
    if form.startswith("T6"):
        mids = k % 2 == 1
        p0 = (fn[mids] / (4.0 / 3.0 * trib[mids])).max()
    else:
        p0 = (fn / trib).max()
    assert p0 == pytest.approx(p0_ref, rel=0.05)
    # no interpenetration beyond 1e-6 of the diameter
    assert cf.gap_end.min() > -1e-6
    assert (eng.soft_positions(0)[:, 1] - 0.0).min() > -1e-6
