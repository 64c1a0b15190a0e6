"""A stop inside ``prepare jam`` is no lost work: SIGTERM during the
preparation writes a checkpoint at the end of the current rigid step, and
``deckrun DECK --resume`` goes on inside the preparation from that step
(its loop state -- steps done, consecutive quiet steps -- is in the
checkpoint). The resumed run ends bit for bit where the uninterrupted one
does: the same jamming step, phi_0, L0, Z_0, thermo rows and final state
(the same arithmetic in the same order)."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from deckrun.io.checkpoint import INDEX_NAME, plan_resume, read_index
from deckrun.io.restart import read_restart, restart_differences
from deckrun.simulation import Simulation

DECK = Path(__file__).parent / "checkpoint" / "in.jam"
#: rigid steps the uninterrupted preparation of DECK takes
JAM_STEPS = 525


def deckrun(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "deckrun", str(DECK), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def jammed_line(stdout: str) -> str:
    (line,) = [x for x in stdout.splitlines() if x.startswith("jammed after")]
    return line


def jam_info(outdir: Path) -> dict:
    info = json.loads((outdir / "run.json").read_text())
    return {k: info[k] for k in ("phi_jam", "Z_jam", "L0", "stress", "jam_nlgs_anderson")}


def state_differences(a: Path, b: Path) -> list[str]:
    """restart_differences but the -var values a run was given."""
    return [d for d in restart_differences(a, b) if "/run_info/" not in d]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    proc = deckrun("-o", out)
    assert proc.returncode == 0, proc.stderr
    assert jammed_line(proc.stdout).startswith(f"jammed after {JAM_STEPS} rigid steps")
    return out, proc.stdout


def test_sigterm_inside_prepare_jam_checkpoints_there_and_resume_is_bit_for_bit(
        tmp_path, uninterrupted):
    full, full_stdout = uninterrupted
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "deckrun", str(DECK), "-o", str(tmp_path),
                             "--echo"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        for line in proc.stdout:              # --echo: each command before it runs
            if line.startswith("prepare"):
                break
        else:
            pytest.fail(f"no prepare jam: {proc.stderr.read()}")
        time.sleep(0.5)                       # well inside the 525 rigid steps
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err
    assert "no checkpoint written" not in err and "Traceback" not in err
    assert "jammed after" not in out                       # stopped inside the preparation
    (entry,) = read_index(tmp_path)
    assert (entry["phase"], entry["reason"]) == ("prepare", "SIGTERM")
    resume = plan_resume(tmp_path)
    done = resume.info["steps_done"]
    assert 1 <= done < JAM_STEPS and resume.step == done  # the preparation's first steps
    assert f"stopped by SIGTERM at step {done}" in err
    # the checkpoint holds the jam loop's state
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, resume.path)
    loop = sim.scene.jam_loop
    assert loop is not None and loop.steps == done and loop.stress == 100.0
    assert 0 <= loop.quiet < loop.settle_steps
    assert sim.scene.engine.settings.theta == 1.0           # the preparation's engine settings
    assert loop.restore["theta"] != 1.0                     # ... and what it puts back

    proc = deckrun("-o", tmp_path, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"resumed from {resume.path}: step {done}, inside prepare jam" in proc.stderr
    assert jammed_line(proc.stdout) == jammed_line(full_stdout)
    assert jam_info(tmp_path) == jam_info(full)
    assert (tmp_path / "thermo.csv").read_bytes() == (full / "thermo.csv").read_bytes()
    assert restart_differences(tmp_path / "final.restart", full / "final.restart") == []


def test_kill_9_after_a_periodic_checkpoint_inside_prepare_jam_resumes_bit_for_bit(
        tmp_path, uninterrupted):
    full, full_stdout = uninterrupted
    proc = subprocess.Popen([sys.executable, "-m", "deckrun", str(DECK), "-o", str(tmp_path),
                             "-var", "every", "100"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    try:
        while not ((tmp_path / INDEX_NAME).exists() and read_index(tmp_path)[-1]["step"] >= 200):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no checkpoint appeared"
            time.sleep(0.002)
        proc.kill()
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    entries = read_index(tmp_path)
    assert all(e["phase"] == "prepare" and e["reason"] == "every" for e in entries)
    assert entries[-1]["step"] < JAM_STEPS and not (tmp_path / "final.restart").exists()
    proc = deckrun("-o", tmp_path, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert "inside prepare jam" in proc.stderr
    assert jammed_line(proc.stdout) == jammed_line(full_stdout)
    assert jam_info(tmp_path) == jam_info(full)
    assert (tmp_path / "thermo.csv").read_bytes() == (full / "thermo.csv").read_bytes()
    assert state_differences(tmp_path / "final.restart", full / "final.restart") == []
    # the periodic checkpoints inside the preparation, and the run's after it
    assert [e["step"] for e in read_index(tmp_path)] == [400, 500]
