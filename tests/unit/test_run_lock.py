"""One run per output folder (deckrun.io.run_lock): the lock file, a second
run refused with the holder named, a stale lock taken over, the lock given
back at every kind of exit, and the sweep's cases under the same rules."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from deckrun import cli
from deckrun.io.run_layout import LOCK_FILE
from deckrun.io.run_lock import (OutputFolderLocked, _remove_stale, acquire, holder_alive,
                                 lock_record, read_lock)

#: two rigid disks in their box: no contact, a few hundred steps a second
TWO_DISKS = ("variable steps index {steps}\nunits si\n"
             "material steel rigid E 2e11 nu 0.3 density 7800\n"
             "particle add shape disk x 0 y 0 diameter 1e-3 material steel\n"
             "particle add shape disk x 2e-3 y 0 diameter 1e-3 material steel\n"
             "walls box\ntimestep 1e-6\nthermo 1000 step time\n"
             "restart every {every} file ck/state\nrun ${{steps}}\n")


def deck(tmp_path, steps=100, every=0, name="in.two") -> Path:
    path = tmp_path / name
    path.write_text(TWO_DISKS.format(steps=steps, every=every))
    return path


def deckrun(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "deckrun", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "deckrun", *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def wait_for(predicate, proc, what, timeout=120):
    deadline = time.monotonic() + timeout
    while not predicate():
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {what}: {proc.stderr.read()}")
        if time.monotonic() > deadline:
            pytest.fail(f"no {what}")
        time.sleep(0.01)


def gone_pid() -> int:
    """The pid of a process that has exited and been reaped."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def stale_record(**changes) -> dict:
    record = lock_record(["deckrun", "in.old", "-o", "old"])
    record.update(pid=gone_pid(), process_start=None, **changes)
    return record


def write_lock(folder: Path, record: dict) -> Path:
    path = folder / LOCK_FILE
    path.write_text(json.dumps(record))
    return path


# ---------------------------------------------------------------- the lock itself


def test_the_lock_records_the_run_and_refuses_a_second_one(tmp_path):
    lock = acquire(tmp_path, command=["deckrun", "in.x", "-o", str(tmp_path)])
    record = read_lock(tmp_path / LOCK_FILE)
    assert record["pid"] == os.getpid() and record["host"] == socket.gethostname()
    assert record["command"] == ["deckrun", "in.x", "-o", str(tmp_path)]
    assert record["started"] and record["cwd"] == os.getcwd()
    assert holder_alive(record) is True
    with pytest.raises(OutputFolderLocked) as info:
        acquire(tmp_path, command=["deckrun", "in.y"])
    text = str(info.value)
    assert f"pid {os.getpid()}" in text and f"deckrun in.x -o {tmp_path}" in text
    assert "in use by another run" in text and info.value.exit_status == 2
    lock.release()
    assert not (tmp_path / LOCK_FILE).exists()
    lock.release()                                          # idempotent
    with acquire(tmp_path) as again:                        # free again
        assert again.took_over is None
    assert not (tmp_path / LOCK_FILE).exists()


def test_a_stale_lock_is_taken_over_with_a_note(tmp_path):
    old = stale_record()
    write_lock(tmp_path, old)
    assert holder_alive(old) is False
    notes = []
    lock = acquire(tmp_path, note=notes.append)
    assert lock.took_over == old
    assert len(notes) == 1 and f"pid {old['pid']}" in notes[0] and "in.old" in notes[0]
    assert read_lock(tmp_path / LOCK_FILE)["pid"] == os.getpid()
    assert [p.name for p in tmp_path.iterdir()] == [LOCK_FILE]     # nothing left aside
    lock.release()


def test_a_reused_pid_or_a_reboot_makes_a_lock_stale(tmp_path):
    mine = lock_record()
    assert holder_alive(mine) is True
    if mine["process_start"] is not None:                  # Linux: /proc/PID/stat
        assert holder_alive(dict(mine, process_start=mine["process_start"] + 1)) is False
    if mine["boot_id"] is not None:
        assert holder_alive(dict(mine, boot_id="another-boot")) is False


def test_a_lock_held_on_another_host_is_not_taken(tmp_path):
    write_lock(tmp_path, dict(lock_record(["deckrun", "in.far"]), host="far-away-node"))
    with pytest.raises(OutputFolderLocked, match="another host.*delete"):
        acquire(tmp_path)


def test_an_unreadable_lock_file_is_stale_once_it_is_old(tmp_path):
    path = tmp_path / LOCK_FILE
    path.write_text("")
    old = time.time() - 60
    os.utime(path, (old, old))
    notes = []
    with acquire(tmp_path, note=notes.append):
        assert "unreadable" in notes[0]


def test_release_and_take_over_leave_another_runs_lock_alone(tmp_path):
    lock = acquire(tmp_path)
    other = dict(lock_record(), started="2000-01-01T00:00:00+00:00")
    write_lock(tmp_path, other)                  # e.g. the folder was cleaned and reused
    lock.release()
    assert read_lock(tmp_path / LOCK_FILE) == other
    # a stale lock read, then replaced by a live run's before it is removed
    _remove_stale(tmp_path / LOCK_FILE, stale_record())
    assert read_lock(tmp_path / LOCK_FILE) == other
    assert [p.name for p in tmp_path.iterdir()] == [LOCK_FILE]


# ---------------------------------------------------------------- deckrun DECK


def test_a_second_deckrun_into_a_locked_folder_exits_2_naming_the_run(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with acquire(out, command=["deckrun", "in.first", "-o", str(out)]):
        proc = deckrun(deck(tmp_path), "-o", out)
        assert read_lock(out / LOCK_FILE)["pid"] == os.getpid()    # untouched
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"deckrun: error: output folder '{out}' is in use by another run: "
                           f"pid {os.getpid()} on host {socket.gethostname()}")
    assert f"command: deckrun in.first -o {out}" in line
    assert sorted(p.name for p in out.iterdir()) == []      # it wrote nothing there
    # --check writes nothing, so it needs no lock
    with acquire(out):
        assert deckrun(deck(tmp_path), "--check", "-o", out).returncode == 0


def test_a_running_deckrun_holds_the_lock_and_gives_it_back_on_sigterm(tmp_path):
    out = tmp_path / "out"
    first = start(deck(tmp_path, steps=10 ** 8), "-o", out)
    try:
        wait_for(lambda: (out / "run.json").exists(), first, "run.json")
        record = read_lock(out / LOCK_FILE)
        assert record["pid"] == first.pid and "--resume" not in record["command"]
        second = deckrun(deck(tmp_path), "-o", out, "--resume")
        assert second.returncode == 2
        assert f"pid {first.pid}" in second.stderr and "in.two -o" in second.stderr
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 143, err
    assert "checkpoint written to" in err
    assert not (out / LOCK_FILE).exists()


def test_after_kill_9_resume_takes_over_its_own_stale_lock(tmp_path):
    out = tmp_path / "out"
    path = deck(tmp_path, steps=600, every=50)
    first = start(path, "-o", out)
    try:
        wait_for(lambda: (out / "checkpoint.json").exists(), first, "checkpoint")
        first.kill()
        first.wait()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert read_lock(out / LOCK_FILE)["pid"] == first.pid           # left behind
    proc = deckrun(path, "-o", out, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"deckrun: note: taking over the lock of '{out}' from a run that is gone: " \
           f"pid {first.pid}" in proc.stderr
    assert "resumed from" in proc.stderr
    assert not (out / LOCK_FILE).exists()


def test_the_lock_is_given_back_after_an_error_and_a_normal_end(tmp_path, capsys):
    bad = tmp_path / "in.bad"
    bad.write_text('print "start"\nread_restart missing.restart\n')
    assert cli.main([str(bad), "-o", str(tmp_path / "a")]) == 2
    assert "missing.restart" in capsys.readouterr().err
    assert not (tmp_path / "a" / LOCK_FILE).exists()
    good = tmp_path / "in.good"
    good.write_text('print "hello"\n')
    assert cli.main([str(good), "-o", str(tmp_path / "b")]) == 0
    assert not (tmp_path / "b" / LOCK_FILE).exists()
    assert (tmp_path / "b" / "log.deckrun").exists()


# ---------------------------------------------------------------- deckrun sweep


def test_a_sweep_case_into_a_locked_folder_fails_naming_the_run_and_a_stale_lock_is_taken(
        tmp_path):
    from deckrun.sweep.runner import run_case

    out = tmp_path / "case"
    out.mkdir()
    good = tmp_path / "in.case"
    good.write_text('variable x index 1\nprint "x is ${x}"\n')
    spec = {"name": "x=2", "deck": str(good), "outdir": str(out), "variables": {"x": 2},
            "threads": 1, "sweep": "test", "report": False}
    with acquire(out, command=["deckrun", "in.other", "-o", str(out)]):
        record = run_case(spec)
    assert record["status"] == "failed" and record["exit_status"] == 2
    assert f"pid {os.getpid()}" in record["error"] and "in.other" in record["error"]
    # a case killed hard left its lock: the re-run (with --resume) takes it over
    old = write_lock(out, stale_record(command=["deckrun", str(good), "-o", str(out),
                                                "--resume"]))
    record = run_case(spec)
    assert record["status"] == "done", record
    assert not old.exists()
    assert "deckrun: note: taking over the lock" in (out / "stderr.log").read_text()
