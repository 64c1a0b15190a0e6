"""Coulomb threshold (REFERENCE.md §B): a block on an incline of angle beta
sticks for tan(beta) <= mu and slides with acceleration
g (sin beta - mu cos beta) above it.

The incline is a horizontal wall with gravity tilted by beta.  The rigid
block uses theta = 0.5; the soft block theta = 1 so the elastic vibrations
started by switching gravity on are damped (with theta = 0.5 they make the
normal force oscillate and the block creep at tan(beta) just below mu,
which is physical).
"""

import numpy as np
import pytest

from deckrun.fem.material import Material
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import rectangle

MU = 0.5
G0 = 9.81


def run(kind, ratio, n_steps=200, h=1e-3):
    beta = np.arctan(ratio * MU)
    theta = 0.5 if kind == "rigid" else 1.0
    eng = Engine(theta=theta, tol=1e-8, max_sweeps=5000, alert=0.01)
    eng.add_wall((-10, 0), (10, 0), (0, 1))
    eng.set_friction(0.0, MU)
    if kind == "rigid":
        b = eng.add_rigid_polygon(None, 1000.0, vertices=[(-0.05, 0), (0.05, 0), (0.05, 0.05),
                                                          (-0.05, 0.05)])
    else:
        mesh = rectangle(8, 4, 0.1, 0.05)
        b = eng.add_soft_group(mesh, Material("linear", 1e7, 0.3, 1000.0), "T3",
                               [(0, 0.025)], 1.0)[0]
    eng.set_gravity((G0 * np.sin(beta), -G0 * np.cos(beta)))
    v, x = [], []
    for _ in range(n_steps):
        st = eng.step(h)
        assert st.converged
        ps = eng.particle_summary()
        v.append(ps.velocity[b, 0])
        x.append(ps.centroid[b, 0])
    t = h * np.arange(1, n_steps + 1)
    return np.array(t), np.array(v), np.array(x), beta, eng


@pytest.mark.parametrize("kind", ["rigid", "soft"])
@pytest.mark.parametrize("ratio", [0.5, 0.999])
def test_block_sticks_below_threshold(kind, ratio):
    t, v, x, beta, eng = run(kind, ratio)
    q = 3 * len(t) // 4
    # drift over the last quarter and final velocity: below solver tolerance
    assert abs(x[-1] - x[q]) < 1e-9
    assert abs(v[-1]) < 1e-9
    cf = eng.contact_forces()
    act = cf.status > 0
    assert np.all(cf.status[act] == 1)  # every loaded node sticks
    assert np.all(np.abs(cf.f_t) <= MU * cf.f_n * (1 + 1e-12) + 1e-300)


@pytest.mark.parametrize("kind", ["rigid", "soft"])
def test_block_slides_above_threshold(kind):
    t, v, x, beta, eng = run(kind, 1.01)
    half = len(t) // 2
    a = np.polyfit(t[half:], v[half:], 1)[0]
    a_ref = G0 * (np.sin(beta) - MU * np.cos(beta))
    assert a == pytest.approx(a_ref, rel=0.01)
    cf = eng.contact_forces()
    act = cf.status > 0
    assert cf.gap_end.min() > -1e-9  # no interpenetration
    assert np.all(cf.status[act] == 2)
    np.testing.assert_allclose(np.abs(cf.f_t[act]), MU * cf.f_n[act], rtol=1e-12)
    # friction opposes sliding (+x): force on the block along -x
    assert np.all(cf.force[act, 0] < 0)
