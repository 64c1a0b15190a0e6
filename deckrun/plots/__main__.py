"""``python -m deckrun.plots FIGURE RUN_DIR [RUN_DIR ...] -o out.png [options]``,
``python -m deckrun.plots all RUN_DIR [RUN_DIR ...] -o FOLDER`` (every figure
the data allow, the others skipped with the reason) and
``python -m deckrun.plots report RUN_DIR|SWEEP_DIR [-o page.html]`` (one HTML
page per run; a sweep's index page, :mod:`deckrun.plots.report`),
``python -m deckrun.plots paper STUDY_DIR -o FOLDER [--page PAGE.md]`` (the
study's figures and tables, :mod:`deckrun.plots.study_page`) and
``python -m deckrun.plots study-data SWEEP_DIR -o FOLDER`` (its reduced data).

Exit status: 0 written; 2 a missing file/column/metadata or a bad argument
(the message names what is missing; no traceback), or a figure skipped for
want of a jamming reference (nothing written; ``all`` and ``report`` skip
such figures and exit 0). Warnings (a model fit that failed and is drawn
as failed) go to stderr.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from deckrun.errors import EXIT_DECK_ERROR, EXIT_OK
from deckrun.plots import FIGURES, PlotDataError, plot_figure
from deckrun.plots.registry import figure_names
from deckrun.plots.run_data import Z_COLUMNS, MissingJammingReference, PlotWarning

PROG = "python -m deckrun.plots"
#: pseudo-figures of the command line
ALL, REPORT, PAPER, STUDY_DATA = "all", "report", "paper", "study-data"

# CLI option -> run.json key; each takes one value (all runs) or one per run folder
META_OPTIONS = {"n_sides": ("--n-sides", int), "mu": ("--mu", float), "E": ("--E", float),
                "phi_jam": ("--phi-jam", float), "Z_jam": ("--z-jam", float)}


def _listing_line(name: str) -> str:
    spec = FIGURES[name]
    needs = f" [needs a jamming reference: {', '.join(spec.jamming)}]" if spec.jamming else ""
    return f"{name:<16} {spec.paper:<12} {spec.summary}{needs}"


def _parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {_listing_line(name)}" for name in figure_names())
    p = argparse.ArgumentParser(
        prog=PROG, allow_abbrev=False,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Draw one of the paper's figures from deckrun output folders "
                    "(thermo.csv, compute CSVs, run.json), overlaying the runs; 'all': every "
                    "figure the data allow; 'report': one HTML page per run folder (or the "
                    "index page of a sweep folder and its cases' pages).",
        epilog=f"figures:\n{listing}\n  {ALL:<16} {'':<12} every figure above the data allow "
               f"(-o FOLDER, default figures/)\n  {REPORT:<16} {'':<12} RUN_DIR or SWEEP_DIR -> "
               f"report.html / index.html (-o HTML)\n  {PAPER:<16} {'':<12} STUDY_DIR -> every "
               f"figure over its cases and tables.md (-o FOLDER; --page PAGE.md rewrites the "
               f"page's generated block)\n  {STUDY_DATA:<16} {'':<12} SWEEP_DIR -> the reduced "
               f"data of its cases (-o FOLDER)\n\nexit status: 0 ok, 2 missing data "
               f"(or no jamming reference for the figure) or bad arguments")
    p.add_argument("figure", nargs="?", help="figure name (see below), 'all' or 'report'")
    p.add_argument("run_dirs", nargs="*", metavar="RUN_DIR", help="run output folders")
    p.add_argument("-o", "--output", metavar="PATH",
                   help="PNG to write (default FIGURE.png); all: the folder (default figures); "
                        "report: the HTML page (default RUN_DIR/report.html, "
                        "SWEEP_DIR/index.html)")
    p.add_argument("--dpi", type=int, default=None,
                   help="PNG resolution (default 150; report: 100)")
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
    g.add_argument("--particles", choices=("all", "interior"),
                   help="connectivity: P_c over every non-rattler (all, the default) or over "
                        "those with no wall contact (interior)")
    g.add_argument("--xi", choices=("fit", "end"),
                   help="phi_pe, bulk_modulus: the model's xi, least squares over Z(phi) (fit, "
                        "the default) or the paper's (Z_max - Z_0)/(phi_max - phi_0)^0.5 from "
                        "the end state (end)")
    g.add_argument("--x", dest="x", choices=("PE", "phi"),
                   help="kinds: the abscissa, P/E (PE, log axis, the default) or phi")
    g.add_argument("--strain", choices=("ours", "paper", "persist"),
                   help="local_strain: eps_l (ours, the default), the paper's <ln(l/<d>)> less "
                        "its jamming value (paper), or <ln(l/l_0)> over the contacts since "
                        "jamming (persist)")
    g.add_argument("--field", help="snapshot: cell field to colour by (default pressure)")
    g.add_argument("--dump", help="snapshot: particle dump stem in the run folder (default: found)")
    g.add_argument("--index", type=int, nargs="+",
                   help="snapshot: dump index (default -1, the last); several: one panel each, "
                        "on one colour scale (e.g. --index 0 1 -1)")
    g.add_argument("--no-chains", dest="chains", action="store_const", const=False,
                   help="snapshot: leave the force chains out")
    g.add_argument("--zoom", type=float, metavar="F",
                   help="snapshot: a close-up, the central F x F of the box (0 < F <= 1), "
                        "with the mesh drawn (default 1: the whole box)")
    p.add_argument("--phi-from", dest="phi_from", choices=("current", "initial"),
                   default="current",
                   help="the packing fraction of every figure: thermo phi, on current areas "
                        "(current, the default), or phi_initial, on undeformed areas (initial)")
    p.add_argument("--z-from", dest="z_from", choices=("Z", "Z_pp", "Z_Nc"), default="Z",
                   help="the coordination of every figure, a thermo column, Z_0 its run.json "
                        "value at jamming: Z (Z_jam: a wall contact counted for its particle, "
                        "the default), Z_pp (Z_pp_jam: particle pairs only), Z_Nc (Z_Nc_jam: "
                        "2 N_c / N_p); --z-jam gives that Z_0")
    p.add_argument("--dumps-of", nargs="+", metavar="CASE",
                   help="study-data: cases whose dumps nearest P/E 0.025, 0.1 and 0.3 are copied "
                        "(reduced to the fields the snapshot figures draw)")
    p.add_argument("--page", metavar="PAGE.md",
                   help="paper: the Markdown page whose generated block takes the tables")
    p.add_argument("--seeds", metavar="SEEDS_DIR",
                   help="paper: a seed study of the same cases (the study deck with -var seed "
                        "over several seeds, usually at a smaller N), whose spread and the "
                        "paper's trends judged against it join the tables")
    p.add_argument("--element-study", dest="element_study", nargs="+", metavar="DIR",
                   help="paper: studies of cases run with another element (the study deck with "
                        "-var formulation T3), tabled beside the cases of STUDY_DIR or --seeds "
                        "that differ from them only in the element; the figures of one at "
                        "STUDY_DIR's N are drawn into FOLDER/ELEMENT")
    p.add_argument("--protocol-study", dest="protocol_study", metavar="DIR",
                   help="paper: a study of the --seeds cases jammed otherwise (the study deck "
                        "with -var jam_mu 0: jammed frictionless), tabled beside them")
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
        # --z-jam gives Z_0 of the coordination the figures draw
        target = Z_COLUMNS[args.z_from] if key == "Z_jam" else key
        for k in range(n_runs):
            metas[k][target] = values[0] if len(values) == 1 else values[k]
    return metas


def _print_warnings(caught) -> None:
    """PlotWarnings as 'python -m deckrun.plots: warning: ...'; others as Python
    formats them. Written to stderr directly: inside ``catch_warnings(record=True)``
    warnings.showwarning would append to ``caught`` while it is being read."""
    for item in list(caught):
        if issubclass(item.category, PlotWarning):
            print(f"{PROG}: warning: {item.message}", file=sys.stderr)
        else:
            sys.stderr.write(warnings.formatwarning(item.message, item.category, item.filename,
                                                    item.lineno))


def _print_outcomes(outcomes) -> None:
    """Each drawn figure's path on stdout; its warnings, or why it was skipped, on stderr."""
    for o in outcomes:
        for text in o.warnings:
            print(f"{PROG}: warning: {text}", file=sys.stderr)
        if o.drawn:
            print(o.path)
        else:
            why = "needs a jamming reference" if o.needs_jamming else "missing data"
            print(f"{PROG}: skipped {o.name} ({why}): {o.skipped}", file=sys.stderr)


def _all(args) -> int:
    """Every figure the runs allow into a folder; the skipped ones said on stderr."""
    from deckrun.plots import load_runs
    from deckrun.plots.gallery import draw_every_figure

    folder = args.output or "figures"
    runs = load_runs(args.run_dirs, args.label, _meta(args, len(args.run_dirs)), args.phi_from,
                     args.z_from)
    outcomes = draw_every_figure(runs, folder, dpi=args.dpi or 150)
    _print_outcomes(outcomes)
    drawn = sum(o.drawn for o in outcomes)
    print(f"{PROG}: {drawn} figure(s) written to {folder}, {len(outcomes) - drawn} skipped",
          file=sys.stderr)
    return EXIT_OK


def _report(args) -> int:
    from deckrun.plots.report import REPORT_DPI, write_report

    if len(args.run_dirs) != 1:
        raise PlotDataError("report takes one RUN_DIR or SWEEP_DIR")
    path = write_report(args.run_dirs[0], args.output, dpi=args.dpi or REPORT_DPI,
                        stream=sys.stdout)
    print(path)
    return EXIT_OK


def _paper(args) -> int:
    from deckrun.plots.study_page import write_study_page

    if len(args.run_dirs) != 1 or not args.output:
        raise PlotDataError("paper takes one STUDY_DIR and -o FOLDER")
    outcomes, tables = write_study_page(args.run_dirs[0], args.output, page=args.page,
                                        dpi=args.dpi or 110, seeds_dir=args.seeds,
                                        element_dirs=args.element_study or (),
                                        protocol_dir=args.protocol_study)
    _print_outcomes(outcomes)
    print(tables)
    if args.page:
        print(args.page)
    return EXIT_OK


def _study_data(args) -> int:
    from deckrun.plots.study_page import copy_reduced_data

    if len(args.run_dirs) != 1 or not args.output:
        raise PlotDataError("study-data takes one SWEEP_DIR and -o FOLDER")
    for folder in copy_reduced_data(args.run_dirs[0], args.output, dumps_of=args.dumps_of or ()):
        print(folder)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = _parser()
    args = parser.parse_intermixed_args(argv)
    if args.list:
        for name in figure_names():
            print(_listing_line(name))
        return EXIT_OK
    if not args.figure or not args.run_dirs:
        parser.print_usage(sys.stderr)
        print(f"{PROG}: error: give a FIGURE (or all, report) and at least one RUN_DIR",
              file=sys.stderr)
        return EXIT_DECK_ERROR
    options = {k: getattr(args, k) for k in ("table", "steps", "phi", "max_curves", "window",
                                             "eps_max", "c_values", "particles", "xi", "strain",
                                             "field", "dump", "index", "chains", "zoom", "x")}
    if options["index"] is not None and len(options["index"]) == 1:
        options["index"] = options["index"][0]
    output = args.output or f"{args.figure}.png"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlotWarning)
        try:
            if args.figure == ALL:
                return _all(args)
            if args.figure == REPORT:
                return _report(args)
            if args.figure == PAPER:
                return _paper(args)
            if args.figure == STUDY_DATA:
                return _study_data(args)
            plot_figure(args.figure, args.run_dirs, output, labels=args.label,
                        meta=_meta(args, len(args.run_dirs)), dpi=args.dpi or 150,
                        phi_from=args.phi_from, z_from=args.z_from, **options)
        except MissingJammingReference as err:
            print(f"{PROG}: skipped {args.figure}, nothing written: {err}", file=sys.stderr)
            return EXIT_DECK_ERROR
        except PlotDataError as err:
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return EXIT_DECK_ERROR
        finally:
            _print_warnings(caught)
    print(output)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
