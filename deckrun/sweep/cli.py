"""``deckrun sweep`` command line (see :mod:`deckrun.sweep`).

Exit status: 0 every case done; 2 a mistake on the command line, in the
table or in the deck (each case's deck is validated with ``--check``
before anything runs); 3 some case failed (the others ran; the summary
lists the errors); 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from deckrun.errors import EXIT_DECK_ERROR, EXIT_OK, EXIT_RUNTIME_ERROR, DeckError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="deckrun sweep",
        description="Run a deck over the cartesian product of variable values (or the rows of "
                    "a table) on dask.distributed: one output folder per case, a re-run skips "
                    "finished cases and resumes killed ones from their checkpoints.",
        epilog="Exit status: 0 all cases done, 2 command-line / table / deck error, 3 some case "
               "failed. docs/sweep.md: outputs, progress, dask-jobqueue (SLURM/PBS) recipe.")
    p.add_argument("deck", help="the deck file")
    p.add_argument("-var", "--var", nargs="+", action="append", default=[], metavar="NAME V",
                   help="a sweep variable and its values: -var mu 0 0.1 0.2 (one value: the "
                        "same for every case)")
    p.add_argument("--table", metavar="FILE",
                   help="cases as rows of a table (header of variable names; CSV, TSV or "
                        "blank-separated); combined with every -var combination")
    p.add_argument("-o", "--output", default="sweep", metavar="OUTROOT",
                   help="folder of the case folders and summary.csv (default: ./sweep)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask scheduler address (tcp://host:8786) or scheduler JSON file of a "
                        "running cluster (default: a LocalCluster on this machine)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster: worker processes, one case each (default: one per core, "
                        "at most one per case)")
    p.add_argument("--threads", type=int, metavar="T",
                   help="numba/BLAS threads per case (default: cores / workers locally, 1 on "
                        "--scheduler)")
    p.add_argument("--progress-every", type=float, default=30.0, metavar="S",
                   help="seconds between progress lines when nothing changes (default 30)")
    p.add_argument("--no-check", action="store_true",
                   help="do not validate each case's deck (--check) before running")
    p.add_argument("--no-report", dest="report", action="store_false",
                   help="write no HTML pages (default: CASE/report.html as each case ends, "
                        "OUTROOT/index.html at the end)")
    return p


def _check_cases(deck: str, cases) -> None:
    """Validate the deck with each case's variables (no engine runs)."""
    import io

    from deckrun.interpreter import Interpreter

    for case in cases:
        variables = {k: [v] for k, v in case.variables.items()}
        try:
            Interpreter(variables=variables, check=True, stdout=io.StringIO()).run_file(deck)
        except DeckError as exc:
            exc.message = f"case {case.name}: {exc.message}"
            exc.args = (exc.message,)
            raise


def main(argv: list[str] | None = None) -> int:
    """``deckrun sweep ...``; returns the exit status."""
    from deckrun.deck.diagnostics import format_error
    from deckrun.sweep.cases import build_cases, parse_var_options, read_table

    args = _parser().parse_args(argv)
    try:
        if not os.path.isfile(args.deck):
            raise DeckError(f"sweep: deck file not found: '{args.deck}'")
        if args.workers is not None and args.workers < 1:
            raise DeckError("sweep: --workers must be at least 1")
        if args.threads is not None and args.threads < 1:
            raise DeckError("sweep: --threads must be at least 1")
        variables = parse_var_options(args.var)
        table = read_table(args.table) if args.table else None
        if not variables and table is None:
            raise DeckError("sweep: nothing to sweep: give -var NAME V1 V2 ... or --table FILE")
        cases = build_cases(variables, table)
        if not args.no_check:
            _check_cases(args.deck, cases)
    except DeckError as exc:
        print(format_error(exc), file=sys.stderr)
        return EXIT_DECK_ERROR
    from deckrun.sweep.runner import run_sweep
    try:
        result = run_sweep(args.deck, cases, Path(args.output), scheduler=args.scheduler,
                           workers=args.workers, threads=args.threads, stream=sys.stdout,
                           progress_every=args.progress_every, report=args.report)
    except KeyboardInterrupt:
        print("deckrun sweep: interrupted; the running cases write checkpoints as they stop; "
              "run the same command again to continue", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"deckrun sweep: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME_ERROR
    return EXIT_RUNTIME_ERROR if result.failed else EXIT_OK
