"""One ETA for a sweep from its cases' own progress (issue 11 item 2): a
run writes its fraction and ETA to $DECKRUN_PROGRESS_FILE; the sweep's ETA
combines the running cases' ETAs with the mean duration for the waiting
ones. Without it a sweep of hour-long cases showed 'ETA --' until the first
case ended."""

import io
import json
import math
import time

import pytest

from deckrun.io.run_layout import PROGRESS_FILE_VARIABLE
from deckrun.driver.outputs import Progress as RunProgress
from deckrun.sweep.runner import PROGRESS_FILE, Progress


def test_a_run_writes_its_progress_file(tmp_path, monkeypatch):
    path = tmp_path / "progress.json"
    monkeypatch.setenv(PROGRESS_FILE_VARIABLE, str(path))
    clock = [0.0]
    run = RunProgress("PE >= 0.3", 10000, stream=io.StringIO(), clock=lambda: clock[0])
    run.update(1, {"PE": 1e-4})                       # the start value: nothing known yet
    first = json.loads(path.read_text())
    assert first["fraction"] == pytest.approx(1e-4) and first["eta_s"] is None
    for step in range(2, 501):                        # P/E ~ step ** 2, 0.1 s a step
        clock[0] += 0.1
        run._reported = -math.inf                     # past the write interval
        run.update(step, {"PE": 0.3 * (step / 1000) ** 2})
    data = json.loads(path.read_text())
    # the ETA from the run's history: 500 steps left at 0.1 s (a power law
    # is predicted 0.875x at half its steps, deckrun.driver.eta)
    assert data["eta_s"] == pytest.approx(50.0, rel=0.15)
    assert data["fraction"] == pytest.approx(0.5, abs=0.05)
    assert data["elapsed_s"] == pytest.approx(49.9)
    assert abs(data["written"] - time.time()) < 60
    assert not list(tmp_path.glob(".*.tmp"))          # written atomically


def _case(folder, name, eta, written):
    (folder / name).mkdir()
    (folder / name / PROGRESS_FILE).write_text(json.dumps({"fraction": 0.5, "eta_s": eta,
                                                           "written": written}))
    return folder / name


def test_sweep_eta_from_the_running_cases_before_any_finished(tmp_path):
    now = time.time()
    outdirs = {"a": _case(tmp_path, "a", 300.0, now), "b": _case(tmp_path, "b", 50.0, now),
               "c": tmp_path / "c"}
    p = Progress(total=3, before=0, slots=2, stream=io.StringIO(), outdirs=outdirs)
    p.running = {"a": now - 100.0, "b": now - 50.0}
    # a: 100 s + 300 s, b: 50 s + 50 s -> mean case 250 s; work 250 (c) + 300 + 50 over 2 slots
    assert p.eta() == pytest.approx(300.0, abs=1.0)
    assert "ETA 5:00" in p.line() or "ETA 4:59" in p.line()


def test_sweep_eta_ignores_unknown_and_stale_progress(tmp_path):
    now = time.time()
    outdirs = {"a": _case(tmp_path, "a", None, now),            # no ETA yet
               "b": _case(tmp_path, "b", 100.0, now - 1000.0)}  # written before b started
    p = Progress(total=2, before=0, slots=2, stream=io.StringIO(), outdirs=outdirs)
    p.running = {"a": now - 10.0, "b": now - 10.0}
    assert math.isnan(p.eta()) and "ETA --" in p.line()
    p.durations = [60.0]                                        # a case finished in 60 s
    assert p.eta() == pytest.approx(50.0, abs=1.0)              # both: 60 - 10 s left
