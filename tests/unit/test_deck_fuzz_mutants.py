"""Bad input at scale, CI-sized: seeded mutants of the shipped decks
(``deckrun.testing.deck_mutants``; the 10,000 of ``benchmarks/fuzz_decks.py``)
through ``deckrun DECK --check`` and a short run give no traceback and no
error without file:line:col; and the broken files a deck names (meshes,
packings, restart files, includes) are named errors at check time, at
the FILE argument."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from deckrun.deck.diagnostics import first_line
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.io.restart import FORMAT_VERSION
from deckrun.testing.restart_files import with_format_version
from deckrun.testing.deck_mutants import (POSITIONED, Tally, describe, mutants, prepare_folder,
                                          run_cli, run_mutant)

ROOT = Path(__file__).resolve().parents[2]
RESTART = ROOT / "tests" / "unit" / "data" / "format2_resume_step8.restart"


@pytest.fixture(scope="module")
def fuzz_folder(tmp_path_factory):
    return prepare_folder(tmp_path_factory.mktemp("fuzz"), warm_up=False)


def failures(tally: Tally) -> str:
    return "\n\n".join(describe(m, v) for m, v in tally.tracebacks + tally.unpositioned)


def test_mutants_are_the_same_for_the_same_seed():
    a, b = mutants(50, seed=5), mutants(50, seed=5)
    assert [m.data for m in a] == [m.data for m in b]
    assert [m.data for m in a] != [m.data for m in mutants(50, seed=6)]
    assert {e for m in mutants(400, seed=5) for e in m.edits} >= {
        "delete_token", "misspell_command", "bad_number", "bad_expansion", "open_quote",
        "truncate_line", "bad_file", "garbage"}


def test_check_of_300_mutants_has_no_traceback_and_every_error_has_a_position(fuzz_folder):
    tally = Tally()
    for mutant in mutants(300, seed=31):
        tally.add(mutant, run_mutant(mutant, fuzz_folder, short_run=False))
    assert not tally.tracebacks and not tally.unpositioned, failures(tally)
    assert tally.rejected_by_check > 100 and tally.passed > 10, tally.report()


def test_short_runs_of_mutants_that_pass_check(fuzz_folder):
    tally = Tally()
    ran = 0
    for mutant in mutants(200, seed=32):
        verdicts = run_mutant(mutant, fuzz_folder, short_run=ran < 8, timeout=60.0)
        ran += len(verdicts) > 1
        tally.add(mutant, verdicts)
    assert ran == 8
    assert not tally.tracebacks and not tally.unpositioned, failures(tally)


# ---------------------------------------------------------------- what the fuzzer found

def cli(argv):
    """(exit status, stderr) of ``deckrun ARGV`` in this process."""
    verdict = run_cli([str(a) for a in argv], "test")
    assert verdict.traceback is None, verdict.traceback
    return verdict.status, verdict.stderr


def test_a_deck_that_is_not_utf8_is_an_error_at_its_first_bad_byte(tmp_path):
    deck = tmp_path / "in.bin"
    deck.write_bytes(b"units si\nseed 1 \xff\xfe\n")
    status, err = cli([deck, "--check"])
    assert status == 2
    assert err.splitlines()[0] == (f"{deck}:2:8: error: not UTF-8 text: byte 0xff (a binary "
                                   f"file, or text saved in another encoding; save the deck "
                                   f"as UTF-8)")
    (tmp_path / "bin.inc").write_bytes(b"\x00\x80")
    deck.write_text("include bin.inc\n")
    status, err = cli([deck, "--check"])
    assert status == 2
    assert err.startswith(f"{tmp_path / 'bin.inc'}:1:2: error: not UTF-8 text: byte 0x80")


def test_a_huge_loop_variable_takes_no_memory():
    out = io.StringIO()
    Interpreter(stdout=out).run_text(
        "variable i loop 99999999999999 pad\nprint ${i}\nnext i\nprint ${i}\n")
    assert out.getvalue().split() == ["00000000000001", "00000000000002"]
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_text("variable i loop 99999999999999999999\n", "t.deck")
    assert first_line(info.value).startswith("t.deck:1:17: error: value out of range for "
                                             "'variable' loop")


@pytest.mark.parametrize("line, col, value", [
    ("timestep 1e308", 10, "1e308"), ("timestep 1e-320", 10, "1e-320"),
    ("gravity 0 -1e31", 11, "-1e31")])
def test_numbers_of_absurd_magnitude_are_range_errors(line, col, value):
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_text(line + "\n", "t.deck")
    assert first_line(info.value).startswith(f"t.deck:1:{col}: error: value out of range")
    assert f"{value} is not 0 or of magnitude in [1e-30, 1e+30]" in info.value.message


def test_a_mesh_of_more_triangles_than_a_mesher_makes_in_seconds_is_refused():
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_text("mesh triangles 2147483648\n", "t.deck")
    assert first_line(info.value) == ("t.deck:1:16: error: value out of range for 'triangles' "
                                      "of 'mesh': 2147483648 is not in [1, 100000]")


def test_broad_phase_of_bodies_absurdly_far_apart():
    from deckrun.contact.broad_phase_kernels import grid_pairs_kernel

    boxes = np.array([[0.0, 0.0, 1e-3, 1e-3], [1e29, 0.0, 1e29 + 1e-3, 1e-3],
                      [5e-4, 0.0, 1.5e-3, 1e-3]])
    pairs = grid_pairs_kernel(boxes, 1e-4)
    assert sorted(map(tuple, pairs.tolist())) == [(0, 2)]


def test_a_thermo_value_after_particles_were_added_to_a_run(tmp_path):
    out = io.StringIO()
    Interpreter(output_dir=tmp_path, stdout=out).run_text(
        "material r neohookean E 1e6 density 1000\nmesh triangles 24\n"
        "particle add shape disk x 0 y 0 diameter 1e-3 material r\nrun 1\n"
        "particle add shape disk x 2e-3 y 0 diameter 1e-3 material r\n"
        "variable n equal phi\nprint \"phi ${n}\"\n", "t.deck")
    assert out.getvalue().splitlines()[-1].startswith("phi ")


def test_an_output_path_the_system_refuses_is_an_error_at_its_command(tmp_path):
    deck = tmp_path / "in.out"
    (tmp_path / "taken").mkdir()
    deck.write_text('units si\nprint "x" file taken\n')
    status, err = cli([deck, "-o", tmp_path])
    assert status == 3
    assert err.splitlines()[0] == f"{deck}:2:1: error: Is a directory: '{tmp_path / 'taken'}'"


# ---------------------------------------------------------------- mesh files

def square_grid(nx, ny):
    """Nodes of an (nx+1) x (ny+1) grid and its 2 nx ny ccw triangles."""
    xs, ys = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0))
    nodes = np.column_stack((xs.ravel(), ys.ravel(), np.zeros(xs.size)))
    tri = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            tri += [(a, a + 1, a + nx + 2), (a, a + nx + 2, a + nx + 1)]
    return nodes, np.array(tri)


def check_error(folder, line):
    """(exit status, first stderr line) of ``deckrun --check`` of a one-line deck."""
    deck = folder / "in.check"
    deck.write_text(line + "\n")
    status, err = cli([deck, "--check", "-o", folder])
    return status, (err.splitlines() or [""])[0].replace(f"{deck}:", "DECK:")


def test_check_reads_the_mesh_one_clockwise_element_of_24(tmp_path):
    nodes, tri = square_grid(4, 3)
    tri[3] = tri[3, [0, 2, 1]]
    meshio.write_points_cells(str(tmp_path / "g.vtu"), nodes, [("triangle", tri)])
    assert check_error(tmp_path, "mesh read g.vtu") == (2, (
        "DECK:1:11: error: mesh file 'g.vtu': element 3 is clockwise while 23 of 24 elements "
        "are not: the mesh is inverted or folded (orient every element the same way)"))


def gmsh22(nodes, triangles, extra=""):
    """A gmsh 2.2 ASCII file of ``nodes`` (k, 2 or 3) and 0-based ``triangles``."""
    lines = ["$MeshFormat", "2.2 0 8", "$EndMeshFormat", "$Nodes", str(len(nodes))]
    lines += [f"{k + 1} {p[0]} {p[1]} 0" for k, p in enumerate(nodes)]
    lines += ["$EndNodes", "$Elements", str(len(triangles))]
    lines += [f"{k + 1} 2 2 0 1 {' '.join(str(i + 1) for i in t)}" for k, t in enumerate(triangles)]
    return "\n".join(lines + ["$EndElements"]) + "\n" + extra


def broken_meshes():
    """name -> (file text, expected message after 'mesh file '<name>'...')."""
    nodes, tri = square_grid(2, 2)
    good = gmsh22(nodes, tri)
    nan = nodes.copy()
    nan[4, 1] = np.nan
    inverted = tri.copy()
    inverted[5] = inverted[5, [0, 2, 1]]
    return {
        "truncated.msh": (good[: len(good) // 2], "cannot read mesh file 'truncated.msh': "
                          "damaged or truncated ($Nodes not closed by $EndNodes.)"),
        "cut_in_elements.msh": (good[:-30], "cannot read mesh file 'cut_in_elements.msh': "
                                "damaged"),
        "nan.msh": (gmsh22(nan, tri), "mesh file 'nan.msh': node 4 has a non-finite coordinate"),
        "inverted.msh": (gmsh22(nodes, inverted), "mesh file 'inverted.msh': element 5 is "
                         "clockwise while 7 of 8 elements are not"),
        "duplicate.msh": (gmsh22(nodes, np.vstack([tri, tri[2]])), "mesh file 'duplicate.msh': "
                          "elements 2 and 8 are the same triangle (nodes 1, 2, 5)"),
        # an outline of line cells that does not close, without triangles
        "open.msh": (good.replace("$Elements\n8\n", "$Elements\n2\n").split("1 2 2 0 1")[0]
                     + "1 1 2 0 1 1 2\n2 1 2 0 1 2 3\n$EndElements\n",
                     "mesh file 'open.msh': no triangle cells (found: line)"),
        # a ring: the boundary is two loops
        "hole.msh": (gmsh22(*square_grid(3, 3)[:1], np.delete(square_grid(3, 3)[1], [8, 9], 0)),
                     "mesh file 'hole.msh': the mesh has 1 hole(s)"),
        "empty.msh": ("", "cannot read mesh file 'empty.msh': the file is empty"),
        "deck.msh": ("units si\nseed 1\n", "cannot read mesh file 'deck.msh': not readable as "
                     "ansys or gmsh"),
        "binary.vtu": (bytes(range(256)).decode("latin-1"), "cannot read mesh file 'binary.vtu': "),
    }


@pytest.mark.parametrize("name", sorted(broken_meshes()))
def test_a_broken_mesh_is_a_named_error_at_check_time(tmp_path, name):
    text, message = broken_meshes()[name]
    (tmp_path / name).write_bytes(text.encode("latin-1"))
    status, line = check_error(tmp_path, f"mesh read {name} name g")
    assert status == 2
    assert line.startswith(f"DECK:1:11: error: {message}"), line


def test_a_mesh_read_says_nothing_of_meshio_warnings(tmp_path):
    """meshio warns (through rich, on stderr) about data it skips; a mesh it
    reads is read silently, in --check and in a run."""
    nodes, tri = square_grid(2, 2)
    # three tags per element: meshio keeps two and warns about the third
    text = gmsh22(nodes, tri).replace(" 2 2 0 1 ", " 2 3 0 1 7 ")
    (tmp_path / "g.msh").write_text(text)
    with io.StringIO() as sink:
        import contextlib
        with contextlib.redirect_stderr(sink):
            meshio.read(tmp_path / "g.msh")
        assert "Warning" in sink.getvalue()      # the file does make meshio warn
    deck = tmp_path / "in.mesh"
    deck.write_text("mesh read g.msh\n")
    for extra in (["--check"], ["-o", tmp_path / "out"]):
        proc = subprocess.run([sys.executable, "-m", "deckrun", str(deck)] + [str(a) for a in extra],
                              capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == ""


# ---------------------------------------------------------------- packings, restarts

def test_check_reads_the_packing(tmp_path):
    (tmp_path / "p.csv").write_text("x,y,diameter\n0,0,1e-3\nnan,0,1e-3\n")
    status, line = check_error(tmp_path, "material r neohookean E 1e6\n"
                               "particles read p.csv material r")
    assert (status, line) == (2, "DECK:2:16: error: packing file p.csv:3: column 'x': 'nan' is "
                                 "not a finite number")
    (tmp_path / "p.csv").write_bytes(b"x,y,diameter\n0,0,\xff\n")
    status, line = check_error(tmp_path, "material r neohookean E 1e6\n"
                               "particles read p.csv material r")
    assert status == 2 and line.startswith("DECK:2:16: error: packing file p.csv: not a "
                                           "packing CSV: byte 0xff")


def bad_restarts(folder):
    """name -> expected words of the message, the files written in ``folder``."""
    data = RESTART.read_bytes()
    (folder / "cut.restart").write_bytes(data[: len(data) // 3])
    (folder / "text.restart").write_text("units si\n")
    np.savez(folder / "other.npz", x=np.arange(3))
    with_format_version(RESTART, folder / "new.restart", FORMAT_VERSION + 1)
    return {"cut.restart": "is damaged or truncated", "text.restart": "is not a deckrun restart",
            "other.npz": "not a deckrun restart file", "new.restart": "upgrade deckrun"}


def test_read_restart_of_bad_files_at_check_time_and_in_a_run(tmp_path):
    for name, words in bad_restarts(tmp_path).items():
        status, line = check_error(tmp_path, f"read_restart {name}")
        assert status == 2 and line.startswith("DECK:1:14: error: read_restart: "), line
        assert words in line
        deck = tmp_path / "in.run"
        deck.write_text(f"read_restart {name}\nrun 1\n")
        status, err = cli([deck, "-o", tmp_path / "out"])
        assert status == 2 and err.startswith(f"{deck}:1:14: error: read_restart: "), err
        assert words in err.splitlines()[0]
    shutil.copy(RESTART, tmp_path / "good.restart")
    assert check_error(tmp_path, "read_restart good.restart") == (0, "")
    # a file the deck writes before it reads it is not there yet at check time
    assert check_error(tmp_path, "write_restart later.restart\nread_restart later.restart") == (0, "")
    assert check_error(tmp_path, "read_restart nothing.restart") == (
        2, "DECK:1:14: error: file not found: 'nothing.restart'")


def test_resume_from_a_bad_checkpoint_is_a_clean_message(tmp_path):
    """--resume whose checkpoint is truncated, not a restart or of a newer
    format: skipped with a warning saying why (the run starts afresh); a
    damaged checkpoint index: exit 2 with a message. Never a traceback."""
    from deckrun.io.checkpoint import INDEX_FORMAT, INDEX_NAME

    deck = tmp_path / "in.t"
    deck.write_text("units si\n")
    for name, words in bad_restarts(tmp_path).items():
        out = tmp_path / f"run_{name}"
        out.mkdir()
        shutil.copy(tmp_path / name, out / name)
        (out / INDEX_NAME).write_text(json.dumps({"format": INDEX_FORMAT, "checkpoints": [
            {"file": name, "step": 6}]}))
        status, err = cli([deck, "--resume", "-o", out])
        assert status == 0, err
        assert err.startswith("deckrun: warning: skipping checkpoint: --resume: ") and words in err
        assert "running from the start" in err
    for index in ([{"step": 6}], [3], 3):
        (out / INDEX_NAME).write_text(json.dumps({"format": INDEX_FORMAT, "checkpoints": index}))
        status, err = cli([deck, "--resume", "-o", out])
        assert status == 2 and "checkpoint index" in err and "is damaged" in err, err
    (out / INDEX_NAME).write_bytes(b"\x00garbage")
    status, err = cli([deck, "--resume", "-o", out])
    assert status == 2 and "cannot read the checkpoint index" in err


def test_positioned_pattern():
    assert POSITIONED.match("in.deck:3:14: error: x")
    assert not POSITIONED.match("error: x") and not POSITIONED.match("in.deck:3: error: x")
