"""The restart file format (deckrun.io.restart, docs/restart.md): an .npz
that numpy loads with allow_pickle=False plus a JSON header; values round
trip bit for bit (dtypes, NaN, sharing, read-only meshes, no
re-normalisation); objects are named records (a class rename changes
nothing on disk, a field added later takes its default); the engine's
solver_state is stored whatever its keys; a format 2 file (class tags)
reads and continues bit for bit; and truncated, foreign, old (pickle) or
newer files give a clear DeckError."""

from __future__ import annotations

import io
import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from deckrun.solver.bodies import Wall
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.io.restart import (FORMAT_VERSION, HEADER_KEY, DamagedRestartFile, Decoder, Encoder,
                                NotARestartFile, RestartEncodeError, RestartVersionError,
                                load_restart, read_restart, restart_differences, write_restart)
from deckrun.settings import MeshSettings
from deckrun.testing.restart_files import with_format_version
from deckrun.simulation import MaterialSpec, Simulation

DECK = Path(__file__).resolve().parents[1] / "decks" / "checkpoint" / "in.resume"
#: format 2 (class tags), written by deckrun de81e47 from DECK with steps 8 (data/README.md)
FORMAT2_FILE = Path(__file__).resolve().parent / "data" / "format2_resume_step8.restart"


def roundtrip(value, output_dir=None, new_output_dir=None):
    enc = Encoder(output_dir)
    text = json.dumps(enc.encode(value, "v"), allow_nan=False)
    arrays = {k: np.array(a) for k, a in enc.arrays.items()}
    return Decoder(arrays, new_output_dir).decode(json.loads(text), "v")


def test_values_round_trip_bit_for_bit(tmp_path):
    shared = np.arange(6, dtype=np.int64).reshape(2, 3)
    ro = np.linspace(0, 1, 5)
    ro.setflags(write=False)
    value = {
        "f": [0.1, float("nan"), float("inf"), -0.0, 1e-300],
        "arrays": (np.array([1.5, np.nan]), np.array([2**64 - 1], np.uint64),
                   np.zeros((0, 2)), np.array([True, False]), np.asfortranarray(np.eye(3))),
        "scalars": [np.float64(0.3), np.int8(-3), np.bool_(True), 7, True, None, "text"],
        "shared": [shared, shared], "readonly": ro,
        3: "int key", ("a", 1): frozenset({"x", "y"}),
        "path": tmp_path / "out" / "p", "outside": Path("/elsewhere/q"),
        "material": MaterialSpec("rubber", "neohookean", 1e6, 0.495, 1000.0),
    }
    back = roundtrip(value, tmp_path, tmp_path / "moved")
    assert back["f"][0] == 0.1 and np.isnan(back["f"][1]) and back["f"][2] == float("inf")
    assert str(back["f"][3]) == "-0.0"
    for a, b in zip(value["arrays"], back["arrays"], strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    assert back["arrays"][4].flags.f_contiguous
    assert [type(x) for x in back["scalars"]] == [type(x) for x in value["scalars"]]
    assert back["shared"][0] is back["shared"][1]           # sharing survives
    assert not back["readonly"].flags.writeable
    assert back[3] == "int key" and back[("a", 1)] == frozenset({"x", "y"})
    assert back["path"] == tmp_path / "moved" / "out" / "p"   # relative to the output folder
    assert back["outside"] == Path("/elsewhere/q")
    assert back["material"] == value["material"]


def test_objects_are_restored_without_init():
    # a Wall normalises its normal in __post_init__: the stored bits must come back as they were
    wall = Wall((0, 0), (1, 0), (0.6, 0.8))
    wall.normal = np.array([0.6000000000000001, 0.8])
    back = roundtrip(wall)
    assert type(back) is Wall and back.normal.tobytes() == wall.normal.tobytes()


def test_code_is_not_stored():
    with pytest.raises(RestartEncodeError, match="not a type restart files hold"):
        roundtrip({"f": lambda: 0})
    with pytest.raises(RestartEncodeError, match="objects"):
        roundtrip(np.array([object()], dtype=object))
    with pytest.raises(ValueError, match="not one this deckrun reads"):
        Decoder({}).decode({"__record__": "os.system", "fields": {}})
    with pytest.raises(ValueError, match="unknown tag"):         # no class tags in format 3
        Decoder({}).decode({"__object__": "deckrun.solver.bodies.Wall", "attrs": {}})
    with pytest.raises(ValueError, match="not one restart files may hold"):
        Decoder({}, format_version=2).decode({"__object__": "os.system", "attrs": {}})


def encoded(value):
    enc = Encoder()
    return json.dumps(enc.encode(value, "v")), enc.arrays


def test_objects_are_named_records_that_survive_a_class_rename():
    wall = Wall((0, 0), (1, 0), (0.0, 1.0))
    text, arrays = encoded(wall)
    assert json.loads(text)["__record__"] == "wall" and "deckrun." not in text
    names = Wall.__qualname__, Wall.__module__
    Wall.__qualname__, Wall.__module__ = "BoundarySegment", "deckrun.solver.walls"   # a move
    try:
        again, arrays_again = encoded(wall)
    finally:
        Wall.__qualname__, Wall.__module__ = names
    assert again == text and arrays_again.keys() == arrays.keys()
    back = Decoder({k: np.array(a) for k, a in arrays.items()}).decode(json.loads(again), "v")
    assert type(back) is Wall and back.normal.tobytes() == wall.normal.tobytes()


def test_a_field_added_later_takes_its_default():
    stored = json.loads(encoded(MeshSettings(triangles=40, boundary=30))[0])
    del stored["fields"]["boundary"]            # as written before the field existed
    back = Decoder({}).decode(stored, "v")
    assert back == MeshSettings(triangles=40, boundary=None)


@pytest.fixture(scope="module")
def restart(tmp_path_factory):
    """A restart of the checkpoint test scene after a few soft steps."""
    folder = tmp_path_factory.mktemp("restart")
    interp = Interpreter(output_dir=folder, stdout=io.StringIO(), variables={"steps": ["8"]})
    interp.run_file(str(DECK))
    interp.close()
    interp.sim.scene.output.close()
    return folder / "final.restart", interp.sim


def test_a_restart_is_data(restart):
    path, _ = restart
    with np.load(path, allow_pickle=False) as archive:      # nothing pickled
        arrays = {k: archive[k] for k in archive.files}
    header = json.loads(arrays.pop(HEADER_KEY).tobytes())
    assert header["format"] == "deckrun-restart" and header["format_version"] == FORMAT_VERSION
    assert header["step"] == 8 and set(header) >= {"deckrun_version", "settings", "scene", "time"}
    assert all(a.dtype != object for a in arrays.values())
    # arrays are named after where they sit in the state
    assert "scene/engine/store/groups/0/u" in arrays
    assert "scene/engine/store/rigid/position" in arrays
    assert "scene/engine/solver_state/r" in arrays


def test_read_write_read_is_the_same_state(restart, tmp_path):
    path, original = restart
    sim = Simulation(output_dir=path.parent, stdout=io.StringIO())
    read_restart(sim, path)
    again = write_restart(sim, tmp_path / "again.restart")
    diff = restart_differences(path, again)
    # the output state too: the restart's step was written once, and a run
    # after read_restart does not record it again (thermo row, (phi, P) history)
    assert diff == []
    e0, e1 = original.scene.engine, sim.scene.engine
    for _ in range(3):
        e0.step()
        e1.step()
    for g0, g1 in zip(e0.store.groups, e1.store.groups, strict=True):
        np.testing.assert_array_equal(g0.u, g1.u)
        np.testing.assert_array_equal(g0.v, g1.v)
    np.testing.assert_array_equal(e0.store.rigid.velocity, e1.store.rigid.velocity)


def test_solver_state_is_stored_whatever_its_keys(restart, tmp_path, monkeypatch):
    """New keys of Engine.solver_state() (nested dicts, tuples, arrays, None)
    reach load_solver_state unchanged, without this module knowing them."""
    path, _ = restart
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, path)
    engine = type(sim.scene.engine)
    extra = {"nested": {"k": (np.arange(3.0), 2, None, True)}, "h_list": [1e-6, 2e-6],
             "empty": {}, "flag": False}
    real = engine.solver_state
    monkeypatch.setattr(engine, "solver_state", lambda self: dict(real(self), extra=extra))
    write_restart(sim, tmp_path / "extra.restart")
    seen = {}
    load = engine.load_solver_state
    monkeypatch.setattr(engine, "load_solver_state",
                        lambda self, state: (seen.update(state), load(self, state)))
    read_restart(Simulation(output_dir=tmp_path, stdout=io.StringIO()), tmp_path / "extra.restart")
    got = seen["extra"]
    assert got["nested"]["k"][0].tobytes() == extra["nested"]["k"][0].tobytes()
    assert got["nested"]["k"][1:] == (2, None, True) and isinstance(got["nested"]["k"], tuple)
    assert got["h_list"] == [1e-6, 2e-6] and got["empty"] == {} and got["flag"] is False


def expect_error(path, match, kind=DeckError):
    with pytest.raises(kind, match=match) as info:
        read_restart(Simulation(output_dir=Path(path).parent, stdout=io.StringIO()), path)
    return info.value


def test_truncated_foreign_old_and_newer_files_are_refused(restart, tmp_path):
    path, _ = restart
    data = path.read_bytes()
    (tmp_path / "cut.restart").write_bytes(data[: len(data) // 2])
    expect_error(tmp_path / "cut.restart", "damaged or truncated", DamagedRestartFile)
    (tmp_path / "text.restart").write_text("units si\n")
    expect_error(tmp_path / "text.restart", "not a deckrun restart file", NotARestartFile)
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    expect_error(tmp_path / "other.npz", "not a deckrun restart file", NotARestartFile)
    (tmp_path / "old.restart").write_bytes(pickle.dumps({"magic": "deckrun-restart", "format": 1}))
    expect_error(tmp_path / "old.restart", "format 1, a pickle", RestartVersionError)
    expect_error(tmp_path / "missing.restart", "file not found", NotARestartFile)
    # a newer format version: the same archive with the header's version raised
    with_format_version(path, tmp_path / "new.restart", FORMAT_VERSION + 1)
    err = expect_error(tmp_path / "new.restart", f"format {FORMAT_VERSION + 1}", RestartVersionError)
    assert "upgrade deckrun" in err.message
    # a damaged member (bad CRC)
    raw = bytearray(data)
    k = raw.find(b"scene/engine/store/groups/0/u.npy")
    k = raw.find(b"\x93NUMPY", k) + 200
    raw[k] ^= 0xFF
    (tmp_path / "crc.restart").write_bytes(bytes(raw))
    expect_error(tmp_path / "crc.restart", "damaged", DamagedRestartFile)
    # records this deckrun does not declare (a file of a newer deckrun that kept the version)
    with np.load(path, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files}
    text = arrays.pop(HEADER_KEY).tobytes().decode().replace('"__record__":"wall"',
                                                               '"__record__":"moving_wall"')
    with open(tmp_path / "unknown.restart", "wb") as handle:
        np.savez(handle, **{HEADER_KEY: np.frombuffer(text.encode(), np.uint8)}, **arrays)
    expect_error(tmp_path / "unknown.restart", "record 'moving_wall' is not one this deckrun",
                 DamagedRestartFile)
    # a format 3 file labelled format 2: its records are not format 2 class tags
    text = text.replace(f'"format_version":{FORMAT_VERSION}', '"format_version":2')
    with open(tmp_path / "mislabelled.restart", "wb") as handle:
        np.savez(handle, **{HEADER_KEY: np.frombuffer(text.encode(), np.uint8)}, **arrays)
    expect_error(tmp_path / "mislabelled.restart", "not readable by this deckrun",
                 DamagedRestartFile)


def test_read_restart_of_a_bad_file_is_one_line_without_traceback(tmp_path):
    (tmp_path / "bad.restart").write_bytes(b"PK\x03\x04 not really a zip")
    deck = tmp_path / "in.read"
    deck.write_text("read_restart bad.restart\nrun 1\n")
    proc = subprocess.run([sys.executable, "-m", "deckrun", str(deck), "-o", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    # at the FILE argument
    assert "in.read:1:14: error: read_restart:" in proc.stderr and "truncated" in proc.stderr


def test_restored_groups_share_the_process_mesh(restart, tmp_path):
    """A particle added after read_restart joins its group (groups are matched
    by mesh identity), as in the run that wrote the restart."""
    path, original = restart
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, path)
    scene = sim.scene
    for grp in scene.engine.store.groups:
        gid = int(grp.ids[0])
        assert grp.mesh is scene.mesh_for(scene.particles[gid])
        assert grp.elements is grp.mesh.elements or not np.shares_memory(grp.elements, grp.mesh.elements)
    groups = len(scene.engine.store.groups)
    sim.add_particle("disk", None, 0.01, 0.01, 1e-3, 0.0, "rubber", False, (0.0, 0.0))
    assert len(scene.engine.store.groups) == groups


def test_a_format2_restart_reads_and_continues_bit_for_bit(restart, tmp_path):
    """A restart of the class-tag format, written by the last writer of format
    2, reads into the same state as this code's run of the same deck (written
    again, it is the same file bit for bit), and the run continues the same."""
    path, original = restart
    assert load_restart(FORMAT2_FILE)[0]["format_version"] == 2
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, FORMAT2_FILE)
    assert restart_differences(path, write_restart(sim, tmp_path / "again.restart")) == []
    fresh = Simulation(output_dir=tmp_path / "fresh", stdout=io.StringIO())
    read_restart(fresh, path)
    e0, e1 = fresh.scene.engine, sim.scene.engine
    for _ in range(3):
        e0.step()
        e1.step()
    for g0, g1 in zip(e0.store.groups, e1.store.groups, strict=True):
        assert g0.u.tobytes() == g1.u.tobytes() and g0.v.tobytes() == g1.v.tobytes()
    assert e0.store.rigid.velocity.tobytes() == e1.store.rigid.velocity.tobytes()


def as_written_before_the_move(header):
    """A format 2 ``header`` as deckrun wrote it before deckrun 0.2 moved the
    classes: the old module tags, ``Material.kind``, ``MeshSettings.element``
    and the NLGS norm spelt "Quad"."""
    old_modules = {"deckrun.run.": "deckrun.study.", "deckrun.solver.bodies.": "deckrun.bodies.",
                   "deckrun.settings.": "deckrun.simulation."}
    renamed = {"deckrun.fem.material.Material": ("model", "kind"),
               "deckrun.settings.MeshSettings": ("formulation", "element")}

    def walk(v):
        if isinstance(v, list):
            return [walk(x) for x in v]
        if not isinstance(v, dict):
            return v
        out = {k: walk(x) for k, x in v.items()}
        tag = out.get("__object__")
        if isinstance(tag, str):
            if tag in renamed:
                new, old = renamed[tag]
                out["attrs"] = {old if k == new else k: x for k, x in out["attrs"].items()}
            for new, old in old_modules.items():
                if tag.startswith(new):
                    out["__object__"] = old + tag[len(new):]
        return out

    old = walk(header)
    old["scene"]["__dict__"]["engine"]["__dict__"]["settings"]["__dict__"]["norm"] = "Quad"
    return old


def test_a_restart_of_the_earlier_layout_still_reads(restart, tmp_path):
    path, _ = restart
    with np.load(FORMAT2_FILE, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files}
    header = json.loads(arrays.pop(HEADER_KEY).tobytes())
    text = json.dumps(as_written_before_the_move(header))
    assert "deckrun.study.scene.Particle" in text and "deckrun.bodies.SoftGroup" in text
    assert '"kind"' in text and '"element"' in text and "deckrun.run." not in text
    old = tmp_path / "old.restart"
    with open(old, "wb") as handle:              # np.savez appends .npz to a path
        np.savez(handle, **{HEADER_KEY: np.frombuffer(text.encode(), np.uint8)}, **arrays)
    sim = Simulation(output_dir=path.parent, stdout=io.StringIO())
    read_restart(sim, old)
    assert restart_differences(path, write_restart(sim, tmp_path / "again.restart")) == []
    assert sim.scene.engine.settings.norm == "quad"
