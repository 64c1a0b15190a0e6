"""Run the regression decks and collect what the tests compare.

``python tests/decks/regression_runs.py`` rewrites
``tests/decks/regression/reference.json`` from the current code: do that
only when a change of results is intended, and say why in the commit.
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent / "regression"
DECKS = sorted(p.stem for p in HERE.glob("*.deck"))
#: final-row thermo columns stored and compared
COMPARED = ("step", "phi", "phi_initial", "P", "P_stress", "PE", "Z", "gamma", "R", "eps", "eps_l")


def run_deck(name, output_dir):
    """Run regression deck ``name`` into ``output_dir``; returns
    (interpreter, thermo rows as dicts of floats, run.json dict)."""
    from deckrun.interpreter import Interpreter

    interp = Interpreter(output_dir=output_dir, stdout=io.StringIO())
    try:
        interp.run_file(str(HERE / f"{name}.deck"))
    finally:
        interp.close()
    with open(Path(output_dir) / "thermo.csv", newline="") as handle:
        # an undefined statistic is an empty cell (deckrun.io.csv_output)
        rows = [{k: float(v) if v != "" else math.nan for k, v in row.items()}
                for row in csv.DictReader(handle)]
    info = json.loads((Path(output_dir) / "run.json").read_text())
    return interp, rows, info


def summary(rows, info):
    """The stored figures of one run: the jammed state and the final thermo row."""
    final = rows[-1]
    return {"jam": {"phi_jam": info["phi_jam"], "Z_jam": info["Z_jam"], "L0": info["L0"]},
            "final": {k: final[k] for k in COMPARED}}


if __name__ == "__main__":
    import tempfile

    out = {}
    for name in DECKS:
        with tempfile.TemporaryDirectory() as tmp:
            _, rows, info = run_deck(name, tmp)
            out[name] = summary(rows, info)
            print(name, out[name], file=sys.stderr)
    (HERE / "reference.json").write_text(json.dumps(out, indent=2) + "\n")
