"""Body store: rigid mass properties, soft groups, snapshots, summaries,
rigid -> soft switching and force-driven walls."""

import numpy as np
import pytest

from deckrun.solver.bodies import polygon_area_centroid_inertia
from deckrun.contact.snapshot import DISK, POLYLINE
from deckrun.fem.material import Material
from deckrun.solver.engine import Engine
from deckrun.testing.meshes import structured_disk

MAT = Material("linear", 1e4, 0.3, 1000.0)


def test_polygon_mass_properties():
    a, b = 0.3, 0.1
    v = np.array([[0, 0], [a, 0], [a, b], [0, b]], float) + 2.0
    area, c, j = polygon_area_centroid_inertia(v)
    assert area == pytest.approx(a * b)
    np.testing.assert_allclose(c, [2 + a / 2, 2 + b / 2])
    assert j == pytest.approx(a * b * (a * a + b * b) / 12)
    eng = Engine()
    d = eng.add_rigid_disk((0, 0), 0.5, 1000.0)
    p = eng.add_rigid_polygon(None, 1000.0, vertices=v)
    r = eng.store.rigid
    assert r.mass[0] == pytest.approx(1000 * np.pi * 0.25)
    assert r.inertia[0] == pytest.approx(0.5 * r.mass[0] * 0.25)
    assert r.inertia[1] == pytest.approx(1000 * a * b * (a * a + b * b) / 12)
    np.testing.assert_allclose(eng.rigid_pose(p)[:2], c)
    assert (d, p) == (0, 1)


def test_snapshot_and_summary_in_global_order():
    eng = Engine()
    mesh = structured_disk(3)
    s0 = eng.add_soft_group(mesh, MAT, "T3", [(0, 0)], 2.0, velocities=[(1.0, -2.0)])[0]
    r0 = eng.add_rigid_disk((3, 0), 0.5, 1000.0, velocity=(0.5, 0.0))
    r1 = eng.add_rigid_polygon((5, 0), 1000.0, n_sides=5, diameter=1.0, angle=0.1)
    s1 = eng.add_soft_group(mesh, MAT, "T3", [(7, 0)], 1.0)[0]
    eng.add_box(-2, -2, 9, 2)
    snap = eng.store.snapshot(0.01)
    assert list(snap.kind) == [POLYLINE, DISK, POLYLINE, POLYLINE]
    np.testing.assert_allclose(snap.boundary(s0), eng.soft_positions(s0)[mesh.boundary])
    np.testing.assert_allclose(snap.centre[r0], [3, 0])
    assert snap.boundary(r1).shape == (5, 2)
    assert snap.nwall == 4
    ps = eng.particle_summary()
    np.testing.assert_allclose(ps.centroid[s0], [0, 0], atol=1e-12)
    np.testing.assert_allclose(ps.velocity[s0], [1.0, -2.0])
    np.testing.assert_allclose(ps.velocity[r0], [0.5, 0.0])
    nb = mesh.boundary.size
    assert ps.area[s1] == pytest.approx(nb / 8 * np.sin(2 * np.pi / nb), rel=1e-12)
    assert ps.area[r1] == pytest.approx(5 / 8 * np.sin(2 * np.pi / 5))
    assert ps.perimeter[r0] == pytest.approx(np.pi)
    assert list(ps.kind) == [1, 0, 0, 1]


def test_make_soft_keeps_index_pose_and_rigid_velocity_field():
    eng = Engine()
    mesh = structured_disk(3)
    a = eng.add_rigid_disk((0, 0), 0.5, 1000.0, velocity=(1.0, 0.5), angular_velocity=2.0)
    b = eng.add_rigid_disk((2, 0), 0.5, 1000.0)
    eng.make_soft([a], mesh, MAT, "T3")
    assert eng.store.kind[a] == 1 and eng.store.kind[b] == 0
    x = eng.soft_positions(a)
    v = eng.soft_velocities(a)
    np.testing.assert_allclose(np.hypot(*x[mesh.boundary].T), 0.5)
    expect = np.array([1.0, 0.5]) + 2.0 * np.stack([-x[:, 1], x[:, 0]], 1)
    np.testing.assert_allclose(v, expect, atol=1e-14)
    np.testing.assert_array_equal(eng.soft_displacements(a), 0.0)
    np.testing.assert_allclose(eng.rigid_pose(b), [2, 0, 0])
    # it steps as a soft body, momentum of the free flight unchanged
    st = eng.step(1e-3)
    assert st.n_contacts == 0
    np.testing.assert_allclose(eng.particle_summary().velocity[a], [1.0, 0.5], atol=1e-12)


def test_force_driven_wall_accelerates_at_F_over_m():
    eng = Engine()
    w = eng.add_force_wall((0, -1), (0, 1), (1, 0), force=3.0, mass=2.0)
    for _ in range(10):
        eng.step(0.1)
    wall = eng.store.walls[w]
    assert wall.normal_speed == pytest.approx(1.5 * 1.0)
    assert wall.a[0] == pytest.approx(0.5 * 1.5 * 1.0 ** 2)


def test_force_driven_wall_presses_a_disk_into_a_fixed_wall():
    eng = Engine(theta=1.0, tol=1e-8)
    eng.add_wall((-2, 0), (2, 0), (0, 1))
    top = eng.add_force_wall((2, 1.0), (-2, 1.0), (0, -1), force=50.0, mass=1.0)
    eng.add_rigid_disk((0, 0.5), 0.5, 1000.0)
    for _ in range(50):
        eng.step(0.01)
    fw = eng.wall_normal_forces()
    assert fw[0] == pytest.approx(50.0, rel=1e-6)
    assert fw[top] == pytest.approx(50.0, rel=1e-6)


def test_restart_continues_bit_for_bit():
    import copy
    mesh = structured_disk(3)

    def scene():
        eng = Engine(theta=0.5, tol=1e-6)
        eng.add_box(-1.0, 0.0, 1.0, 3.0)
        eng.set_friction(0.4, 0.0)
        eng.add_soft_group(mesh, Material("neohookean", 1e5, 0.3, 1000.0), "T3-ANP",
                           [(-0.5, 0.5), (0.5, 0.5), (0.0, 1.4)], 1.0)
        eng.set_gravity((0.0, -9.81))
        return eng

    a = scene()
    for _ in range(5):
        a.step(0.01)
    saved_store = copy.deepcopy(a.store)
    saved = copy.deepcopy(a.solver_state())
    b = scene()
    b.store = saved_store
    b.load_solver_state(saved)
    for _ in range(3):
        a.step(0.01)
        b.step(0.01)
    for g in (0, 1, 2):
        np.testing.assert_array_equal(a.soft_positions(g), b.soft_positions(g))
    np.testing.assert_array_equal(a.contact_forces().force, b.contact_forces().force)
