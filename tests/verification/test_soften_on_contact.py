"""``solver soften contact`` (the default): a soft particle moves as a rigid
body, with no FEM state, until another body or a wall can reach it within
a step, and turns soft before that step (issue 10 item 7).

A rigid body in free flight and a soft body whose velocity field is rigid
(all it can have before its first contact) move alike: translation u += h v
is exact for both, and a disk waits as the rigid polygon of its mesh
boundary, so the two runs must agree to rounding once the particles are
soft, and the contact they make must see soft bodies only.
"""

import io

import numpy as np
import pytest

from deckrun.simulation import Simulation
from deckrun.solver.bodies import RIGID, SOFT

D = 1.0e-3           # m
E = 1.0e6            # Pa


def two_disks(tmp_path, soften, gravity=False):
    """Two soft disks 3 d apart closing head-on at 0.5 m/s each (or, with
    ``gravity``, one disk falling 2 d onto a fixed floor)."""
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    sim.add_material("gel", "neohookean", E, 0.3, 1000.0)
    sim.set_mesh(48, "T3-ANP", 20.0)
    sim.set_solver(soften=soften, integrator="dynamic")
    if gravity:
        sim.add_particle("disk", None, 0.0, 2.5 * D, D, 0.0, "gel", None, (0.0, 0.0))
        sim.add_wall(-2 * D, 0.0, 2 * D, 0.0, None, None)          # a floor, particles above
        sim.set_gravity(0.0, -9.81e3)
    else:
        sim.add_particle("disk", None, -1.5 * D, 0.0, D, 0.0, "gel", None, (0.5, 0.0))
        sim.add_particle("disk", None, 1.5 * D, 0.1 * D, D, 0.0, "gel", None, (-0.5, 0.0))
    return sim


def centres_and_velocities(sim):
    s = sim.scene.engine.particle_summary()
    return s.centroid.copy(), s.velocity.copy()


def test_particles_stay_rigid_until_reachable_then_soften_before_the_contact(tmp_path):
    sim = two_disks(tmp_path, "contact")
    eng = sim.scene.engine
    assert not eng.store.groups and np.all(eng.store.kind == RIGID)     # no FEM state yet
    sim.run(0)
    # until it softens a disk moves as the rigid polygon of its mesh: the
    # same shape, the same area once soft
    rigid_area = eng.particle_summary().area
    softened_at, loaded_at = None, None
    for step in range(1, 400):
        sim.run(1)
        if softened_at is None and np.all(eng.store.kind == SOFT):
            softened_at = step
            np.testing.assert_allclose(eng.particle_summary().area, rigid_area, rtol=1e-12)
        if loaded_at is None and eng.contact_forces().f_n.size and eng.contact_forces().f_n.max() > 0:
            loaded_at = step
            break
    assert softened_at is not None and loaded_at is not None
    assert softened_at < loaded_at          # soft before the step the contact loads them
    # until then they flew as rigid bodies: far apart, nothing was meshed
    assert softened_at > 10


@pytest.mark.parametrize("gravity", [False, True])
def test_the_run_is_the_always_soft_run(tmp_path, gravity):
    runs = {}
    for soften in ("contact", "start"):
        sim = two_disks(tmp_path / soften, soften, gravity)
        (tmp_path / soften).mkdir(exist_ok=True)
        sim.run(0)
        h = sim.scene.default_timestep(soft=True)
        # through the contact and past it (the impact lasts ~ d / c_p)
        steps = int((2.0 * D / 0.5 if not gravity else 3.0 * np.sqrt(2 * 2 * D / 9.81e3)) / h)
        sim.run(steps)
        runs[soften] = centres_and_velocities(sim)
        t = sim.scene.engine.time
        assert np.all(sim.scene.engine.store.kind == SOFT)
    (c1, v1), (c0, v0) = runs["contact"], runs["start"]
    # the same motion: the rigid flight is the soft flight to rounding
    np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-12 * D)
    np.testing.assert_allclose(v1, v0, rtol=0, atol=1e-9)
    # the contact happened: the velocities are not those of free flight
    free = np.array([[0.0, -9.81e3 * t]]) if gravity else np.array([[0.5, 0.0], [-0.5, 0.0]])
    assert np.abs(v0 - free).max() > 0.2


def test_a_scene_with_no_contact_allocates_no_fem_state(tmp_path):
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    sim.add_material("gel", "neohookean", E, 0.3, 1000.0)
    for k in range(4):
        sim.add_particle("polygon", 5, 3 * D * k, 0.0, D, 0.0, "gel", None, (0.0, 0.1))
    sim.run(20)
    eng = sim.scene.engine
    assert not eng.store.groups and np.all(eng.store.kind == RIGID)
    # and `soften start` meshes them all at the first run
    sim.set_solver(soften="start")
    sim.run(1)
    assert len(eng.store.groups) == 1 and np.all(eng.store.kind == SOFT)


JAMMED_DISKS = """units      si
seed       11
material   rubber neohookean E 1.0e6 nu 0.495 density 1000
particles  create 16 shape disk diameter 1.0e-3 spread 0.8 1.2 material rubber
mesh       triangles 92 formulation T3-ANP
friction   particle-particle 0.0 particle-wall 0.0
walls      box
solver     nlgs tol 1e-4 soften {soften}
prepare    jam stress 100
compress   isotropic inertial 1.0e-4
thermo     1 step phi P P_stress Z
run        20
"""


@pytest.mark.slow
@pytest.mark.parametrize("soften", ["contact", "start"])
def test_jammed_disks_keep_their_network_when_they_soften(tmp_path, soften):
    # prepare jam jams disks as the rigid polygons of their meshes, the
    # shapes they soften into. Jammed as circles they shrank into their
    # inscribed polygons when softened and the network unloaded: measured
    # on this scene, P fell from S = 100 Pa to 4 Pa at once and to 0 within
    # 9 steps, with no force-bearing network (Z undefined) for 40 steps;
    # now P dips to 14 Pa (the stress-free meshes take up the load) and is
    # back at 78 Pa after 9 steps, in balance, with Z defined throughout
    import csv

    from deckrun.interpreter import Interpreter

    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    interp.run_text(JAMMED_DISKS.format(soften=soften), folder=tmp_path)
    interp.close()
    rows = list(csv.DictReader((tmp_path / "thermo.csv").open()))
    jammed, soft = rows[0], rows[1:]
    assert abs(float(jammed["P"]) / 100.0 - 1.0) < 0.01
    assert all(r["Z"] != "" and float(r["Z"]) > 2.0 for r in soft)
    last = soft[-1]
    assert float(last["P"]) > 100.0                                  # re-loaded past S
    assert abs(float(last["P_stress"]) / float(last["P"]) - 1.0) < 0.02
