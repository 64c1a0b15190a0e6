"""Periodic checkpoints and ``deckrun DECK --resume`` (issue 11).

A run killed with SIGKILL mid-way, or stopped by Ctrl-C (SIGINT), and then
resumed ends in exactly the state of an uninterrupted run -- every body,
rigid and soft, the walls, time and step, bit for bit -- and writes the
same thermo.csv rows, compute CSV and .pvd series (each time once). A deck
whose loops read thermo values resumes too (its reads are replayed).
"""

from __future__ import annotations

import csv
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from deckrun.errors import DeckError
from deckrun.io.checkpoint import INDEX_NAME, plan_resume, read_index
from deckrun.io.pvd import read_pvd
from deckrun.io.restart import read_restart, restart_differences
from deckrun.simulation import Simulation
from deckrun.testing.killed_runs import run_checkpointed

HERE = Path(__file__).parent / "checkpoint"
DECK = HERE / "in.resume"
LOOP = HERE / "in.loop"


def deckrun(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "deckrun", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def start_and_stop(outdir: Path, signum: int, min_step: int, *extra):
    """Start the deck; once a checkpoint at step >= min_step is listed,
    send ``signum``. Returns (exit status, stderr)."""
    proc = subprocess.Popen([sys.executable, "-m", "deckrun", str(DECK), "-o", str(outdir), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    try:
        while True:
            entries = read_index(outdir) if (outdir / INDEX_NAME).exists() else []
            if entries and entries[-1]["step"] >= min_step:
                break
            if proc.poll() is not None:
                pytest.fail(f"the run ended before it could be stopped: {proc.stderr.read()}")
            if time.monotonic() > deadline:
                pytest.fail("no checkpoint appeared")
            time.sleep(0.002)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


def load(path) -> Simulation:
    sim = Simulation(output_dir=Path(path).parent, stdout=io.StringIO())
    read_restart(sim, path)
    return sim


def assert_same_state(a, b):
    """Every body (rigid and soft), the walls, time and step, bit for bit."""
    assert restart_differences(a, b) == []
    ea, eb = load(a).scene.engine, load(b).scene.engine
    assert (ea.step_count, ea.time) == (eb.step_count, eb.time)
    ra, rb = ea.store.rigid, eb.store.rigid
    assert len(ra) == 2 and len(ea.store.groups) >= 1
    for name in ("ids", "position", "angle", "velocity"):
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))
    for ga, gb in zip(ea.store.groups, eb.store.groups, strict=True):
        for name in ("ids", "X", "u", "v", "f_int"):
            np.testing.assert_array_equal(getattr(ga, name), getattr(gb, name))
    for wa, wb in zip(ea.store.walls, eb.store.walls, strict=True):
        for name in ("a", "b", "normal", "velocity"):
            np.testing.assert_array_equal(getattr(wa, name), getattr(wb, name))
    np.testing.assert_array_equal(ea.contact_forces().force, eb.contact_forces().force)


def assert_same_outputs(a: Path, b: Path):
    """thermo.csv, the scalar compute and the dump series are the same files."""
    assert (a / "thermo.csv").read_bytes() == (b / "thermo.csv").read_bytes()
    assert (a / "pr.csv").read_bytes() == (b / "pr.csv").read_bytes()
    with open(a / "thermo.csv", newline="") as handle:
        steps = [int(r["step"]) for r in csv.DictReader(handle)]
    assert steps == sorted(set(steps))                     # every row once, in order
    times = [e.time for e in read_pvd(a / "out" / "p.pvd")]
    assert times == sorted(set(times))                     # each time held once
    assert read_pvd(a / "out" / "p.pvd") == read_pvd(b / "out" / "p.pvd")
    assert sorted(p.name for p in (a / "out").glob("p_*.vtu")) == \
        sorted(p.name for p in (b / "out").glob("p_*.vtu"))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    # --resume in a folder without checkpoints runs from the start
    proc = deckrun(DECK, "-o", out, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert "no checkpoint" in proc.stderr and "Traceback" not in proc.stderr
    return out


def test_sigkill_then_resume_is_bit_for_bit(tmp_path, uninterrupted):
    status, err = start_and_stop(tmp_path, signal.SIGKILL, min_step=30)
    assert status == -signal.SIGKILL
    assert not (tmp_path / "final.restart").exists()       # killed mid-way
    entries = read_index(tmp_path)
    assert 1 <= len(entries) <= 2 and all(Path(e["file"]).exists() for e in entries)
    proc = deckrun(DECK, "-o", tmp_path, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert "resumed from" in proc.stderr
    entries = read_index(tmp_path)
    assert [e["step"] for e in entries] == [50, 60]        # the newest two, nothing else
    assert sorted(p.name for p in (tmp_path / "ck").iterdir()) == \
        sorted(Path(e["file"]).name for e in entries)
    assert_same_state(tmp_path / "final.restart", uninterrupted / "final.restart")
    assert_same_outputs(tmp_path, uninterrupted)


def test_ctrl_c_writes_a_checkpoint_and_resume_finishes(tmp_path, uninterrupted):
    status, err = start_and_stop(tmp_path, signal.SIGINT, min_step=10)
    assert status == 130, err
    assert "checkpoint written to" in err and "--resume" in err and "Traceback" not in err
    newest = read_index(tmp_path)[-1]
    assert newest["reason"] == "SIGINT" and Path(newest["file"]).exists()
    assert not (tmp_path / "final.restart").exists()
    # the deck and the -var values must be the checkpointed run's
    changed = tmp_path / "in.changed"
    changed.write_text(DECK.read_text() + "# changed\n")
    proc = deckrun(changed, "-o", tmp_path, "--resume")
    assert proc.returncode == 2 and "deck changed" in proc.stderr
    proc = deckrun(DECK, "-o", tmp_path, "--resume", "-var", "steps", "70")
    assert proc.returncode == 2 and "-var values" in proc.stderr
    proc = deckrun(DECK, "-o", tmp_path, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert_same_state(tmp_path / "final.restart", uninterrupted / "final.restart")
    assert_same_outputs(tmp_path, uninterrupted)


def run_loop(outdir: Path, kill_at: int | None = None, resume=None) -> str:
    return run_checkpointed(LOOP, outdir, kill_at, resume)


def test_a_loop_reading_thermo_values_resumes(tmp_path):
    full = run_loop(tmp_path / "full")
    assert full.count("pass ") >= 4
    killed = run_loop(tmp_path / "k", kill_at=16)
    assert not (tmp_path / "k" / "final.restart").exists()
    resume = plan_resume(tmp_path / "k")
    assert resume is not None and resume.step == 12 and resume.info["phase"] == "run"
    assert resume.info["quantities"]                        # the thermo reads of passes 1..
    rest = run_loop(tmp_path / "k", resume=resume)
    def passes(text):
        return [line for line in text.splitlines() if line.startswith("pass ")]

    # killed during pass 3; resumed inside pass 2 (step 12), which prints again
    assert passes(killed) == passes(full)[:2]
    assert passes(rest) == passes(full)[1:]
    assert_same_state(tmp_path / "k" / "final.restart", tmp_path / "full" / "final.restart")
    assert (tmp_path / "k" / "thermo.csv").read_bytes() == \
        (tmp_path / "full" / "thermo.csv").read_bytes()


def test_resume_refuses_another_deck(tmp_path):
    run_loop(tmp_path, kill_at=8)
    resume = plan_resume(tmp_path)
    resume.info["position"] = dict(resume.info["position"], line=3)
    with pytest.raises(DeckError, match="not the deck that wrote"):
        run_loop(tmp_path, resume=resume)
    assert os.path.exists(resume.path)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as handle:
            return "\nState:\tZ" not in handle.read()
    except FileNotFoundError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_case_whose_parent_dies_stops_with_a_checkpoint(tmp_path):
    """deckrun sweep runs its cases with DECKRUN_WATCH_PARENT=1: when the
    worker dies, the case writes a checkpoint and stops (it does not run on
    alone, and a re-run resumes it)."""
    # a scene that runs on for minutes: in.resume squeezed with 10^6 steps
    # inverts an element near step 160, about a second in, and ended with
    # that error before the watcher (polling every second) saw the parent go
    deck = tmp_path / "in.long"
    deck.write_text("units si\nmaterial steel rigid E 2e11 nu 0.3 density 7800\n"
                    "particle add shape disk x 0 y 0 diameter 1e-3 material steel\n"
                    "particle add shape disk x 2e-3 y 0 diameter 1e-3 material steel\n"
                    "walls box\ntimestep 1e-6\nrestart every 10 file ck/state\nrun 100000000\n")
    script = ("import os, subprocess, sys\n"
              f"p = subprocess.Popen([sys.executable, '-m', 'deckrun', {str(deck)!r}, '-o', "
              f"{str(tmp_path)!r}], stdout=subprocess.DEVNULL, "
              "stderr=subprocess.DEVNULL, env=dict(os.environ, DECKRUN_WATCH_PARENT='1'))\n"
              "print(p.pid, flush=True)\np.wait()\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    try:
        deadline = time.monotonic() + 120
        while not ((tmp_path / INDEX_NAME).exists() and read_index(tmp_path)[-1]["step"] >= 10):
            assert time.monotonic() < deadline and _alive(child)
            time.sleep(0.01)
        parent.kill()
        parent.wait()
        while _alive(child):
            assert time.monotonic() < deadline, "the case ran on without its parent"
            time.sleep(0.05)
        newest = read_index(tmp_path)[-1]
        assert newest["reason"] == "SIGTERM" and Path(newest["file"]).exists()
    finally:
        if _alive(child):
            os.kill(child, signal.SIGKILL)
