"""The Python API (deckrun.api, docs/python_api.md): deckrun.run returns the
run's thermo table, run.json, dump series (read with meshio) and compute
tables; a Simulation fed the same deck one command at a time gives the same
thermo bit for bit; errors are the command line's, with file, line, col
and the closest name; the state arrays have their documented shapes."""

from __future__ import annotations

import csv
import io
import json

import meshio
import numpy as np
import pandas as pd
import pytest

import deckrun
from deckrun import cli
from deckrun.errors import DeckError, NumericalFailure
from deckrun.io.vtk_output import read_dump, write_particles_vtu

#: three soft disks and a rigid square squeezed by the box walls: contacts
#: from step ~10, about 3 s of stepping
DECK = """\
# four particles squeezed by the box walls
variable   steps  index 20
units      si
seed       3
material   rubber neohookean E 1e6 nu 0.45 density 1000
material   steel rigid E 2e11 nu 0.3 density 7800
mesh       triangles 24 formulation T3-ANP
particle   add shape disk      x 0.0     y 0.0     diameter 1.0e-3 material rubber
particle   add shape disk      x 1.1e-3  y 0.0     diameter 0.9e-3 material rubber
particle   add shape polygon 4 x 0.0     y 1.1e-3  diameter 1.0e-3 angle 0.3 material steel
particle   add shape disk      x 1.1e-3  y 1.1e-3  diameter 1.0e-3 material rubber
friction   particle-particle 0.3 particle-wall 0.0
walls      box
compress   isotropic velocity 0.3
thermo     5 step time phi P PE Z
dump       particles every 10 file out/p
dump       contacts every 10 file out/c
compute    pr pressure every 5
compute    fpdf force_pdf every 10 bins 5
run        ${steps}
"""
COLUMNS = ["step", "time", "phi", "P", "PE", "Z"]
N = 4


@pytest.fixture(scope="module")
def deck_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("deck") / "in.small"
    path.write_text(DECK)
    return path


@pytest.fixture(scope="module")
def result(deck_file, tmp_path_factory):
    return deckrun.run(deck_file, output=tmp_path_factory.mktemp("run"), stdout=io.StringIO())


def test_run_gives_the_thermo_table_of_the_deck(result):
    thermo = result.thermo
    assert isinstance(thermo, pd.DataFrame)
    assert list(thermo.columns) == COLUMNS
    assert list(thermo["step"]) == [0, 5, 10, 15, 20]
    # the very numbers of thermo.csv (an empty cell, Z before any force, is NaN)
    with open(result.folder / "thermo.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == COLUMNS
    written = np.array([[float(c) if c else np.nan for c in r] for r in rows[1:]])
    np.testing.assert_array_equal(thermo.to_numpy(float), written)
    assert thermo["phi"].is_monotonic_increasing and thermo["Z"].isna().iloc[0]
    assert result.status == 0


def test_run_gives_run_json_as_a_dict(result, deck_file):
    info = result.info
    assert info == json.loads((result.folder / "run.json").read_text())
    assert info["n_particles"] == N and info["mu"] == 0.3 and info["seed"] == 3
    assert info["deck"] == str(deck_file.resolve()) and info["variables"] == {}
    assert len(info["sha256"]) == 64


def test_dump_series_list_their_files_and_read_with_meshio(result, tmp_path):
    dumps = result.dumps
    assert list(dumps) == ["out/p", "out/c"]
    particles = dumps["out/p"]
    assert particles.kind == "particles" and len(particles) == 3     # steps 0, 10, 20
    times = particles.times
    assert times[0] == 0.0 and times == sorted(times)
    assert [p.name for p in particles.paths] == ["p_000000.vtu", "p_000010.vtu", "p_000020.vtu"]
    assert particles[-1] == (times[-1], particles.paths[-1])

    mesh = particles.read()
    assert isinstance(mesh, meshio.Mesh)
    assert sorted(set(mesh.cell_data["particle_id"][0])) == list(range(N))
    # the dump is the end state: its points are the soft particles' nodes (then the rigid outline)
    state = result.simulation.state()
    soft_nodes = np.concatenate([n for n in state.nodes if len(n)])
    np.testing.assert_allclose(mesh.points[:len(soft_nodes), :2], soft_nodes, rtol=0, atol=1e-15)

    # what meshio itself reads from the same data written zlib-compressed
    points, conn, point_data, cell_data = read_dump(particles.paths[-1])
    zlib = write_particles_vtu(
        tmp_path / "z.vtu", points[:, :2], conn.reshape(-1, 3), "T3",
        {k: v[:, :2] for k, v in point_data.items()},
        {k: v.reshape(-1, 3, 3) if v.ndim == 2 else v for k, v in cell_data.items()},
        time=times[-1], compressor="zlib")
    assert_same_mesh(mesh, meshio.read(zlib))

    # meshio reads no .vtp: the force chains against vtk's own reading
    contacts = dumps["out/c"]
    lines = contacts.read()
    points, conn, _, cell_data = read_dump(contacts.paths[-1])
    assert contacts.kind == "contacts" and len(conn) > 0
    assert [c.type for c in lines.cells] == ["line"]
    np.testing.assert_array_equal(lines.points, points)
    np.testing.assert_array_equal(lines.cells[0].data.ravel(), conn)
    for name, values in cell_data.items():
        np.testing.assert_array_equal(lines.cell_data[name][0], values)


def assert_same_mesh(ours, theirs):
    np.testing.assert_array_equal(ours.points, theirs.points)
    assert [(c.type, c.data.tolist()) for c in ours.cells] == \
        [(c.type, c.data.tolist()) for c in theirs.cells]
    assert set(ours.point_data) == set(theirs.point_data)
    for name, values in theirs.point_data.items():
        np.testing.assert_array_equal(ours.point_data[name], values)
    assert set(ours.cell_data) == set(theirs.cell_data)
    for name, blocks in theirs.cell_data.items():
        for a, b in zip(ours.cell_data[name], blocks):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ours.field_data["TimeValue"], theirs.field_data["TimeValue"])


def test_compute_tables(result):
    pr = result.computes["pr"]
    assert list(pr.columns[:3]) == ["step", "time", "P"] and list(pr["step"]) == [0, 5, 10, 15, 20]
    np.testing.assert_array_equal(pr["P"], result.thermo["P"])
    fpdf = result.computes["fpdf"]
    assert list(fpdf.columns[:2]) == ["step", "bin_left"]
    assert sorted(set(fpdf["step"])) == [0, 10, 20] and len(fpdf) == 3 * 5


def test_deck_text_and_vars(tmp_path):
    res = deckrun.run(DECK.replace("dump", "# dump") + "quit 5\n", vars={"steps": 5},
                      output=tmp_path, log=None, stdout=io.StringIO())
    assert list(res.thermo["step"]) == [0, 5] and res.status == 5
    assert res.info["deck"] == "<deck>" and res.info["variables"] == {"steps": ["5"]}
    assert res.dumps == {} and not (tmp_path / "log.deckrun").exists()


def test_commands_one_by_one_give_the_deck_s_thermo(result, tmp_path):
    """Each line through command(), the state and thermo values looked at
    after every one (which must change nothing): the same table, bit for bit."""
    sim = deckrun.Simulation(output=tmp_path, stdout=io.StringIO())
    states = []
    for line in DECK.splitlines():
        sim.command(line)
        states.append(sim.state())
        sim.thermo_values()
    sim.close()
    pd.testing.assert_frame_equal(sim.thermo, result.thermo, check_exact=True)
    pd.testing.assert_frame_equal(sim.result().computes["pr"], result.computes["pr"],
                                  check_exact=True)
    end = result.simulation.state()
    np.testing.assert_array_equal(states[-1].centre, end.centre)
    assert states[0].n_particles == 0 and states[-1].step == 20


def test_commands_take_multi_line_text_and_lists(tmp_path):
    out = io.StringIO()
    sim = deckrun.Simulation(output=tmp_path, stdout=out)
    sim.commands("""variable a index 2
variable b equal 3*v_a
""")
    sim.commands(['print "${b}"', "variable a delete", "quit 4", 'print "never"'])
    assert sim.quit_status == 4
    sim.command('print "after quit"')
    assert sim.quit_status is None
    assert out.getvalue() == "6\nafter quit\n"


def test_misspelt_command_names_the_command_and_the_closest_name(tmp_path):
    sim = deckrun.Simulation(output=tmp_path, stdout=io.StringIO())
    sim.command("units si")
    with pytest.raises(DeckError) as err:
        sim.command("compres isotropic inertial 1e-4")
    exc = err.value
    assert (exc.file, exc.line, exc.col, exc.hint) == ("<command 2>", 1, 1, "compress")
    assert str(exc).splitlines() == [
        "<command 2>:1:1: error: unknown command 'compres'; did you mean 'compress'?",
        "  compres isotropic inertial 1e-4", "  ^"]
    with pytest.raises(DeckError) as err:
        sim.commands("seed 1\nmaterial r neohookean E 1e6 nu 0.5 density 1000\nseed 2\n")
    assert (err.value.file, err.value.line, err.value.col) == ("<command 3>", 2, 32)
    assert sim.seed == 1                  # the rest of the failed text was dropped
    sim.command("seed 4")                 # and the session goes on
    assert sim.seed == 4


def cli_stderr(capsys, *argv):
    capsys.readouterr()
    status = cli.main([str(a) for a in argv])
    return status, capsys.readouterr().err


def test_deck_errors_are_the_command_line_s(tmp_path, capsys):
    deck = tmp_path / "in.bad"
    deck.write_text(DECK.replace("friction   particle-particle", "friction   particle-partcle"))
    with pytest.raises(DeckError) as err:
        deckrun.run(deck, output=tmp_path / "api", stdout=io.StringIO())
    exc = err.value
    assert (exc.file, exc.line) == (str(deck), 12) and exc.col == 12
    assert exc.hint == "particle-particle"
    status, stderr = cli_stderr(capsys, deck, "-o", tmp_path / "cli", "--log", "none")
    assert status == 2 and stderr == str(exc) + "\n"


def test_run_time_failures_are_the_command_line_s(tmp_path, capsys):
    deck = tmp_path / "in.fail"
    deck.write_text("material m neohookean E 1e6 nu 0.3 density 1000\n"
                    "particles create 8 shape disk diameter 1e-3 material m\n"
                    "walls box\n"
                    "prepare jam stress 100 max_steps 1\n")
    with pytest.raises(NumericalFailure) as err:
        deckrun.run(deck, output=tmp_path / "api", stdout=io.StringIO())
    exc = err.value
    assert (exc.file, exc.line, exc.col) == (str(deck), 4, 1)
    assert str(exc).startswith(f"{deck}:4:1: error: prepare jam: not jammed after 1 steps")
    status, stderr = cli_stderr(capsys, deck, "-o", tmp_path / "cli", "--log", "none")
    # the message names the files of the last state, each in its run's folder
    same = str(exc).replace(str(tmp_path / "api"), str(tmp_path / "cli"))
    assert status == 3 and stderr == same + "\n"


def test_a_missing_deck_file(tmp_path):
    with pytest.raises(DeckError, match="deck file not found"):
        deckrun.run(tmp_path / "nope", output=tmp_path)


def test_state_arrays_have_the_documented_shapes(result):
    s = result.simulation.state()
    assert s.n_particles == N and s.step == 20 and s.time > 0
    assert s.centre.shape == (N, 2) and s.velocity.shape == (N, 2)
    assert s.diameter.shape == (N,) and s.area.shape == (N,)
    np.testing.assert_array_equal(s.diameter, [1e-3, 0.9e-3, 1e-3, 1e-3])
    assert s.soft.dtype == bool and s.soft.tolist() == [True, True, False, True]
    assert len(s.nodes) == N
    assert all(n.ndim == 2 and n.shape[1] == 2 and (len(n) > 0) == soft
               for n, soft in zip(s.nodes, s.soft))
    nc = len(s.contacts.body_a)
    assert nc > 0 and s.contacts.force.shape == (nc, 2) and s.contacts.f_n.shape == (nc,)
    assert s.walls.shape == (4, 2, 2) and s.wall_normal.shape == (4, 2)
    assert s.wall_velocity.shape == (4, 2) and s.wall_force.shape == (4,)
    assert s.box.shape == (4,) and s.box[0] < s.box[1] and s.box[2] < s.box[3]
    assert list(s.thermo) == COLUMNS
    last = result.thermo.iloc[-1]
    for name in COLUMNS:
        assert s.thermo[name] == pytest.approx(last[name], rel=1e-12)
    assert result.simulation.thermo_values(["phi"]) == {"phi": s.thermo["phi"]}


def test_state_of_an_empty_simulation(tmp_path):
    s = deckrun.Simulation(output=tmp_path).state()
    assert s.n_particles == 0 and s.centre.shape == (0, 2) and s.walls.shape == (0, 2, 2)
    assert s.nodes == () and s.thermo == {}


def test_run_is_callable_while_the_driver_is_imported():
    import deckrun.driver.scene  # noqa: F401

    assert callable(deckrun.run) and deckrun.driver.scene.Scene
    assert deckrun.Simulation.__mro__[1].__module__ == "deckrun.simulation"
