"""Bad input at scale: mutants of the shipped decks through ``deckrun
DECK --check`` and a short run (``deckrun.testing.deck_mutants``).

    python benchmarks/fuzz_decks.py [COUNT] [--seed S] [--no-run] [--show K] [--folder DIR]

COUNT mutants (default 10000) of ``decks/in.*``, ``decks/study/in.study``
and ``tests/decks/**``, each checked, and each that passes --check run for
a few steps with a few particles, through the command line's ``main()``
in a worker process (one import, no start-up per mutant). A short run
that outlasts its time (``RUN_TIMEOUT``) is stopped and counted as timed
out; one stuck where no signal reaches it (inside a compiled kernel or
the mesher) ends its worker, which is counted the same and a new worker
goes on after it. Prints how many were rejected by --check, by the run,
passed or timed out, the tracebacks (must be 0), the errors without
file:line:col (must be 0), the exit statuses and the time; the first K
failures in full. Exit status 1 when any traceback or unpositioned error
was found.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

# this checkout's deckrun, wherever the script is started from
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from deckrun.testing import deck_mutants as dm  # noqa: E402

#: a stage that takes this many times RUN_TIMEOUT is stuck where SIGALRM cannot reach
HARD_FACTOR = 3.0


def worker(count: int, seed: int, start: int, folder: Path, short_run: bool) -> int:
    """Run mutants start.. of the seeded list; one JSON line per mutant on
    stdout; a stage stuck past the hard limit ends the process (status 75)
    after writing that mutant as hung."""
    state = {"index": None, "since": None}
    lock = threading.Lock()

    def watchdog():
        while True:
            time.sleep(1.0)
            with lock:
                k, since = state["index"], state["since"]
            if since is not None and time.perf_counter() - since > HARD_FACTOR * dm.RUN_TIMEOUT:
                print(json.dumps({"index": k, "hung": True}), flush=True)
                os._exit(75)

    threading.Thread(target=watchdog, daemon=True).start()
    for mutant in dm.mutants(count, seed)[start:]:
        with lock:
            state.update(index=mutant.index, since=time.perf_counter())
        verdicts = dm.run_mutant(mutant, folder, short_run=short_run)
        with lock:
            state.update(since=None)
        print(json.dumps({"index": mutant.index, "verdicts": [
            {"stage": v.stage, "status": v.status, "seconds": v.seconds,
             "traceback": v.traceback, "unpositioned": v.unpositioned} for v in verdicts]}),
            flush=True)
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("count", nargs="?", type=int, default=10000)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--no-run", action="store_true", help="--check only, no short runs")
    p.add_argument("--show", type=int, default=5, help="failures printed in full")
    p.add_argument("--folder", default=None, help="scratch folder (default: a temporary one)")
    p.add_argument("--progress", type=int, default=500, help="a figure line every N mutants")
    p.add_argument("--worker-from", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)

    if args.worker_from is not None:
        return worker(args.count, args.seed, args.worker_from, Path(args.folder),
                      not args.no_run)

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="deckrun_fuzz_") as tmp:
        folder = dm.prepare_folder(Path(args.folder or tmp))
        every = {m.index: m for m in dm.mutants(args.count, args.seed)}
        tally = dm.Tally()
        done = 0
        while done < args.count:
            cmd = [sys.executable, __file__, str(args.count), "--seed", str(args.seed),
                   "--folder", str(folder), "--worker-from", str(done)]
            cmd += ["--no-run"] if args.no_run else []
            with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) as proc:
                for line in proc.stdout:
                    record = json.loads(line)
                    mutant = every[record["index"]]
                    if record.get("hung"):
                        verdicts = [dm.Verdict("check", 0, 0.0),
                                    dm.Verdict("run", "timeout", HARD_FACTOR * dm.RUN_TIMEOUT)]
                    else:
                        verdicts = [dm.Verdict(**v) for v in record["verdicts"]]
                    tally.add(mutant, verdicts)
                    done = record["index"] + 1
                    if args.progress and done % args.progress == 0:
                        print(f"  {done} mutants, {time.perf_counter() - t0:.0f} s, "
                              f"{len(tally.tracebacks)} tracebacks, "
                              f"{len(tally.unpositioned)} unpositioned", file=sys.stderr,
                              flush=True)
            if proc.returncode not in (0, 75):
                print(f"worker stopped with status {proc.returncode} after mutant {done - 1}",
                      file=sys.stderr)
                done += 1       # the mutant it was on: counted as lost, not retried
    print(tally.report())
    print(f"wall seconds            {time.perf_counter() - t0:.1f}")
    for mutant, verdict in (tally.tracebacks + tally.unpositioned)[:args.show]:
        print("\n" + dm.describe(mutant, verdict))
    return 1 if tally.tracebacks or tally.unpositioned else 0


if __name__ == "__main__":
    sys.exit(main())
