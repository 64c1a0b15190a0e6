"""deckrun sweep (issue 11): cases from -var products and table files, their
folder names, the thread plan, command-line errors, and a small sweep on a
LocalCluster -- a killed case resumed from its checkpoint, a failing case
reported without stopping the others, summary.csv, and a re-run that skips
finished cases (on an existing scheduler)."""

from __future__ import annotations

import csv
import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from deckrun.errors import DeckError
from deckrun.io.checkpoint import INDEX_NAME, read_index
from deckrun.sweep import build_cases, plan_workers, read_table, run_sweep, thread_environment
from deckrun.sweep.cli import main as sweep_main
from deckrun.sweep.runner import DONE_FILE, FAILED_FILE, SUMMARY_FILE

RESUME_DECK = Path(__file__).parent / "checkpoint" / "in.resume"


def test_cases_are_the_product_named_after_what_varies():
    cases = build_cases({"mu": ["0", "0.1"], "shape": ["disk", "pentagon"], "N": ["20"]})
    assert [c.name for c in cases] == ["mu=0_shape=disk", "mu=0_shape=pentagon",
                                       "mu=0.1_shape=disk", "mu=0.1_shape=pentagon"]
    assert cases[1].variables == {"mu": "0", "shape": "pentagon", "N": "20"}
    assert cases[1].var_args() == ["-var", "mu", "0", "-var", "shape", "pentagon", "-var", "N", "20"]
    assert [c.name for c in build_cases({"N": ["20"]})] == ["N=20"]
    assert [c.name for c in build_cases({"path": ["a/b c"]})] == ["path=a_b_c"]


@pytest.mark.parametrize("text", ["mu shape\n0 disk\n# a comment\n\n0.4 pentagon\n",
                                  "mu,shape\n0,disk\n0.4,pentagon\n",
                                  "mu\tshape\n0\tdisk\n0.4\tpentagon\n"])
def test_tables_in_blank_csv_and_tsv_form(tmp_path, text):
    path = tmp_path / "cases.txt"
    path.write_text(text)
    header, rows = read_table(path)
    assert header == ["mu", "shape"] and rows == [["0", "disk"], ["0.4", "pentagon"]]
    cases = build_cases({"N": ["20", "100"]}, (header, rows))
    assert [c.name for c in cases] == ["mu=0_shape=disk_N=20", "mu=0_shape=disk_N=100",
                                       "mu=0.4_shape=pentagon_N=20", "mu=0.4_shape=pentagon_N=100"]


def test_table_and_variable_mistakes(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("mu shape\n0 disk\n0.4\n")
    with pytest.raises(DeckError, match=r"bad.txt:3: 1 values for 2 variables"):
        read_table(bad)
    bad.write_text("mu 2x\n0 1\n")
    with pytest.raises(DeckError, match="not a variable name"):
        read_table(bad)
    with pytest.raises(DeckError, match="not found"):
        read_table(tmp_path / "none.txt")
    bad.write_text("mu\n0\n")
    with pytest.raises(DeckError, match="both in the table and with -var"):
        build_cases({"mu": ["1"]}, read_table(bad))


def test_workers_times_threads_fit_the_cores():
    assert plan_workers(cores=2, n_cases=4) == (2, 1)
    assert plan_workers(cores=16, n_cases=3) == (3, 5)
    assert plan_workers(cores=16, n_cases=40, workers=4) == (4, 4)
    assert plan_workers(cores=2, n_cases=1) == (1, 2)
    assert thread_environment(3)["NUMBA_NUM_THREADS"] == "3"
    assert thread_environment(3)["OPENBLAS_NUM_THREADS"] == "3"


def environment_of_the_case(monkeypatch, runner) -> dict:
    """The environment run_case gives its subprocess (a stub Popen records
    it; the case "fails" at once), filled when run_case is called."""
    seen = {}

    class Popen:
        def __init__(self, cmd, env, **kw):
            seen.update(env)

        def wait(self):
            return 1

    monkeypatch.setattr(runner.subprocess, "Popen", Popen)
    return seen


def test_a_case_runs_with_the_sweep_commands_environment_not_the_nannys(monkeypatch, tmp_path):
    # a LocalCluster's nanny writes MALLOC_TRIM_THRESHOLD_=65536 into the
    # process that starts it; the case's subprocess gets the value the sweep
    # command had (here none), so glibc does not trim its heap at 64 KiB
    from deckrun.sweep import runner

    monkeypatch.setattr(runner, "_OWN_ENVIRON", {"PYTHONHASHSEED": "1"})
    environ = runner.sweep_environment()
    assert environ["MALLOC_TRIM_THRESHOLD_"] is None and environ["PYTHONHASHSEED"] == "1"
    assert not set(environ) & set(runner.THREAD_VARIABLES)
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    monkeypatch.setenv("PYTHONHASHSEED", "6640")
    seen = environment_of_the_case(monkeypatch, runner)
    runner.run_case({"name": "c", "deck": "in.x", "outdir": str(tmp_path), "variables": {},
                     "threads": 2, "sweep": "s", "report": False, "environ": environ})
    assert "MALLOC_TRIM_THRESHOLD_" not in seen and seen["PYTHONHASHSEED"] == "1"
    assert seen["NUMBA_NUM_THREADS"] == "2"


def test_a_local_case_starts_on_its_threads_with_every_core_in_numbas_pool(monkeypatch, tmp_path):
    from deckrun.io.run_layout import THREADS_FILE, THREADS_FILE_VARIABLE
    from deckrun.sweep import runner

    seen = environment_of_the_case(monkeypatch, runner)
    runner.run_case({"name": "c", "deck": "in.x", "outdir": str(tmp_path), "variables": {},
                     "threads": 1, "pool_threads": 4, "sweep": "s", "report": False})
    assert seen["NUMBA_NUM_THREADS"] == "4" and seen["OPENBLAS_NUM_THREADS"] == "1"
    assert seen[THREADS_FILE_VARIABLE] == str(tmp_path / THREADS_FILE)
    assert (tmp_path / THREADS_FILE).read_text().strip() == "1"


def test_idle_cores_are_shared_out_among_the_running_cases(tmp_path):
    from deckrun.io.run_layout import THREADS_FILE
    from deckrun.sweep.runner import core_shares, share_cores

    assert core_shares(["a"], 2, 1) == {"a": 2}
    assert core_shares(["a", "b"], 2, 1) == {"a": 1, "b": 1}
    assert core_shares(["b", "a", "c"], 8, 1) == {"b": 3, "a": 3, "c": 2}
    assert core_shares(["a", "b", "c"], 2, 1) == {"a": 1, "b": 1, "c": 1}   # never below the start
    assert core_shares([], 2, 1) == {}
    specs = {n: {"outdir": str(tmp_path / n)} for n in ("a", "b")}
    for n in specs:
        (tmp_path / n).mkdir()
    shares = {}
    share_cores({"a": 0.0, "b": 0.0}, 2, 1, specs, shares)
    assert shares == {"a": 1, "b": 1}
    share_cores({"b": 0.0}, 2, 1, specs, shares)       # a ended: b takes its core
    assert (tmp_path / "b" / THREADS_FILE).read_text().strip() == "2" and shares["b"] == 2
    (tmp_path / "b" / THREADS_FILE).unlink()
    share_cores({"b": 0.0}, 2, 1, specs, shares)       # unchanged: not written again
    assert not (tmp_path / "b" / THREADS_FILE).exists()


def test_command_line_mistakes_exit_2(tmp_path, capsys):
    assert sweep_main([str(RESUME_DECK)]) == 2
    assert "nothing to sweep" in capsys.readouterr().err
    assert sweep_main([str(tmp_path / "none"), "-var", "a", "1"]) == 2
    assert "deck file not found" in capsys.readouterr().err
    # each case's deck is validated first: a bad value names its case
    assert sweep_main([str(RESUME_DECK), "-var", "steps", "5", "-1", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "case steps=-1" in err and "Traceback" not in err
    assert not (tmp_path / SUMMARY_FILE).exists()


def kill_after_checkpoint(deck: Path, outdir: Path, variables: dict, min_step: int):
    args = [sys.executable, "-m", "deckrun", str(deck), "-o", str(outdir)]
    for k, v in variables.items():
        args += ["-var", k, v]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 180
    try:
        while not ((outdir / INDEX_NAME).exists() and read_index(outdir)[-1]["step"] >= min_step):
            assert proc.poll() is None, "the case ended before it was killed"
            assert time.monotonic() < deadline
            time.sleep(0.002)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()


@pytest.mark.slow
def test_a_small_sweep_on_a_local_cluster(tmp_path):
    deck = tmp_path / "in.sweep"
    deck.write_text(RESUME_DECK.read_text()
                    .replace("compress   isotropic velocity 0.3",
                             "variable   v index 0.3\ncompress   isotropic velocity ${v}")
                    .replace("restart    every ${every}", "restart    every 5"))
    table = tmp_path / "cases.csv"
    table.write_text("v,steps\n0.3,10\n0.3,20\n30.0,20\n")   # v = 30 m/s: an element inverts, exit 3
    out = tmp_path / "runs"
    kill_after_checkpoint(deck, out / "v=0.3_steps=20", {"v": "0.3", "steps": "20"}, 10)

    proc = subprocess.run([sys.executable, "-m", "deckrun", "sweep", str(deck), "--table",
                           str(table), "-o", str(out), "--workers", "2", "--progress-every", "2"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stdout + proc.stderr      # one case failed
    text = proc.stdout
    assert "Traceback" not in text + proc.stderr
    assert "local cluster of 2 worker" in text
    assert "case v=0.3_steps=10 done" in text
    assert "case v=0.3_steps=20 done" in text and "(resumed from its checkpoint)" in text
    assert "case v=30.0_steps=20 failed (exit status 3)" in text and "inverted" in text
    assert "3/3" not in text and "2/3 done" in text and "ETA" in text and "running" in text
    for name in ("v=0.3_steps=10", "v=0.3_steps=20", "v=30.0_steps=20"):
        assert (out / name / "run.json").exists()
    assert (out / "v=0.3_steps=10" / DONE_FILE).exists()
    assert (out / "v=30.0_steps=20" / FAILED_FILE).exists()
    with open(out / SUMMARY_FILE, newline="") as handle:
        rows = {r["case"]: r for r in csv.DictReader(handle)}
    assert list(rows) == ["v=0.3_steps=10", "v=0.3_steps=20", "v=30.0_steps=20"]
    assert [rows[n]["status"] for n in rows] == ["done", "done", "failed"]
    assert rows["v=0.3_steps=10"]["step"] == "10" and rows["v=0.3_steps=20"]["step"] == "20"
    assert rows["v=0.3_steps=20"]["resumed"] == "1"
    assert rows["v=0.3_steps=10"]["n_particles"] == "8" and "phi_jam" in rows["v=0.3_steps=10"]
    assert float(rows["v=0.3_steps=20"]["phi"]) > float(rows["v=0.3_steps=10"]["phi"])
    assert "inverted" in rows["v=30.0_steps=20"]["error"]

    # a re-run on an existing scheduler skips the finished cases, retries the failed one
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        stream = io.StringIO()
        result = run_sweep(deck, build_cases({}, read_table(table)), out,
                           scheduler=cluster.scheduler_address, stream=stream, progress_every=60)
    assert "2 finished before, 1 to run" in stream.getvalue()
    assert [r["status"] for r in result.records.values()] == ["skipped", "skipped", "failed"]
    assert result.records["v=30.0_steps=20"]["resumed"]          # from its step-5 checkpoint
    assert json.loads((out / "sweep.json").read_text())["cases"][0]["name"] == "v=0.3_steps=10"
