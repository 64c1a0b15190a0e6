"""Bad input at scale: mutants of the shipped decks through ``deckrun
DECK --check`` and a short run (``deckrun.testing.deck_mutants``).

    python benchmarks/fuzz_decks.py [COUNT] [--seed S] [--no-run] [--show K] [--folder DIR]

COUNT mutants (default 10000) of ``decks/in.*``, ``decks/study/in.study``
and ``tests/decks/**``, each checked, and each that passes --check run for
a few steps with a few particles, in this process through the command
line's ``main()``. Prints how many were rejected by --check, by the run,
passed or timed out, the tracebacks (must be 0), the errors without
file:line:col (must be 0), the exit statuses and the time; the first K
failures in full. Exit status 1 when any traceback or unpositioned error
was found.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

# this checkout's deckrun, wherever the script is started from
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from deckrun.testing.deck_mutants import (Tally, describe, mutants, prepare_folder,  # noqa: E402
                                         run_mutant)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("count", nargs="?", type=int, default=10000)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--no-run", action="store_true", help="--check only, no short runs")
    p.add_argument("--show", type=int, default=5, help="failures printed in full")
    p.add_argument("--folder", default=None, help="scratch folder (default: a temporary one)")
    p.add_argument("--progress", type=int, default=500, help="a figure line every N mutants")
    args = p.parse_args(argv)

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="deckrun_fuzz_") as tmp:
        folder = prepare_folder(Path(args.folder or tmp))
        tally = Tally()
        for k, mutant in enumerate(mutants(args.count, args.seed)):
            tally.add(mutant, run_mutant(mutant, folder, short_run=not args.no_run))
            if args.progress and (k + 1) % args.progress == 0:
                print(f"  {k + 1} mutants, {time.perf_counter() - t0:.0f} s, "
                      f"{len(tally.tracebacks)} tracebacks, {len(tally.unpositioned)} unpositioned",
                      file=sys.stderr, flush=True)
    print(tally.report())
    print(f"wall seconds            {time.perf_counter() - t0:.1f}")
    for mutant, verdict in (tally.tracebacks + tally.unpositioned)[:args.show]:
        print("\n" + describe(mutant, verdict))
    return 1 if tally.tracebacks or tally.unpositioned else 0


if __name__ == "__main__":
    sys.exit(main())
