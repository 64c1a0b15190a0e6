"""Grain shapes read from mesh files (``mesh read``, deckrun.mesh.user_shape):
gmsh .msh and meshio .vtu files, the normalisation (area, centroid,
diameter), T3/T6 reference meshes, every validation error with its exact
deck message, and a short compression of concave grains."""

from __future__ import annotations

import io
import math

import meshio
import numpy as np
import pytest

import deckrun.mesh as dm
from deckrun.deck.diagnostics import first_line
from deckrun.errors import DeckError
from deckrun.geometry.polygon import polygon_geometry
from deckrun.interpreter import Interpreter
from deckrun.mesh.reference import MeshError
from deckrun.mesh.user_shape import (make_user_shape, read_user_shape, turning_angles,
                                     user_reference_mesh)

# the L: the square [0, 2]^2 without [1, 2]^2; area 3, centroid (5/6, 5/6),
# farthest point (2, 0) and (0, 2) at sqrt((7/6)^2 + (5/6)^2)
L_OUTLINE = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
L_AREA = 3.0
L_CENTROID = np.array([5 / 6, 5 / 6])
L_DIAMETER = 2 * math.hypot(7 / 6, 5 / 6)


def gmsh_polygon(path, outline, size):
    """Mesh the polygon ``outline`` with gmsh and write it to ``path`` (.msh)."""
    import gmsh

    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize([], readConfigFiles=False, run=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("grain")
    try:
        occ = gmsh.model.occ
        pts = [occ.addPoint(x, y, 0.0, size) for x, y in outline]
        lines = [occ.addLine(pts[k], pts[(k + 1) % len(pts)]) for k in range(len(pts))]
        occ.addPlaneSurface([occ.addCurveLoop(lines)])
        occ.synchronize()
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.model.remove()
        if owner:
            gmsh.finalize()


def star(points=5, r_out=1.0, r_in=0.45):
    """A star as a fan around its centre: nodes (2 points + 1, 2), ccw triangles."""
    phi = np.pi / 2 + np.pi * np.arange(2 * points) / points
    r = np.where(np.arange(2 * points) % 2 == 0, r_out, r_in)
    nodes = np.vstack([[0.0, 0.0], np.column_stack((r * np.cos(phi), r * np.sin(phi)))])
    k = np.arange(2 * points)
    tri = np.column_stack((np.zeros_like(k), 1 + k, 1 + (k + 1) % (2 * points)))
    return nodes, tri


def star_area(points=5, r_out=1.0, r_in=0.45):
    return 2 * points * 0.5 * r_out * r_in * math.sin(math.pi / points)


def write_vtu(path, nodes, cells):
    """``cells``: {meshio cell type: connectivity}; 2D nodes get z = 0."""
    nodes = np.asarray(nodes, float)
    if nodes.shape[1] == 2:
        nodes = np.column_stack((nodes, np.zeros(len(nodes))))
    meshio.write_points_cells(str(path), nodes, [(k, np.asarray(v)) for k, v in cells.items()])
    return path


@pytest.fixture(scope="module")
def grains(tmp_path_factory):
    folder = tmp_path_factory.mktemp("grains")
    gmsh_polygon(folder / "L.msh", L_OUTLINE, 0.3)
    nodes, tri = star()
    write_vtu(folder / "star.vtu", nodes, {"triangle": tri})
    # the same star with every element clockwise
    write_vtu(folder / "star_cw.vtu", nodes, {"triangle": tri[:, [0, 2, 1]]})
    return folder


# ---------------------------------------------------------------- reading

def test_gmsh_msh_reproduces_the_shape(grains):
    shape = read_user_shape(grains / "L.msh")
    assert shape.name == "L" and not shape.reoriented
    # the file's area, centroid and diameter come back from the normalised shape
    assert shape.file_diameter == pytest.approx(L_DIAMETER, rel=1e-12)
    assert shape.area * shape.file_diameter ** 2 == pytest.approx(L_AREA, rel=1e-12)
    assert np.abs(polygon_geometry(shape.boundary_points).centroid).max() < 1e-15
    assert np.hypot(*shape.nodes.T).max() == pytest.approx(0.5, rel=1e-15)
    # the outline: six corners (one reflex) and the node at (0, 0) among them
    back = shape.nodes * shape.file_diameter + L_CENTROID
    corners = back[shape.corners]
    assert len(corners) == 6
    assert min(np.hypot(*(corners - c).T).min() for c in np.array(L_OUTLINE, float)) < 1e-12
    turn = turning_angles(shape.boundary_points)[shape.corners]
    np.testing.assert_allclose(np.sort(turn), [-90, 90, 90, 90, 90, 90], atol=1e-9)


def test_vtu_star_and_a_clockwise_file(grains):
    shape = read_user_shape(grains / "star.vtu")
    assert shape.area * shape.file_diameter ** 2 == pytest.approx(star_area(), rel=1e-12)
    assert shape.file_diameter == pytest.approx(2.0, rel=1e-12)   # a star's centroid is its centre
    assert len(shape.corners) == 10 and shape.n_boundary == 10
    cw = read_user_shape(grains / "star_cw.vtu")
    assert cw.reoriented and cw.area == pytest.approx(shape.area, rel=1e-14)
    assert np.all(dm.triangle_areas(cw.nodes, cw.triangles) > 0)


@pytest.mark.parametrize("element", ["T3", "T6"])
def test_reference_mesh_contract(grains, element):
    shape = read_user_shape(grains / "L.msh")
    mesh = user_reference_mesh(shape, element)
    assert mesh is user_reference_mesh(shape, element)          # shared by its particles
    assert mesh.shape == "mesh" and mesh.n_sides == 0 and mesh.element_type == element
    dm.check_mesh(mesh)                                          # ccw elements and boundary
    np.testing.assert_array_equal(mesh.boundary, np.arange(mesh.n_boundary))
    assert dm.mesh_area(mesh) == pytest.approx(shape.area, rel=1e-13)
    assert np.abs(dm.mesh_centroid(mesh)).max() < 1e-14
    np.testing.assert_array_equal(mesh.nodes[mesh.corners], shape.nodes[shape.corners])
    # the boundary loop is the shape's outline (T6: with the edge mid-points)
    outline = mesh.nodes[mesh.boundary]
    if element == "T6":
        assert mesh.n_boundary == 2 * shape.n_boundary
        np.testing.assert_array_equal(outline[::2], shape.boundary_points)
        np.testing.assert_allclose(outline[1::2], 0.5 * (outline[::2] + np.roll(outline[::2], -1, 0)),
                                   atol=1e-16)
        x, e = mesh.nodes, mesh.elements
        for j in range(3):
            np.testing.assert_allclose(x[e[:, 3 + j]], 0.5 * (x[e[:, j]] + x[e[:, (j + 1) % 3]]),
                                       atol=1e-16)
        assert mesh.n_nodes == shape.nodes.shape[0] + (3 * len(e) + shape.n_boundary) // 2
    else:
        np.testing.assert_array_equal(outline, shape.boundary_points)
    assert user_reference_mesh(shape, "T3-ANP") is user_reference_mesh(shape, "T3")


# ---------------------------------------------------------------- deck errors

def deck_error(folder, monkeypatch, line):
    """The first line of the DeckError of a one-line deck ``line`` in ``folder``."""
    monkeypatch.chdir(folder)
    (folder / "m.deck").write_text(line + "\n")
    with pytest.raises(DeckError) as info:
        Interpreter(output_dir=folder, stdout=io.StringIO()).run_file("m.deck")
    return first_line(info.value)


def square_grid(k=2):
    """A (k+1) x (k+1) node grid on [0, k]^2 split into 2 k^2 ccw triangles."""
    xs, ys = np.meshgrid(np.arange(k + 1.0), np.arange(k + 1.0))
    nodes = np.column_stack((xs.ravel(), ys.ravel()))
    tri = []
    for j in range(k):
        for i in range(k):
            a = j * (k + 1) + i
            tri += [(a, a + 1, a + k + 2), (a, a + k + 2, a + k + 1)]
    return nodes, np.array(tri)


def bad_meshes():
    """name -> (nodes, cells, expected message after 'mesh file 'NAME.vtu': ')."""
    nodes, tri = square_grid(2)
    out = {}
    z = np.column_stack((nodes, np.zeros(len(nodes))))
    z[4, 2] = 0.5
    out["z"] = (z, {"triangle": tri},
                "node 4 has z = 0.5; a particle mesh must lie in the plane z = 0 (1 node(s) off it)")
    out["lines"] = (nodes, {"line": [[0, 1], [1, 2]]}, "no triangle cells (found: line)")
    out["quads"] = (nodes, {"triangle": tri, "quad": [[0, 1, 4, 3]]},
                    "cells other than triangles (1 'quad'); mesh the grain with triangles only")
    out["unused"] = (np.vstack([nodes, [[5.0, 5.0]]]), {"triangle": tri},
                     "node 9 is used by no triangle (1 unused node(s)); remove them")
    dup = np.vstack([nodes, nodes[4] + [1e-12, 0.0]])
    t_dup = tri.copy()
    t_dup[t_dup == 4] = np.where(np.arange((t_dup == 4).sum()) < 3, 4, 9)
    out["duplicate"] = (dup, {"triangle": t_dup},
                        "nodes 4 and 9 coincide (distance 1e-12, tolerance 1e-09 x the mesh "
                        "size); merge duplicate nodes")
    flat = np.vstack([nodes, [[3.0, 0.0]]])      # a flat element on the bottom edge's line
    out["degenerate"] = (flat, {"triangle": np.vstack([tri, [[1, 9, 2]]])},
                         "element 8 is degenerate (nodes 1, 9, 2: area 0, longest edge 2)")
    mixed = tri.copy()
    mixed[5] = mixed[5, [0, 2, 1]]
    out["inverted"] = (nodes, {"triangle": mixed},
                       "element 5 is clockwise while 7 of 8 elements are not: the mesh is "
                       "inverted or folded (orient every element the same way)")
    # three elements on one edge (a fin glued to the edge 0-4 of the grid)
    fin = np.vstack([nodes, [[1.5, 0.2]]])
    out["three_on_an_edge"] = (fin, {"triangle": np.vstack([tri, [[0, 9, 4]]])},
                               "the edge between nodes 0 and 4 is shared by 3 elements (0, 1, 8); "
                               "at most two may share an edge")
    # an element folded back over its neighbour (same side of the shared edge 1-2)
    fold = np.array([[0, 0], [1, 0], [1, 1], [0.8, 0.5]])
    out["fold"] = (fold, {"triangle": [[0, 1, 2], [1, 2, 3]]},
                   "elements 0 and 1 overlap (both on the same side of their shared edge, "
                   "nodes 1-2)")
    # a 3 x 3 grid without its middle cell: one hole
    n3, t3 = square_grid(3)
    keep = np.ones(len(t3), bool)
    keep[[8, 9]] = False
    out["hole"] = (n3, {"triangle": t3[keep]},
                   "the mesh has 1 hole(s) (its boundary is 2 closed loops); a particle must "
                   "have one closed boundary")
    two = np.vstack([nodes, nodes + [5.0, 0.0]])
    out["two_parts"] = (two, {"triangle": np.vstack([tri, tri + 9])},
                        "the mesh has 2 separate parts; a particle must be one piece")
    bow = np.array([[0, 0], [1, 0], [1, 1], [2, 1], [2, 2.0]])
    out["pinch"] = (bow, {"triangle": [[0, 1, 2], [2, 3, 4]]},
                    "the boundary touches itself at node 2 (a pinch point: 4 boundary edges "
                    "meet there); a particle must have one simple closed boundary")
    return out


BAD = bad_meshes()


@pytest.mark.parametrize("name", sorted(BAD))
def test_validation_error_names_the_deck_line(tmp_path, monkeypatch, name):
    nodes, cells, message = BAD[name]
    write_vtu(tmp_path / f"{name}.vtu", nodes, cells)
    assert deck_error(tmp_path, monkeypatch, f"mesh read {name}.vtu name g") == (
        f"m.deck:1:11: error: mesh file '{name}.vtu': {message}")


def test_missing_and_unreadable_files(tmp_path, monkeypatch):
    assert deck_error(tmp_path, monkeypatch, "mesh read nothing.msh") == (
        "m.deck:1:11: error: file not found: 'nothing.msh'")
    (tmp_path / "junk.msh").write_text("not a mesh\n")
    assert deck_error(tmp_path, monkeypatch, "mesh read junk.msh") == (
        "m.deck:1:11: error: cannot read mesh file 'junk.msh': not readable as ansys or gmsh")
    (tmp_path / "grain.xyz").write_text("1 2 3\n")
    assert deck_error(tmp_path, monkeypatch, "mesh read grain.xyz").startswith(
        "m.deck:1:11: error: cannot read mesh file 'grain.xyz': ")
    (tmp_path / "2grain.vtu").write_text("")
    assert deck_error(tmp_path, monkeypatch, "mesh read 2grain.vtu") == (
        "m.deck:1:11: error: the file name '2grain' is not a shape name; give one with "
        "'name NAME'")


def test_undefined_and_redefined_shapes(grains, monkeypatch):
    monkeypatch.chdir(grains)
    deck = grains / "u.deck"
    deck.write_text("material r neohookean E 1e6\n"
                    "particles create 4 shape mesh L diameter 1e-3 material r\n")
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_file("u.deck")
    assert first_line(info.value) == (
        "u.deck:2:31: error: undefined mesh shape 'L' (read it first with 'mesh read FILE "
        "name L')")
    deck.write_text("mesh read L.msh\nmesh read L.msh\nmesh read star.vtu name L\n")
    with pytest.raises(DeckError) as info:
        Interpreter(stdout=io.StringIO()).run_file("u.deck")
    assert first_line(info.value) == (
        f"u.deck:3:1: error: mesh read: the shape name 'L' is defined already (from "
        f"'{grains / 'L.msh'}'); give this mesh another name")


def test_clockwise_file_gets_a_note(grains, monkeypatch):
    monkeypatch.chdir(grains)
    (grains / "cw.deck").write_text("mesh read star_cw.vtu name star\n")
    out = io.StringIO()
    Interpreter(stdout=out).run_file("cw.deck")
    assert out.getvalue().strip() == ("mesh read: every element of 'star_cw.vtu' was clockwise; "
                                      "their node order was reversed")


def test_arrays_without_a_file():
    nodes, tri = star()
    shape = make_user_shape(nodes * 3.0 + 7.0, tri, "star")
    assert shape.area == pytest.approx(star_area() / 4.0, rel=1e-12)
    with pytest.raises(MeshError, match="element 0 is degenerate"):
        make_user_shape([[0, 0], [1, 0], [2, 0]], [[0, 1, 2]], "flat")


# ---------------------------------------------------------------- particles

def test_particle_add_places_the_mesh(grains):
    from deckrun.simulation import Simulation

    sim = Simulation(output_dir=grains, stdout=io.StringIO())
    sim.add_material("gel", "neohookean", 1e6, 0.3, 1000.0)
    sim.set_solver(soften="start")            # meshed when added, not at a first contact
    shape = sim.read_mesh(grains / "L.msh", "L")
    sim.add_particle("mesh", None, 0.3, -0.2, 2e-3, 0.7, "gel", False, (0.0, 0.0), mesh="L")
    sim.add_particle("mesh", None, 5.0, 0.0, 1e-3, 0.0, "gel", True, (0.0, 0.0), mesh="L")
    store = sim.scene.engine.store
    grp = store.groups[0]
    c, s = math.cos(0.7), math.sin(0.7)
    expected = np.array([0.3, -0.2]) + 2e-3 * shape.nodes @ np.array([[c, -s], [s, c]]).T
    np.testing.assert_allclose(grp.positions()[0], expected, rtol=0, atol=1e-18)
    summary = sim.scene.engine.particle_summary()
    np.testing.assert_allclose(summary.area, shape.area * np.array([2e-3, 1e-3]) ** 2, rtol=1e-13)
    # the rigid one: its outline is the mesh boundary, its diameter the given one
    assert store.rigid.diameter[0] == pytest.approx(1e-3, rel=1e-14)
    np.testing.assert_allclose(store.rigid.world_vertices(0), [5.0, 0.0] + 1e-3 * shape.boundary_points,
                               rtol=0, atol=1e-15)


def test_default_step_follows_the_file_elements(grains):
    # the soft step is one element's shear-wave transit: for a user shape its
    # own element count sets the element size, not 'mesh triangles'
    from deckrun.simulation import Simulation

    sim = Simulation(output_dir=grains, stdout=io.StringIO())
    sim.add_material("gel", "neohookean", 1e6, 0.3, 1000.0)
    shape = sim.read_mesh(grains / "L.msh", "L")
    sim.add_particle("mesh", None, 0.0, 0.0, 2e-3, 0.0, "gel", False, (0.0, 0.0), mesh="L")
    c_s = math.sqrt(1e6 / (2 * 1.3) / 1000.0)
    expected = 2e-3 / (math.sqrt(len(shape.triangles)) * c_s)
    assert len(shape.triangles) != sim.mesh_settings.triangles
    assert sim.scene.default_timestep(soft=True) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("element", ["T3-ANP", pytest.param("T6", marks=pytest.mark.slow)])
def test_concave_grains_compress(grains, tmp_path, element):
    """Four L-shaped grains: jammed rigid, softened, compressed a few steps;
    the restart holds the shape (read back: the same state, the same step)."""
    deck = (f"units si\nseed 3\nmaterial rubber neohookean E 1.0e6 nu 0.45 density 1000\n"
            f"mesh read {grains / 'L.msh'} name L\nmesh formulation {element}\n"
            f"particles create 4 shape mesh L diameter 1.0e-3 spread 0.9 1.1 material rubber\n"
            f"walls box\nsolver nlgs tol 1e-4 theta 0.5\nprepare jam stress 100\n"
            f"compress isotropic inertial 1.0e-2\nthermo 5 step phi P Z\nrun 10\n"
            f"write_restart grains.restart\n")
    out = io.StringIO()
    interp = Interpreter(output_dir=tmp_path, stdout=out)
    assert interp.run_text(deck, "grains.deck", folder=tmp_path) == 0
    scene = interp.sim.scene
    shape = interp.sim.user_shapes["L"]
    assert len(scene.engine.store.groups) == 1 and len(scene.engine.store.groups[0]) == 4
    assert scene.engine.store.groups[0].mesh is user_reference_mesh(
        shape, "T6" if element == "T6" else "T3")
    d = np.array([p.diameter for p in scene.particles])
    # packing fraction of the placement counts the grain's own area
    assert scene.ref.area_initial == pytest.approx(shape.area * d ** 2, rel=1e-3)
    phi = interp.sim.thermo_value("phi")
    assert 0.5 < phi < 0.95 and interp.sim.thermo_value("P") > 0

    from deckrun.io.restart import read_restart, restart_differences, write_restart
    from deckrun.simulation import Simulation

    interp.sim.scene.output.close()
    path = tmp_path / "grains.restart"
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, path)
    assert sim.user_shapes["L"].digest == shape.digest
    assert restart_differences(path, write_restart(sim, tmp_path / "again.restart")) == []
    e0, e1 = scene.engine, sim.scene.engine
    e0.step()
    e1.step()
    np.testing.assert_array_equal(e0.store.groups[0].u, e1.store.groups[0].u)
