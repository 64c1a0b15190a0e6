"""Running a sweep's cases on dask.distributed, with one progress view and
a summary table.

Each case is one ``python -m deckrun DECK -var ... -o OUTROOT/CASE
--resume`` subprocess, started by :func:`run_case` on a dask worker (one
case per worker thread), with ``NUMBA_NUM_THREADS``, ``OMP_NUM_THREADS``,
``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` set to the case's thread
count so that workers x threads does not oversubscribe the cores (on a
local cluster numba's pool has every core and the case uses the count of
its ``CASE/threads`` file: once no case waits, the cores of the cases that
ended are shared out among those still running, :func:`share_cores`), and the
sweep command's own values of what the worker's nanny set in its
environment (:func:`sweep_environment`: dask's glibc heap trimming made a
case page-fault its arrays in every step).
``--resume`` makes a re-run continue a killed case from its newest
checkpoint (and start a case without one from the beginning); the case
takes over the lock (``CASE/deckrun.lock``, ``deckrun.io.run_lock``) that
a killed case left, and a case whose folder another live run holds fails
at once with a message naming that run. A case that
ends with exit status 0 gets ``CASE/done.json``; a re-run skips it. With
``DECKRUN_WATCH_PARENT=1`` in its environment deckrun stops with a
checkpoint (as on SIGTERM) when its worker process dies. A
failed case gets ``CASE/failed.json`` with its exit status and the end of
its stderr; it does not stop the others and is tried again by a re-run.
The case's stdout and stderr are appended to ``CASE/stdout.log`` and
``CASE/stderr.log``.

Everything the driver prints goes to its stream (stdout): one line per
change (a case started, finished or failed) and every ``progress_every``
seconds, with cases done, running, failed, waiting, and the ETA
(mean duration of the cases finished in this sweep x the work left /
the worker slots). At the end ``OUTROOT/summary.csv`` gathers one row per
case: its variables, status, exit status, wall time, the last row of its
``thermo.csv`` and its jamming state from ``run.json``. Each case that
ends writes ``CASE/report.html`` (its metadata, thermo curves and the
figures its data allow) and the sweep ``OUTROOT/index.html``, the summary
as a table linking the cases (:mod:`deckrun.plots.report`; ``report=False``
/ ``--no-report`` leaves them out).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from deckrun.io.atomic import atomic_open
from deckrun.io.csv_output import read_csv, write_table_csv
# the sweep folder's and each case folder's file names (defined with the run folder's)
from deckrun.io.run_layout import (DONE_FILE, FAILED_FILE, PROGRESS_FILE,  # noqa: F401
                                   PROGRESS_FILE_VARIABLE, RUN_INFO_FILE, STDERR_FILE, STDOUT_FILE,
                                   SUMMARY_FILE, SWEEP_FILE, THERMO_FILE, THREADS_FILE,
                                   THREADS_FILE_VARIABLE)
from deckrun.sweep.cases import Case

EVENT_TOPIC = "deckrun-sweep"
#: run.json keys copied into the summary (the jamming state and the scene)
RUN_INFO_COLUMNS = ("phi_jam", "Z_jam", "Z_pp_jam", "Z_Nc_jam", "L0", "stress", "n_particles",
                    "shape", "mu")
#: set in a case's environment: deckrun then stops with a checkpoint when its parent dies
WATCH_PARENT_VARIABLE = "DECKRUN_WATCH_PARENT"
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "MKL_NUM_THREADS")


#: what a dask nanny sets in its workers' environment whatever the dask
#: config says (``distributed.nanny.pre-spawn-environ`` gives the others)
NANNY_DEFAULT_VARIABLES = ("MALLOC_TRIM_THRESHOLD_", "PYTHONHASHSEED")
#: this process's environment before any nanny of a LocalCluster wrote its
#: pre-spawn variables into it (it does, in the process that starts it)
_OWN_ENVIRON = dict(os.environ)


def sweep_environment() -> dict[str, str | None]:
    """The sweep command's own values (None: not set; taken when this module
    was imported, before a LocalCluster's nannies wrote theirs into this
    process) of the variables that a dask nanny sets in its workers'
    environment before they start (``distributed.nanny.pre-spawn-environ``,
    and PYTHONHASHSEED), but the thread counts, which
    :func:`thread_environment` sets. :func:`run_case` gives the case these
    values, not the worker's: a case is a simulation, not a dask worker,
    and with the nanny's ``MALLOC_TRIM_THRESHOLD_=65536`` glibc hands the
    heap back to the system whenever 64 KiB of it are free, so that every
    array a step allocates is page-faulted in again (an N = 100 case of
    decks/study/in.study: 1.46 million minor page faults against 70
    thousand, 5.3 s of system time against 0.5 s, 1.21x the wall time)."""
    try:
        import dask
        names = tuple(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    except ImportError:
        names = ()
    names = tuple(dict.fromkeys(names + NANNY_DEFAULT_VARIABLES))
    return {name: _OWN_ENVIRON.get(name) for name in names if name not in THREAD_VARIABLES}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def available_cores() -> int:
    """CPU cores this process may use (affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:            # not Linux
        return max(1, os.cpu_count() or 1)


def plan_workers(cores: int, n_cases: int, workers: int | None = None,
                 threads: int | None = None) -> tuple[int, int]:
    """(workers, threads per case) for a local cluster: by default one
    worker per core (at most one per case), and the cores shared out among
    the workers' cases (``workers x threads <= cores``)."""
    n_cases = max(1, n_cases)
    w = workers if workers is not None else min(cores, n_cases)
    w = max(1, w)
    t = threads if threads is not None else max(1, cores // w)
    return w, max(1, t)


def thread_environment(threads: int, pool: int | None = None) -> dict[str, str]:
    """Environment variables capping numba's and the BLAS/OpenMP thread
    pools at ``threads``; with ``pool``, numba's pool has that many threads
    (a case then uses the count of its threads file, :func:`core_shares`)."""
    env = {name: str(int(threads)) for name in THREAD_VARIABLES}
    if pool is not None:
        env["NUMBA_NUM_THREADS"] = str(max(int(pool), int(threads)))
    return env


def core_shares(running: list[str], cores: int, threads: int) -> dict[str, int]:
    """Numba threads of each running case once no case waits: the cores
    shared out evenly (the remainder one each to the first cases), never
    fewer than the ``threads`` each case started with."""
    if not running:
        return {}
    each, extra = divmod(int(cores), len(running))
    return {name: max(int(threads), each + (1 if k < extra else 0))
            for k, name in enumerate(running)}


def _event(spec: dict, state: str) -> None:
    try:
        from distributed import get_worker
        get_worker().log_event(EVENT_TOPIC, {"sweep": spec["sweep"], "case": spec["name"],
                                             "state": state, "time": time.time()})
    except Exception:                 # not on a worker (tests, sequential use)
        pass


def _tail(path: Path, start: int, lines: int = 4) -> str:
    try:
        with open(path, "rb") as handle:
            handle.seek(start)
            text = handle.read().decode("utf-8", "replace")
    except OSError:
        return ""
    kept = [line for line in text.splitlines() if line.strip()]
    return "\n".join(kept[-lines:])


def run_case(spec: dict) -> dict:
    """Run one case to its end (on a dask worker, or anywhere).

    spec: ``name``, ``deck`` (absolute path), ``outdir`` (absolute),
    ``variables`` (name -> value), ``threads``, ``sweep`` (an id for the
    progress events), optional ``pool_threads`` (numba's pool: the case
    starts on ``threads`` of them and follows ``CASE/threads``, which the
    sweep raises when cores fall idle), ``python`` (interpreter; default this one),
    ``cwd`` and ``environ`` (name -> value, or None to unset: the sweep
    command's own environment for the variables the worker's nanny set,
    :func:`sweep_environment`). Returns ``{"case", "status": "done"|"skipped"|"failed",
    "exit_status", "wall_s", "resumed", "host", "finished", "error"}``.
    """
    outdir = Path(spec["outdir"])
    done = outdir / DONE_FILE
    if done.exists():
        record = json.loads(done.read_text(encoding="utf-8"))
        return dict(record, status="skipped")
    outdir.mkdir(parents=True, exist_ok=True)
    threads = int(spec.get("threads", 1))
    share = outdir / THREADS_FILE
    if spec.get("pool_threads"):
        # written before the sweep hears that the case runs: from then on
        # only the sweep writes it (raising it when cores fall idle)
        write_threads(share, threads)
    _event(spec, "running")
    cmd = [spec.get("python") or sys.executable, "-m", "deckrun", str(spec["deck"])]
    for k, v in spec["variables"].items():
        cmd += ["-var", k, str(v)]
    cmd += ["-o", str(outdir), "--resume"]
    env = dict(os.environ)
    for name, value in spec.get("environ", {}).items():
        if value is None:
            env.pop(name, None)
        else:
            env[name] = value
    env.update(thread_environment(threads, spec.get("pool_threads")))
    if spec.get("pool_threads"):
        env[THREADS_FILE_VARIABLE] = str(share)      # read by deckrun.driver.thread_share
    env[WATCH_PARENT_VARIABLE] = "1"        # the case stops (with a checkpoint) if its worker dies
    env[PROGRESS_FILE_VARIABLE] = str(outdir / PROGRESS_FILE)
    err_path = outdir / STDERR_FILE
    start = err_path.stat().st_size if err_path.exists() else 0
    t0 = time.time()
    with open(outdir / STDOUT_FILE, "ab") as out, open(err_path, "ab") as err:
        note = f"# deckrun sweep {_now()} on {socket.gethostname()}: {' '.join(cmd)}\n".encode()
        out.write(note)
        out.flush()
        start += err.write(note)
        err.flush()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, cwd=spec.get("cwd"),
                                stdin=subprocess.DEVNULL)
        try:
            status = proc.wait()
        except BaseException:
            proc.terminate()          # the worker is going: let the case checkpoint
            raise
    wall = time.time() - t0
    tail = _tail(err_path, start, 40)
    resumed = "deckrun: resumed from" in tail
    record = {"case": spec["name"], "exit_status": status, "wall_s": round(wall, 3),
              "resumed": resumed, "host": socket.gethostname(), "finished": _now(),
              "variables": dict(spec["variables"])}
    if status == 0:
        record.update(status="done", error=None)
        with atomic_open(done, "w") as handle:
            json.dump(record, handle, indent=1)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(outdir / FAILED_FILE)
        if spec.get("report", True):
            write_case_report(outdir, err_path)
    else:
        if status < 0:
            why = f"killed by {signal.Signals(-status).name}"
        else:
            notes = ("# deckrun sweep", "deckrun: --resume:", "deckrun: resumed from",
                     "deckrun: warning:", "deckrun: note:")
            lines = [line for line in tail.splitlines() if not line.startswith(notes)]
            why = "\n".join(lines[-3:]) or f"exit status {status}"
        record.update(status="failed", error=why)
        with atomic_open(outdir / FAILED_FILE, "w") as handle:
            json.dump(record, handle, indent=1)
        if spec.get("report", True) and (outdir / THERMO_FILE).exists():
            write_case_report(outdir, err_path)       # what it recorded before it failed
    _event(spec, record["status"])
    return record


def write_case_report(outdir: Path, err_path: Path) -> None:
    """``CASE/report.html`` (deckrun.plots.report); a report that cannot be
    written is noted in the case's stderr.log, never a failure of the case."""
    try:
        from deckrun.plots.report import write_run_report
        write_run_report(outdir)
    except Exception as exc:           # the run's results matter more than its page
        with open(err_path, "a", encoding="utf-8") as err:
            err.write(f"# deckrun sweep: report.html not written: {type(exc).__name__}: {exc}\n")


def write_index(outroot: Path, stream) -> Path | None:
    """``OUTROOT/index.html`` (the summary table, each case linked to its
    report; deckrun.plots.report); None, said on ``stream``, when it fails."""
    try:
        from deckrun.plots.report import write_sweep_index
        return write_sweep_index(outroot)
    except Exception as exc:
        print(f"sweep: index.html not written: {type(exc).__name__}: {exc}", file=stream,
              flush=True)
        return None


# ---------------------------------------------------------------- the driver


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:d}:{s:02d}"


@dataclass
class SweepResult:
    """What a sweep did: one record per case (see :func:`run_case`), by
    case name, in case order; the summary CSV's path; the index page's path
    (None when no pages were written)."""

    records: dict[str, dict] = field(default_factory=dict)
    summary: Path | None = None
    index: Path | None = None

    @property
    def failed(self) -> list[str]:
        return [n for n, r in self.records.items() if r.get("status") == "failed"]


class Progress:
    """Counts of a sweep and their line: done (finished in this sweep or
    before), running, failed, waiting, elapsed, ETA.

    running: case name -> start time (Unix s); outdirs: case name -> its
    folder, where a running case keeps its own ETA (PROGRESS_FILE)."""

    def __init__(self, total: int, before: int, slots: int, stream, outdirs=None):
        self.total, self.before, self.slots, self.stream = total, before, max(1, slots), stream
        self.t0 = time.monotonic()
        self.durations: list[float] = []
        self.running: dict[str, float] = {}
        self.outdirs: dict[str, Path] = dict(outdirs or {})
        self.done = before
        self.failed = 0
        self._last_text = None
        self._last_time = 0.0

    def remaining(self, name: str, now: float) -> float | None:
        """Seconds left of running case ``name`` by its own progress file
        (its ETA less the time since it was written); None when unknown."""
        folder = self.outdirs.get(name)
        if folder is None:
            return None
        try:
            data = json.loads((Path(folder) / PROGRESS_FILE).read_text(encoding="utf-8"))
            eta, written = data["eta_s"], float(data["written"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if eta is None or not math.isfinite(float(eta)) or written < self.running.get(name, 0.0):
            return None                  # unknown yet, or left by an earlier attempt
        return max(float(eta) - (now - written), 0.0)

    def eta(self) -> float:
        """Seconds until the sweep ends: the running cases' own ETAs where
        they have one, and for the waiting ones the mean duration of the
        finished cases (or, before any finished, of the running cases'
        elapsed + ETA), spread over the worker slots; NaN while nothing is
        known."""
        waiting = self.total - self.done - self.failed - len(self.running)
        now = time.time()
        left = {name: self.remaining(name, now) for name in self.running}
        estimates = list(self.durations) or [now - self.running[name] + r
                                             for name, r in left.items() if r is not None]
        if not estimates:
            return math.nan
        mean = sum(estimates) / len(estimates)
        work = waiting * mean + sum(r if r is not None else max(mean - (now - self.running[name]), 0.0)
                                    for name, r in left.items())
        busy = max(1, min(self.slots, waiting + len(self.running)))
        return work / busy

    def line(self) -> str:
        waiting = self.total - self.done - self.failed - len(self.running)
        before = f" ({self.before} before)" if self.before else ""
        return (f"sweep: {self.done}/{self.total} done{before}, {len(self.running)} running, "
                f"{self.failed} failed, {waiting} waiting; elapsed "
                f"{_clock(time.monotonic() - self.t0)}, ETA {_clock(self.eta())}")

    def show(self, every: float, force: bool = False) -> None:
        text = self.line()
        counts = text.split(";")[0]
        now = time.monotonic()
        if force or counts != self._last_text or now - self._last_time >= every:
            print(text, file=self.stream, flush=True)
            self._last_text, self._last_time = counts, now


def _connect(scheduler: str):
    from distributed import Client
    if scheduler.endswith(".json") and os.path.isfile(scheduler):
        return Client(scheduler_file=scheduler)
    return Client(scheduler)


#: dask settings of the LocalCluster a sweep starts. Its tasks only wait on
#: a deckrun subprocess, so dask's own monitors are overhead taken from the
#: cases: with the defaults (statistical profiler every 10 ms, GIL monitor
#: every 1 ms, event-loop tick every 20 ms, memory monitor every 100 ms)
#: the scheduler and two idle workers used 17-20 % of one core, a tenth of
#: a 2-core machine; with these 2.5-3 % (benchmarks/sweep_overhead.py)
QUIET_CLUSTER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
}


@contextlib.contextmanager
def _cluster(client, scheduler, workers, threads, n_cases, stream):
    """Yield (client, threads per case, worker slots, cores: this machine's
    for a local cluster, whose cases then share out the cores that fall
    idle, else None) and close what was opened here."""
    if client is not None:
        yield client, threads or 1, max(1, sum(client.nthreads().values())), None
        return
    if scheduler is not None:
        c = _connect(scheduler)
        try:
            yield c, threads or 1, max(1, sum(c.nthreads().values())), None
        finally:
            c.close()
        return
    import logging

    from distributed import Client, LocalCluster
    w, t = plan_workers(available_cores(), n_cases, workers, threads)
    print(f"sweep: local cluster of {w} worker process(es), {t} thread(s) per case "
          f"({available_cores()} cores)", file=stream, flush=True)
    import dask

    # silence_logs CRITICAL: a case's failure is the sweep's own report (its
    # exit status and error); dask's ERROR records are its connections, e.g.
    # a worker whose heartbeat meets the scheduler closing at the end of a
    # sweep on a busy machine, logged with a traceback (seen in the test
    # suite) that would read as a crash of the sweep
    with dask.config.set(QUIET_CLUSTER):      # the nannies pass it on to the workers
        cluster = LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL,
                               env=thread_environment(1))
        c = Client(cluster)
        try:
            yield c, t, w, available_cores()
        finally:
            c.close()
            cluster.close()


def run_sweep(deck, cases: list[Case], outroot, *, client=None, scheduler: str | None = None,
              workers: int | None = None, threads: int | None = None, stream=None,
              progress_every: float = 30.0, poll: float = 2.0,
              report: bool = True) -> SweepResult:
    """Run ``deck`` for every case into ``OUTROOT/CASE`` (see the module doc).

    client: a ``distributed.Client`` to use; scheduler: the address (or
    scheduler JSON file) of a running cluster; neither: a LocalCluster of
    ``workers`` processes (default: one per core, at most one per case).
    threads: numba/BLAS threads per case (default: cores / workers on the
    local cluster, 1 on another). report: each case writes ``CASE/report.html``
    as it ends and the sweep ``OUTROOT/index.html`` at its end
    (deckrun.plots.report). Returns the :class:`SweepResult`; the summary is
    written also when cases fail.
    """
    stream = stream if stream is not None else sys.stdout
    deck = Path(deck).resolve()
    outroot = Path(outroot).resolve()
    outroot.mkdir(parents=True, exist_ok=True)
    sweep_id = uuid.uuid4().hex
    with atomic_open(outroot / SWEEP_FILE, "w") as handle:
        json.dump({"deck": str(deck), "started": _now(),
                   "cases": [{"name": c.name, "variables": c.variables} for c in cases]},
                  handle, indent=1)
    result = SweepResult()
    todo = []
    for case in cases:
        done = outroot / case.name / DONE_FILE
        if done.exists():
            result.records[case.name] = dict(json.loads(done.read_text(encoding="utf-8")),
                                             status="skipped")
        else:
            result.records[case.name] = {"case": case.name, "status": "waiting"}
            todo.append(case)
    before = len(cases) - len(todo)
    print(f"sweep: {len(cases)} case(s) of {deck.name} in {outroot}: {before} finished "
          f"before, {len(todo)} to run", file=stream, flush=True)
    if todo:
        with _cluster(client, scheduler, workers, threads, len(todo), stream) as (c, t, slots,
                                                                                  cores):
            _drive(c, t, slots, deck, todo, outroot, sweep_id, result, before, len(cases),
                   stream, progress_every, poll, report, cores)
    result.summary = write_summary(outroot, cases, result.records)
    if report:
        result.index = write_index(outroot, stream)
    n_failed = len(result.failed)
    pages = f", pages in {result.index}" if result.index is not None else ""
    print(f"sweep: finished: {len(cases) - n_failed} done, {n_failed} failed; summary in "
          f"{result.summary}{pages}", file=stream, flush=True)
    return result


def _drive(client, threads, slots, deck, todo, outroot, sweep_id, result, before, total,
           stream, progress_every, poll, report, cores=None):
    from distributed import wait as distributed_wait

    specs = {case.name: {"name": case.name, "deck": str(deck), "outdir": str(outroot / case.name),
                         "variables": dict(case.variables), "threads": threads,
                         "pool_threads": cores, "sweep": sweep_id, "cwd": os.getcwd(),
                         "report": report, "environ": sweep_environment()}
             for case in todo}
    shares: dict[str, int] = {}          # threads last written to each running case
    futures = {client.submit(run_case, spec, key=f"deckrun-case-{name}-{sweep_id[:8]}",
                             pure=False, retries=0): name for name, spec in specs.items()}
    progress = Progress(total, before, slots, stream,
                        outdirs={name: spec["outdir"] for name, spec in specs.items()})
    # cases finished before give the first duration estimate
    progress.durations += [float(r["wall_s"]) for r in result.records.values()
                           if r.get("status") == "skipped" and r.get("wall_s")]
    progress.show(progress_every, force=True)
    pending = set(futures)
    while pending:
        try:
            events = client.get_events(EVENT_TOPIC)
        except Exception:
            events = ()
        for _, msg in events:         # idempotent: the scheduler keeps a bounded log
            if isinstance(msg, dict) and msg.get("sweep") == sweep_id and msg.get("state") == "running":
                name = msg["case"]
                if result.records.get(name, {}).get("status") == "waiting":
                    progress.running[name] = float(msg.get("time", time.time()))
                    result.records[name]["status"] = "running"
        for fut in [f for f in pending if f.done()]:
            pending.discard(fut)
            name = futures[fut]
            try:
                record = fut.result()
            except Exception as err:          # the worker died, the task was lost...
                record = {"case": name, "status": "failed", "exit_status": None, "wall_s": None,
                          "error": f"{type(err).__name__}: {err}"}
            started = progress.running.pop(name, None)
            result.records[name] = record
            if record["status"] == "failed":
                progress.failed += 1
                first = (record.get("error") or "").strip().replace("\n", " | ")
                print(f"sweep: case {name} failed (exit status {record.get('exit_status')}): "
                      f"{first}", file=stream, flush=True)
            else:
                progress.done += 1
                if record["status"] == "done" and record.get("wall_s") is not None:
                    progress.durations.append(float(record["wall_s"]))
                elif started is not None:
                    progress.durations.append(time.time() - started)
                how = " (resumed from its checkpoint)" if record.get("resumed") else ""
                print(f"sweep: case {name} done in {_clock(record.get('wall_s') or 0)}{how}",
                      file=stream, flush=True)
        if cores is not None and len(pending) == len(progress.running):
            share_cores(progress.running, cores, threads, specs, shares)
        progress.show(progress_every)
        if pending:
            # block until a case ends or ``poll`` s pass (new "running"
            # events are read then): no busy loop taking CPU from the cases
            try:
                distributed_wait(list(pending), timeout=poll, return_when="FIRST_COMPLETED")
            except TimeoutError:
                pass


def share_cores(running, cores, threads, specs, shares) -> None:
    """Once no case waits (every pending case runs), write each running
    case's threads file with its :func:`core_shares` where that changed
    (``shares``: case name -> threads last written, updated). A case whose
    folder cannot be written is passed over."""
    for name, count in core_shares(sorted(running), cores, threads).items():
        if shares.get(name) == count:
            continue
        try:
            write_threads(Path(specs[name]["outdir"]) / THREADS_FILE, count)
        except OSError:
            continue
        shares[name] = count


def write_threads(path: Path, count: int) -> None:
    """Write a case's threads file (one integer, atomically), the count
    :class:`deckrun.driver.thread_share.ThreadShare` reads."""
    with atomic_open(path, "w") as handle:
        handle.write(f"{int(count)}\n")


# ---------------------------------------------------------------- summary


def _last_thermo_row(folder: Path) -> dict:
    path = folder / THERMO_FILE
    if not path.exists():
        return {}
    try:
        header, rows = read_csv(path)
    except (OSError, ValueError):
        return {}
    rows = [r for r in rows if len(r) == len(header or [])]
    return dict(zip(header, rows[-1])) if header and rows else {}


def _run_info(folder: Path) -> dict:
    try:
        return json.loads((folder / RUN_INFO_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _record_of(folder: Path) -> dict:
    for name in (DONE_FILE, FAILED_FILE):
        try:
            return json.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
    return {}


def write_summary(outroot, cases: list[Case], records: dict[str, dict] | None = None) -> Path:
    """``OUTROOT/summary.csv``: one row per case -- ``case``, its variables,
    ``status`` (done, failed, or not run), ``skipped`` (1: finished before
    this sweep), ``exit_status``, ``wall_s`` (s), ``resumed``, the last
    thermo row (its columns, prefixed ``final_`` where a name is also a
    variable), the run.json values of :data:`RUN_INFO_COLUMNS` (prefixed
    ``run_`` where a name is also a variable), ``xi_end`` and ``xi_fit``
    (xi of Z - Z_0 = xi (phi - phi_0)^0.5 by the paper's end-point
    definition and by our least-squares fit,
    :func:`deckrun.plots.definitions.summary_values`; empty without Z or a
    jamming reference), and ``error``; written atomically."""
    from deckrun.plots.definitions import SUMMARY_COLUMNS, summary_values

    outroot = Path(outroot)
    records = records or {}
    var_names: list[str] = []
    for c in cases:
        var_names += [k for k in c.variables if k not in var_names]
    thermo: dict[str, dict] = {}
    thermo_cols: list[str] = []
    for c in cases:
        row = _last_thermo_row(outroot / c.name)
        thermo[c.name] = row
        thermo_cols += [k for k in row if k not in thermo_cols]
    reserved = set(var_names) | {"case", "status", "skipped", "exit_status", "wall_s", "resumed",
                                 "error"} | set(RUN_INFO_COLUMNS) | set(SUMMARY_COLUMNS)
    shown = {k: (f"final_{k}" if k in reserved else k) for k in thermo_cols}
    # a run.json value under a variable's name (shape, mu) is the run's own
    # reading of it ("polygon" for -var shape pentagon): kept, as run_NAME
    info_shown = [f"run_{k}" if k in var_names else k for k in RUN_INFO_COLUMNS]
    header = (["case", *var_names, "status", "skipped", "exit_status", "wall_s", "resumed"]
              + [shown[k] for k in thermo_cols] + info_shown + list(SUMMARY_COLUMNS) + ["error"])
    rows = []
    for c in cases:
        folder = outroot / c.name
        rec = dict(_record_of(folder))
        rec.update(records.get(c.name) or {})
        status = rec.get("status", "not run")
        skipped = status == "skipped"
        if status in ("skipped", "done"):
            status = "done"
        elif status in ("waiting", "running"):
            status = "not run"
        info = _run_info(folder)
        row = [c.name, *[c.variables.get(k, "") for k in var_names], status, int(skipped),
               "" if rec.get("exit_status") is None else rec["exit_status"],
               "" if rec.get("wall_s") is None else rec["wall_s"], int(bool(rec.get("resumed")))]
        row += [thermo[c.name].get(k, "") for k in thermo_cols]
        row += ["" if info.get(k) is None else info[k] for k in RUN_INFO_COLUMNS]
        derived = summary_values(folder) if folder.is_dir() else {}
        row += [derived.get(k, "") for k in SUMMARY_COLUMNS]
        row.append((rec.get("error") or "").replace("\n", " | ") if status == "failed" else "")
        rows.append(row)
    return write_table_csv(outroot / SUMMARY_FILE, header, rows)
