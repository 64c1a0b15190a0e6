"""Replay recorded run histories through the ETA estimators, old and new.

    # record a run: what its progress bar saw, step by step
    python benchmarks/eta_replay.py record decks/in.pentagons -var N 100 -o /tmp/eta_run
    # replay: the predicted over the true time left at 10 ... 90 % of the run
    python benchmarks/eta_replay.py /tmp/eta_run/eta_history.csv [more.csv ...]
    python benchmarks/eta_replay.py          # the histories of benchmarks/eta_histories

``record`` runs a deck as ``deckrun DECK`` does (``deckrun.cli.main``, in
this process; every argument after ``record`` is the command line's) and
writes ``OUT/eta_history.csv``: for every step of every ``run`` command
the run (0, 1, ...), its step, the wall clock after the step (s from the
start of that run command), the process's CPU time (s, all its threads:
the cost of the steps without the machine's load), the engine's step size ``h`` and time (s) and
``Q``, the value of the run-until condition's quantity (PE in ``run until
PE >= 0.3``). The recorder wraps ``Progress.update`` and
``RunOutput.after_step`` and only reads the engine: the run is the same.

The replay takes the last ``run`` of each history (the ``run until``),
its target and relation from ``--target`` (default 0.3) and ``--relation``
(``>=``), and prints at 10, 25, 50, 75, 90 % of its wall time the
predicted time left over the true time left for

* ``old``: the rule before the estimator (kept here to compare with): the
  fraction from the quantity (the mean of its squared log-fraction and its
  linear fraction from its lowest value), extrapolated at the average
  rate since the first step;
* ``new``: the ETA of :class:`deckrun.driver.outputs.Progress` (its
  :class:`deckrun.driver.eta.EtaEstimator`) fed the same samples on the
  replayed clock (its work clock the wall clock from the first step);
* ``new steps``: the estimator's steps left over the true steps left (the
  model of the quantity alone, without the cost of a step);
* ``old fraction`` and ``new fraction``: the fraction the progress bar
  showed over the fraction of the wall time gone (``new``: the
  ``Progress`` of this checkout on the replayed clock).

A ratio of 1 is exact, 2 an ETA twice the time left. The cost of a step
also follows the machine's load (the 2-core machine is shared), which no
estimator from the run's history foresees.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

# the deckrun of this checkout, whichever is installed
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MARKS = (0.10, 0.25, 0.50, 0.75, 0.90)
#: the histories recorded with ``record`` (2-core machine shared with other
#: work, 23 Dec 2026): decks/in.pentagons -var N 100 (mu 0.4, 5 min 43 s)
#: and -var N 100 -var mu 0.0 (56 min)
HISTORIES = Path(__file__).resolve().parent / "eta_histories"


# ---------------------------------------------------------------- record
def record(argv):
    from deckrun import cli
    from deckrun.driver import outputs

    outdir = Path(argv[argv.index("-o") + 1]) if "-o" in argv else Path(".")
    rows = []
    state = {"run": -1, "t0": None, "engine": None}
    init, after_step, update = (outputs.Progress.__init__, outputs.RunOutput.after_step,
                                outputs.Progress.update)

    def recording_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        state["run"] += 1
        state["t0"] = time.perf_counter()
        state["cpu0"] = time.process_time()

    def recording_after_step(self, stats, steps_done, progress=None, force=False, end=False):
        state["engine"] = self.engine
        return after_step(self, stats, steps_done, progress, force=force, end=end)

    def recording_update(self, steps_done, values):
        engine = state["engine"]
        stats = None if engine is None else engine.last_stats
        rows.append({"run": state["run"], "step": steps_done,
                     "wall_s": time.perf_counter() - state["t0"],
                     "cpu_s": time.process_time() - state["cpu0"],
                     "h": "" if stats is None else stats.h,
                     "time": "" if engine is None else engine.time,
                     "Q": values.get(self.name, "") if self.name else ""})
        return update(self, steps_done, values)

    outputs.Progress.__init__ = recording_init
    outputs.RunOutput.after_step = recording_after_step
    outputs.Progress.update = recording_update
    try:
        return cli.main(argv)
    finally:
        outdir.mkdir(parents=True, exist_ok=True)
        with open(outdir / "eta_history.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, ["run", "step", "wall_s", "cpu_s", "h", "time", "Q"])
            writer.writeheader()
            writer.writerows(rows)
        print(f"eta_replay: {len(rows)} steps -> {outdir / 'eta_history.csv'}", file=sys.stderr)


# ---------------------------------------------------------------- replay
def read_history(path, clock="wall_s"):
    """(step, clock, Q) arrays of the last run of history ``path``; ``clock``:
    the column taken as the time (wall_s, or cpu_s where recorded)."""
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    last = max(int(r["run"]) for r in rows)
    rows = [r for r in rows if int(r["run"]) == last]
    step = np.array([int(r["step"]) for r in rows])
    wall = np.array([float(r[clock]) for r in rows])
    q = np.array([float(r["Q"]) if r["Q"] not in ("", None) else np.nan for r in rows])
    return step, wall, q


def old_eta(step, wall, q, target):
    """The (ETA, fraction) of the rule before the estimator at every sample
    (ETA NaN: "--")."""
    out, fraction = np.full(len(step), np.nan), np.zeros(len(step))
    v0 = origin = None
    for i, v in enumerate(q):
        if v0 is None or v < v0:
            v0 = v
        linear = (v - v0) / (target - v0)
        if v0 > 0 and v > 0 and target / v0 > 10.0:
            log = math.log(max(v, v0) / v0) / math.log(target / v0)
            f = 0.5 * (log ** 2 + max(linear, 0.0))
        else:
            f = linear
        f = fraction[i] = min(max(f, 0.0), 1.0)
        if origin is None:
            origin = (wall[i], f)
        done = f - origin[1]
        if done >= 0.01:
            out[i] = (wall[i] - origin[0]) * (1 - f) / done
    return out, fraction


def new_eta(step, wall, q, target, relation):
    """The estimator's (time left, steps left) at every sample, and the
    fraction the progress bar shows (``Progress`` on a replayed clock)."""
    from deckrun.driver.outputs import Progress

    clock = [wall[0]]
    progress = Progress(f"Q {relation} {target!r}", 10 ** 9, stream=io.StringIO(),
                        clock=lambda: clock[0])
    eta, left = np.full(len(step), np.nan), np.full(len(step), np.nan)
    fraction = np.zeros(len(step))
    for i in range(len(step)):
        clock[0] = wall[i]
        fraction[i] = progress.update(int(step[i]), {"Q": q[i]})
        eta[i], left[i] = progress.eta(), progress.estimator.steps_left()
    return eta, left, fraction


def ratios(values, truth, wall):
    """``values / truth`` at the samples where MARKS of the wall time are reached."""
    out = []
    for mark in MARKS:
        i = min(int(np.searchsorted(wall, wall[0] + mark * (wall[-1] - wall[0]))), len(wall) - 1)
        out.append(values[i] / truth[i] if truth[i] > 0 else math.nan)
    return out


def replay(paths, target, relation, clock="wall_s"):
    head = "  ".join(f"{100 * m:5.0f}%" for m in MARKS)
    for path in paths:
        step, wall, q = read_history(path, clock)
        time_left, steps_left = wall[-1] - wall, (step[-1] - step).astype(float)
        eta, left, fraction = new_eta(step, wall, q, target, relation)
        old, old_fraction = old_eta(step, wall, q, target)
        elapsed = (wall - wall[0]) / (wall[-1] - wall[0])
        print(f"{path}: {len(step)} steps, {wall[-1] - wall[0]:.0f} s ({clock}), "
              f"{q[0]:.3g} -> {q[-1]:.3g}")
        print(f"  {'predicted / true left at':<26}{head}")
        for name, values, truth in (("old", old, time_left), ("new", eta, time_left),
                                    ("new steps", left, steps_left),
                                    ("old fraction / true", old_fraction, elapsed),
                                    ("new fraction / true", fraction, elapsed)):
            cells = "  ".join(f"{r:6.2f}" for r in ratios(values, truth, wall))
            print(f"  {name:<26}{cells}")


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "record":
        return record(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("histories", nargs="*", default=sorted(str(p) for p in HISTORIES.glob("*.csv")),
                    help="eta_history.csv files (of 'record'; default: those in "
                         "benchmarks/eta_histories)")
    ap.add_argument("--target", type=float, default=0.3, help="the run-until target (0.3)")
    ap.add_argument("--relation", default=">=", help="the run-until relation (>=)")
    ap.add_argument("--clock", default="wall_s", choices=("wall_s", "cpu_s"),
                    help="the time replayed: the wall clock (what the user waits) or the "
                         "process's CPU time (the steps' own cost, without the machine's load)")
    args = ap.parse_args(argv)
    replay(args.histories, args.target, args.relation, args.clock)
    return 0


if __name__ == "__main__":
    sys.exit(main())
