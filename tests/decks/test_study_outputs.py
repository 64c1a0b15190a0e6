"""The compaction study's plumbing on a tiny scene: a packing read from CSV
(as from LMGC90 or YADE), every compute style written to CSV, run.json,
restart continuing bit for bit, and the progress estimate."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from deckrun.io.restart import restart_differences

from deckrun.analysis.registry import COMPUTE_STYLES
from deckrun.geometry import random_packing, write_packing_csv
from deckrun.interpreter import Interpreter
from deckrun.io.run_layout import RUN_INFO_FILE, RUN_INFO_KEYS
from deckrun.driver.outputs import Progress

HEADER = """units      si
seed       5
material   rubber neohookean E 1e6 nu 0.495 density 1000
particles  read {packing} material rubber
friction   particle-particle 0.2 particle-wall 0.0
walls      box
prepare    jam stress 100
compress   isotropic inertial 1e-2
thermo     10 step phi P PE Z
"""


@pytest.fixture(scope="module")
def packing_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("packing")
    pk = random_packing(10, shape="disk", n_sides=0, mean_diameter=1e-3,
                        rng=np.random.default_rng(3))
    path = folder / "sample.csv"
    write_packing_csv(path, pk, comment="ten disks, as another code would write them")
    return path, pk


def run(text, folder):
    deck = folder / "in.deck"
    deck.write_text(text)
    interp = Interpreter(output_dir=folder, stdout=io.StringIO())
    interp.run_file(str(deck))
    interp.close()
    return interp


def test_packing_read_from_csv_is_the_packing(tmp_path, packing_file):
    path, pk = packing_file
    interp = run(HEADER.format(packing=path).split("prepare")[0], tmp_path)
    scene = interp.sim.scene
    assert len(scene.particles) == pk.n
    assert np.allclose(scene.engine.particle_summary().centroid, pk.centres, rtol=0, atol=1e-15)
    assert np.allclose([p.diameter for p in scene.particles], pk.diameters)
    assert np.allclose(scene.box, pk.box)


def test_every_compute_style_writes_its_csv(tmp_path, packing_file):
    path, _ = packing_file
    lines = [f"compute c_{s} {s} every 10" for s in COMPUTE_STYLES]
    # the style's options reach the evaluation and the CSV
    lines += ["compute fp7 force_pdf every 10 bins 7 scale log include_walls yes",
              "compute ps_sum particle_stress every 10 output summary"]
    interp = run(HEADER.format(packing=path) + "\n".join(lines) + "\nrun 30\n", tmp_path)
    step = interp.sim.scene.engine.step_count
    with open(tmp_path / f"fp7_{step:06d}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 7
    ratios = [float(r["bin_right"]) / float(r["bin_left"]) for r in rows]
    assert max(ratios) == pytest.approx(min(ratios), rel=1e-9) and ratios[0] > 1   # log bins
    with open(tmp_path / "ps_sum.csv", newline="") as handle:
        summary = list(csv.reader(handle))
    assert summary[0] == ["step", "time", "mean_P_i", "SD_rel", "n"] and len(summary) >= 2
    for style in COMPUTE_STYLES:
        scalar = tmp_path / f"c_{style}.csv"
        table = tmp_path / f"c_{style}_{step:06d}.csv"
        assert scalar.exists() or table.exists(), style
        with open(scalar if scalar.exists() else table, newline="") as handle:
            rows = list(csv.reader(handle))
        assert len(rows) >= 2, style           # a header and at least one row
    info = json.loads((tmp_path / RUN_INFO_FILE).read_text())
    assert set(info) <= set(RUN_INFO_KEYS)            # the readers know every key
    assert info["shape"] == "disk" and info["mu"] == 0.2 and info["n_particles"] == 10
    assert 0.5 < info["phi_jam"] < 0.9


@pytest.mark.parametrize("inertial", ["1e-2", "1e-4"], ids=["dynamic", "quasistatic"])
def test_restart_continues_bit_for_bit(tmp_path, packing_file, inertial):
    """Dynamic and quasi-static (whose K_eff factorisations are kept across
    steps, and rebuilt from the restart: tests/unit/test_factor_reuse.py)."""
    path, _ = packing_file
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    header = HEADER.format(packing=path).replace("inertial 1e-2", f"inertial {inertial}")
    a = run(header + "run 10\nwrite_restart state.bin\nrun 15\n"
            "write_restart final.bin\n", tmp_path / "a")
    b = run(f"read_restart {tmp_path / 'a' / 'state.bin'}\nrun 15\nwrite_restart final.bin\n",
            tmp_path / "b")
    ea, eb = a.sim.scene.engine, b.sim.scene.engine
    assert ea.step_count == eb.step_count and ea.time == eb.time
    # the whole state, bit for bit: every body (rigid and soft), wall,
    # contact reaction, counter and setting (not just the soft groups that
    # happen to exist on both sides)
    assert len(ea.store.groups) == len(eb.store.groups) and ea.store.nbody == eb.store.nbody
    assert restart_differences(tmp_path / "a" / "final.bin", tmp_path / "b" / "final.bin") == []
    if inertial == "1e-4":
        assert ea.integrator.name == "quasistatic" and eb.last_stats.bodies_kept > 0


def test_progress_follows_the_until_quantity():
    p = Progress("PE >= 0.3", max_steps=1000, stream=io.StringIO())
    p.update(0, {"PE": 0.0})
    assert p.update(10, {"PE": 0.15}) == pytest.approx(0.5)
    assert "50.0%" in p.text()
    # P/E from a jammed state spans decades: the mean of the square of the
    # log-fraction and the linear fraction
    r = Progress("PE >= 0.3", max_steps=10 ** 6, stream=io.StringIO())
    r.update(0, {"PE": 1e-4})
    r.update(1, {"PE": 2e-5})                 # the lowest value is the start
    half_way = (2e-5 * 0.3) ** 0.5            # half the decades
    assert r.update(2, {"PE": half_way}) == pytest.approx(
        0.5 * (0.25 + (half_way - 2e-5) / (0.3 - 2e-5)))
    q = Progress("phi > 0.5 && PE < 1", max_steps=200, stream=io.StringIO())
    assert q.update(50, {}) == pytest.approx(0.25)        # not NAME op NUMBER: steps
