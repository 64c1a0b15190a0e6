"""Run the regression decks and collect what the tests compare.

``python tests/decks/regression_runs.py`` rewrites
``tests/decks/regression/reference.json`` from the current code: do that
only when a change of results is intended, and say why in the commit.
``--jam`` first jams the scenes again (``jam.inc``) and rewrites the stored
``*_jammed.restart`` states the decks start from (a new jammed state is a
new sample of the packing: regenerate the references after it).
``--spread`` runs every deck under the perturbations of :data:`PERTURBATIONS`
(settings that leave the physics as it is) and prints, per compared
figure, the largest difference from the unperturbed run: the measured
spread the tolerances of test_regression_decks.py are set from.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent / "regression"
DECKS = sorted(p.stem for p in HERE.glob("*.deck"))
#: the thermo row at each mark: the first row with P/E at or past it
MARKS = (0.005, 0.01)
#: thermo columns compared at the marks
COMPARED = ("phi", "phi_initial", "PE", "Z", "gamma", "R", "eps", "eps_l", "P_ratio")

SOLVER_LINE = "solver     nlgs tol 1e-4 theta 0.5"
#: soft-stage settings that must not change the physics: other contact
#: solver paths and stopping points of the same tol (each solve's answer
#: is another point within tol of the exact one)
PERTURBATIONS = {
    "anderson 0": [(SOLVER_LINE, SOLVER_LINE + " anderson 0")],
    "anderson 3": [(SOLVER_LINE, SOLVER_LINE + " anderson 3")],
    "check_every 7": [(SOLVER_LINE, SOLVER_LINE + " check_every 7")],
}


def run_deck(name, output_dir, replace=()):
    """Run regression deck ``name`` into ``output_dir``, with the text
    substitutions ``replace`` ((old, new) pairs) made in compaction.inc;
    returns (interpreter, thermo rows as dicts of floats, run.json dict)."""
    from deckrun.interpreter import Interpreter

    folder = HERE
    if replace:
        folder = Path(tempfile.mkdtemp())
        for p in HERE.iterdir():
            shutil.copy(p, folder / p.name)
        inc = folder / "compaction.inc"
        text = inc.read_text()
        for old, new in replace:
            if old not in text:
                raise ValueError(f"{old!r} is not in compaction.inc")
            text = text.replace(old, new)
        inc.write_text(text)
    interp = Interpreter(output_dir=output_dir, stdout=io.StringIO())
    try:
        interp.run_file(str(folder / f"{name}.deck"))
    finally:
        interp.close()
        if replace:
            shutil.rmtree(folder)
    with open(Path(output_dir) / "thermo.csv", newline="") as handle:
        # an undefined statistic is an empty cell (deckrun.io.csv_output)
        rows = [{k: float(v) if v != "" else math.nan for k, v in row.items()}
                for row in csv.DictReader(handle)]
    for row in rows:
        row["P_ratio"] = row["P_stress"] / row["P"]
    info = json.loads((Path(output_dir) / "run.json").read_text())
    return interp, rows, info


def jam_deck(name, output_dir):
    """Jam the scene of deck ``name`` rigid (jam.inc) into ``output_dir``
    and store its state as ``regression/{name}_jammed.restart``."""
    from deckrun.interpreter import Interpreter

    text = (HERE / f"{name}.deck").read_text().replace("include    compaction.inc",
                                                       "include    jam.inc")
    deck = Path(output_dir) / f"{name}_jam.deck"
    shutil.copy(HERE / "jam.inc", Path(output_dir) / "jam.inc")
    deck.write_text(text)
    interp = Interpreter(output_dir=output_dir, stdout=io.StringIO())
    try:
        interp.run_file(str(deck))
    finally:
        interp.close()
    shutil.copy(Path(output_dir) / f"{name}_jammed.restart", HERE / f"{name}_jammed.restart")


def at_marks(rows):
    """{mark: {column: value}} of the first thermo row at or past each P/E mark."""
    out = {}
    for mark in MARKS:
        row = next(r for r in rows if r["PE"] >= mark)
        out[str(mark)] = {k: row[k] for k in COMPARED}
    return out


def summary(rows, info):
    """The stored figures of one run: the jammed state it starts from, the
    figures at the marks, and the steps to the last mark."""
    return {"jam": {"phi_jam": info["phi_jam"], "Z_jam": info["Z_jam"], "L0": info["L0"]},
            "marks": at_marks(rows), "steps": rows[-1]["step"] - rows[0]["step"]}


def spread(names=DECKS):
    """{deck: {mark: {column: largest |perturbed - unperturbed|}}} over
    :data:`PERTURBATIONS`, and the runs' summaries."""
    out, runs = {}, {}
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            base = summary(*run_deck(name, tmp)[1:])
        runs[name] = {"": base}
        worst = {m: {k: 0.0 for k in COMPARED} for m in base["marks"]}
        for label, replace in PERTURBATIONS.items():
            with tempfile.TemporaryDirectory() as tmp:
                got = summary(*run_deck(name, tmp, replace)[1:])
            runs[name][label] = got
            for m in worst:
                for k in COMPARED:
                    worst[m][k] = max(worst[m][k], abs(got["marks"][m][k] - base["marks"][m][k]))
        out[name] = worst
        print(name, json.dumps(worst), file=sys.stderr, flush=True)
    return out, runs


if __name__ == "__main__":
    if "--spread" in sys.argv:
        worst, runs = spread([a for a in sys.argv[1:] if not a.startswith("--")] or DECKS)
        print(json.dumps({"spread": worst, "runs": runs}, indent=2))
        sys.exit(0)
    if "--jam" in sys.argv:
        for name in DECKS:
            with tempfile.TemporaryDirectory() as tmp:
                jam_deck(name, tmp)
    out = {}
    for name in DECKS:
        with tempfile.TemporaryDirectory() as tmp:
            _, rows, info = run_deck(name, tmp)
            out[name] = summary(rows, info)
            print(name, out[name], file=sys.stderr)
    (HERE / "reference.json").write_text(json.dumps(out, indent=2) + "\n")
