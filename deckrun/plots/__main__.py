"""``python -m deckrun.plots FIGURE RUN_DIR [RUN_DIR ...] -o out.png [options]``.

Exit status: 0 written; 2 a missing file/column/metadata or a bad argument
(the message names what is missing; no traceback).
"""

from __future__ import annotations

import argparse
import sys

from deckrun.errors import EXIT_DECK_ERROR, EXIT_OK
from deckrun.plots import FIGURES, PlotDataError, plot_figure
from deckrun.plots.registry import figure_names

# CLI option -> run.json key; each takes one value (all runs) or one per run folder
META_OPTIONS = {"n_sides": ("--n-sides", int), "mu": ("--mu", float), "E": ("--E", float),
                "phi_jam": ("--phi-jam", float), "Z_jam": ("--z-jam", float)}


def _parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {name:<16} {FIGURES[name].paper:<8} {FIGURES[name].summary}"
                        for name in figure_names())
    p = argparse.ArgumentParser(
        prog="python -m deckrun.plots", allow_abbrev=False,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Draw one of the paper's figures from deckrun output folders "
                    "(thermo.csv, compute CSVs, run.json), overlaying the runs.",
        epilog=f"figures:\n{listing}\n\nexit status: 0 ok, 2 missing data or bad arguments")
    p.add_argument("figure", nargs="?", help="figure name (see below)")
    p.add_argument("run_dirs", nargs="*", metavar="RUN_DIR", help="run output folders")
    p.add_argument("-o", "--output", metavar="PNG", help="PNG to write (default FIGURE.png)")
    p.add_argument("--dpi", type=int, default=150, help="PNG resolution (default 150)")
    p.add_argument("--label", nargs="+", metavar="LABEL", help="legend label, one per run folder")
    for key, (flag, kind) in META_OPTIONS.items():
        p.add_argument(flag, dest=key, nargs="+", type=kind, metavar="VALUE",
                       help=f"run.json '{key}' override: one value, or one per run folder")
    g = p.add_argument_group("figure options (only where the figure takes them)")
    g.add_argument("--table", help="ID of the table compute (files ID_NNNNNN.csv); "
                                   "default: the figure's name")
    g.add_argument("--steps", nargs="+", type=int, help="output steps of the PDF curves")
    g.add_argument("--phi", nargs="+", type=float, help="packing fractions of the PDF curves "
                                                       "(nearest output step)")
    g.add_argument("--max-curves", type=int, help="PDF curves when no --steps/--phi (default 5)")
    g.add_argument("--window", type=int, help="bulk_modulus: samples per local slope (default 7)")
    g.add_argument("--eps-max", type=float, help="local_strain: keep eps_v <= EPS_MAX")
    g.add_argument("--c", dest="c_values", nargs="+", type=int,
                   help="connectivity: the c of the P_c curves (default 3 4 5 6 7)")
    g.add_argument("--field", help="snapshot: cell field to colour by (default pressure)")
    g.add_argument("--dump", help="snapshot: particle dump stem in the run folder (default: found)")
    g.add_argument("--index", type=int, help="snapshot: dump index (default -1, the last)")
    g.add_argument("--no-chains", dest="chains", action="store_const", const=False,
                   help="snapshot: leave the force chains out")
    p.add_argument("--list", action="store_true", help="list the figures and exit")
    return p


def _meta(args, n_runs: int) -> list[dict]:
    metas = [{} for _ in range(n_runs)]
    for key, (flag, _) in META_OPTIONS.items():
        values = getattr(args, key)
        if values is None:
            continue
        if len(values) not in (1, n_runs):
            raise PlotDataError(f"{flag} takes one value or one per run folder "
                                f"({n_runs}), got {len(values)}")
        for k in range(n_runs):
            metas[k][key] = values[0] if len(values) == 1 else values[k]
    return metas


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = _parser()
    args = parser.parse_intermixed_args(argv)
    if args.list:
        for name in figure_names():
            print(f"{name:<16} {FIGURES[name].paper:<8} {FIGURES[name].summary}")
        return EXIT_OK
    if not args.figure or not args.run_dirs:
        parser.print_usage(sys.stderr)
        print("python -m deckrun.plots: error: give a FIGURE and at least one RUN_DIR",
              file=sys.stderr)
        return EXIT_DECK_ERROR
    options = {k: getattr(args, k) for k in ("table", "steps", "phi", "max_curves", "window",
                                             "eps_max", "c_values", "field", "dump", "index",
                                             "chains")}
    output = args.output or f"{args.figure}.png"
    try:
        plot_figure(args.figure, args.run_dirs, output, labels=args.label,
                    meta=_meta(args, len(args.run_dirs)), dpi=args.dpi, **options)
    except PlotDataError as err:
        print(f"python -m deckrun.plots: error: {err}", file=sys.stderr)
        return EXIT_DECK_ERROR
    print(output)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
