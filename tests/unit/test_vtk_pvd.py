"""PVD series and the atomic-write helper."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from deckrun.io.atomic import atomic_open, atomic_path
from deckrun.io.pvd import PvdSeries, read_pvd
from deckrun.io.vtk_output import write_particles_vtu


def datasets(path):
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_series_lists_times_in_order_and_resumes(tmp_path):
    out = tmp_path / "out"
    pvd = PvdSeries(out / "pentagons.pvd")
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    times = [0.0, 1e-4, 2.5e-4 + 1e-19, 1.0 / 3.0]
    for k, t in enumerate(times):
        vtu = write_particles_vtu(out / f"pentagons_{k:06d}.vtu", points, [[0, 1, 2]], "T3")
        pvd.add(t, vtu.name)
    got = datasets(out / "pentagons.pvd")
    assert [t for t, _ in got] == times                # exact: repr keeps every digit
    assert [f for _, f in got] == [f"pentagons_{k:06d}.vtu" for k in range(4)]
    assert sorted(p.name for p in out.iterdir()) == ["pentagons.pvd"] + \
        [f"pentagons_{k:06d}.vtu" for k in range(4)]

    again = PvdSeries(out / "pentagons.pvd")           # a continued run
    assert again.times == times
    again.truncate(1e-4)                               # restart from t = 1e-4
    again.add(2e-4, "pentagons_000002.vtu")
    assert [t for t, _ in datasets(out / "pentagons.pvd")] == [0.0, 1e-4, 2e-4]
    fresh = PvdSeries(out / "pentagons.pvd", resume=False)
    assert len(fresh) == 0


def test_paths_are_stored_relative_to_the_pvd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    pvd = PvdSeries("out/run.pvd")
    pvd.add(0.5, "out/run_000001.vtu")
    pvd.add(0.6, tmp_path / "out" / "sub" / "run_000002.vtu")
    assert [e.file for e in read_pvd("out/run.pvd")] == ["run_000001.vtu", "sub/run_000002.vtu"]


def test_time_going_back_is_refused_and_same_time_replaces(tmp_path):
    pvd = PvdSeries(tmp_path / "s.pvd")
    pvd.add(1.0, "a.vtu")
    pvd.add(1.0, "b.vtu")
    assert [e.file for e in pvd.entries] == ["b.vtu"]
    with pytest.raises(ValueError, match="truncate"):
        pvd.add(0.5, "c.vtu")


def test_not_a_pvd_is_reported(tmp_path):
    bad = tmp_path / "bad.pvd"
    bad.write_text("<VTKFile type='UnstructuredGrid'/>")
    with pytest.raises(ValueError, match="Collection"):
        PvdSeries(bad)


def test_atomic_helpers(tmp_path):
    target = tmp_path / "deep" / "file.txt"
    with atomic_open(target) as f:
        f.write("one")
    assert target.read_text() == "one"
    with pytest.raises(RuntimeError):
        with atomic_open(target) as f:
            f.write("two, torn")
            raise RuntimeError("killed")
    assert target.read_text() == "one"
    with pytest.raises(FileNotFoundError):
        with atomic_path(target):
            pass                                   # nothing written
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.name.startswith(".")
        tmp.write_bytes(b"three")
    assert target.read_bytes() == b"three"
    assert [p.name for p in target.parent.iterdir()] == ["file.txt"]
    with pytest.raises(ValueError):
        with atomic_open(target, "a"):
            pass
