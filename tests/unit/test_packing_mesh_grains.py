"""Packings of grains read from mesh files: ``particles read`` rows of shape
``mesh NAME`` get the mesh of ``mesh read ... name NAME``, scaled to the
row's diameter, turned by its angle and centred at its x, y; an undefined
name is a deck error at the CSV's line and column, with the closest name,
in a run and with ``--check``; a deck reads three such grains, checks and
runs a few steps."""

from __future__ import annotations

import csv
import io
import math

import meshio
import numpy as np
import pytest
from scipy.spatial import cKDTree

from deckrun import cli
from deckrun.deck.diagnostics import first_line
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.simulation import Simulation
from test_user_shape import L_CENTROID, L_DIAMETER, L_OUTLINE, gmsh_polygon, star, write_vtu


@pytest.fixture(scope="module")
def grains(tmp_path_factory):
    """L.msh (gmsh, the L of test_user_shape) and star.vtu (a five-point star of
    outer radius 1 about the origin)."""
    folder = tmp_path_factory.mktemp("packed_grains")
    gmsh_polygon(folder / "L.msh", L_OUTLINE, 0.5)
    nodes, tri = star()
    write_vtu(folder / "star.vtu", nodes, {"triangle": tri})
    return folder


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def same_points(a, b, tol):
    """True when the point sets a (n, 2) and b (n, 2) are one another's to ``tol``,
    in any order."""
    if a.shape != b.shape:
        return False
    dist, index = cKDTree(b).query(a)
    return dist.max() < tol and len(set(index.tolist())) == len(b)


def test_rows_of_mesh_shape_get_the_file_mesh(grains, tmp_path):
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    sim.add_material("gel", "neohookean", 1e6, 0.3, 1000.0)
    L = sim.read_mesh(grains / "L.msh", "L")
    sim.read_mesh(grains / "star.vtu", "star")
    (tmp_path / "p.csv").write_text("id,x,y,diameter,angle,shape,n_sides\n"
                                    "1,0.3,-0.2,2e-3,0.7,mesh L,\n"
                                    "2,5e-3,0,1e-3,,disk,0\n"
                                    "3,-4e-3,1e-3,1.5e-3,0,mesh star,0\n")
    sim.read_particles(tmp_path / "p.csv", "gel")
    scene = sim.scene
    assert [(p.shape, p.mesh, p.diameter) for p in scene.particles] == [
        ("mesh", "L", 2e-3), ("disk", "", 1e-3), ("mesh", "star", 1.5e-3)]
    scene.soften_all()
    state = sim.state()
    assert list(state.soft) == [True, True, True]
    # the L: the shape's nodes at d = 2e-3, turned by 0.7 rad about (0.3, -0.2) ...
    np.testing.assert_allclose(state.nodes[0], [0.3, -0.2] + 2e-3 * L.nodes @ rotation(0.7).T,
                               rtol=0, atol=1e-16)
    # ... which are the file's own nodes, moved from the L's area centroid to
    # x, y and scaled by the row's diameter over the L's circumdiameter
    points = meshio.read(grains / "L.msh").points[:, :2]
    placed = [0.3, -0.2] + (points - L_CENTROID) * (2e-3 / L_DIAMETER) @ rotation(0.7).T
    assert same_points(state.nodes[0], placed, 1e-15)
    # the star: its file nodes (outer radius 1, circumdiameter 2) at d = 1.5e-3, angle 0
    nodes, _ = star()
    assert same_points(state.nodes[2], [-4e-3, 1e-3] + nodes * (1.5e-3 / 2.0), 1e-15)
    np.testing.assert_allclose(state.area[[0, 2]], [L.area * 4e-6, sim.user_shapes["star"].area
                                                    * 2.25e-6], rtol=1e-12)
    np.testing.assert_allclose(state.centre[0], [0.3, -0.2], rtol=0, atol=1e-16)


def deck_with_rows(folder, rows, mesh_line):
    """``folder/p.deck``: a material, ``mesh_line``, then ``particles read p.csv``
    of a disk and ``rows``."""
    (folder / "p.csv").write_text("x,y,diameter,angle,shape\n0,0,1e-3,0,disk\n"
                                  + "".join(f"{r}\n" for r in rows))
    (folder / "p.deck").write_text(f"material r neohookean E 1e6\n{mesh_line}\n"
                                   "particles read p.csv material r\n")
    return "p.deck"


@pytest.mark.parametrize("check", [True, False])
def test_an_undefined_mesh_name_is_an_error_at_its_row(grains, tmp_path, monkeypatch, check):
    monkeypatch.chdir(tmp_path)
    deck = deck_with_rows(tmp_path, ["2e-3,0,1e-3,0,mesh Ll"], f"mesh read {grains / 'L.msh'}")
    with pytest.raises(DeckError) as info:
        Interpreter(check=check, output_dir=tmp_path, stdout=io.StringIO()).run_file(deck)
    assert first_line(info.value) == (
        "p.deck:3:16: error: packing file p.csv:3: column 'shape': undefined mesh shape 'Ll' "
        "(read it first with 'mesh read FILE name Ll'); did you mean 'L'?")
    # a bare mesh name is not a shape; the message says how to spell it
    deck = deck_with_rows(tmp_path, ["2e-3,0,1e-3,0,L"], f"mesh read {grains / 'L.msh'}")
    with pytest.raises(DeckError) as info:
        Interpreter(check=check, output_dir=tmp_path, stdout=io.StringIO()).run_file(deck)
    assert first_line(info.value).startswith(
        "p.deck:3:16: error: packing file p.csv:3: column 'shape': unknown shape 'L'; expected "
        "disk, polygon, polygon K or mesh NAME")
    assert first_line(info.value).endswith("; did you mean 'mesh L'?")


def test_check_wants_the_mesh_read_before_the_packing(grains, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    deck = deck_with_rows(tmp_path, ["2e-3,0,1e-3,0,mesh L"], "print hello")
    (tmp_path / deck).write_text((tmp_path / deck).read_text()
                                 + f"mesh read {grains / 'L.msh'}\n")
    with pytest.raises(DeckError) as info:
        Interpreter(check=True, output_dir=tmp_path, stdout=io.StringIO()).run_file(deck)
    assert first_line(info.value) == (
        "p.deck:3:16: error: packing file p.csv:3: column 'shape': undefined mesh shape 'L' "
        "(read it first with 'mesh read FILE name L')")


def test_a_deck_of_three_mesh_grains_checks_and_runs(grains, tmp_path, capsys):
    """Three L grains turned three ways, each resting on the bottom wall of the
    box: --check passes, five steps run with the wall contacts solved."""
    L = Simulation(output_dir=tmp_path, stdout=io.StringIO()).read_mesh(grains / "L.msh", "L")
    d, bottom = 1e-3, -1e-3
    rows = []
    for x, angle in ((-0.6e-3, 0.0), (0.45e-3, 0.5), (1.5e-3, 3.0)):
        lowest = float(d * (L.nodes @ rotation(angle).T)[:, 1].min())
        rows.append(f"{x!r},{bottom - lowest!r},{d!r},{angle!r},mesh L")
    (tmp_path / "grains.csv").write_text(f"box,-1.5e-3,2.5e-3,{bottom!r},1.5e-3\n"
                                         "x,y,diameter,angle,shape\n" + "\n".join(rows) + "\n")
    deck = tmp_path / "in.grains"
    deck.write_text(f"units si\nmaterial rubber neohookean E 1.0e6 nu 0.45 density 1000\n"
                    f"mesh read {grains / 'L.msh'} name L\n"
                    f"particles read grains.csv material rubber\nwalls box\n"
                    f"solver nlgs soften start\ngravity 0 -9.81\n"
                    f"thermo 1 step time phi nlgs_sweeps\nrun 5\n")
    assert cli.main([str(deck), "--check"]) == 0
    out = tmp_path / "out"
    assert cli.main([str(deck), "-o", str(out)]) == 0, capsys.readouterr().err
    with open(out / "thermo.csv", newline="") as f:
        thermo = list(csv.DictReader(f))
    assert [int(r["step"]) for r in thermo] == [0, 1, 2, 3, 4, 5]
    # three grains of area L.area d^2 in the box
    phi = 3 * L.area * d ** 2 / (4e-3 * 2.5e-3)
    assert [float(r["phi"]) for r in thermo] == pytest.approx([phi] * 6, rel=1e-6)
    # the grains touch the wall from the first step on: the contact solve works
    assert all(int(r["nlgs_sweeps"]) > 0 for r in thermo[1:])
