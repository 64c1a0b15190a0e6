"""What the NLGS penetration test buys and costs on a compressed packing.

The P/E-1 deck of four soft disks (``tests/decks/verification/
four_disks_to_pe1.deck``: 92 T3-ANP triangles, nu 0.495, mu 0.4,
quasi-static at 1e-3 of box strain per step) is run with several NLGS
stops: the norm alone at tol 1e-4 (what deckrun did before
``penetration_tol``), a tight reference (tol 1e-6, norm alone), and tol
1e-4 with ``penetration_tol`` 1e-3 (the default) and 1e-4 (mean
diameters). Printed per variant: phi at the first thermo row past each
P/E mark, the largest phi of the run (above 1 only when contacts overlap:
phi counts an overlap twice), the deepest penetration the steps left,
the NLGS sweeps summed over the run, steps and wall time, and how the run
ended (the tight reference may stop on a sweep cap).

    OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/nlgs_penetration.py
"""

from __future__ import annotations

import argparse
import csv
import io
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from deckrun.errors import NumericalFailure
from deckrun.interpreter import Interpreter

DECK = Path(__file__).resolve().parents[1] / "tests/decks/verification/four_disks_to_pe1.deck"
MARKS = (0.05, 0.1, 0.3, 0.5, 1.0)
#: label -> the deck's solver line's replacement
VARIANTS = {
    "tol 1e-4, no penetration test": "solver nlgs tol 1e-4 penetration_tol 0",
    "tol 1e-6, no penetration test": "solver nlgs tol 1e-6 penetration_tol 0",
    "tol 1e-4, penetration_tol 1e-3 (default)": "solver nlgs tol 1e-4 penetration_tol 1e-3",
    "tol 1e-4, penetration_tol 1e-4": "solver nlgs tol 1e-4 penetration_tol 1e-4",
}


def run_variant(solver_line, folder):
    """Run the deck with ``solver_line`` in ``folder``; (rows, status, seconds)."""
    text = DECK.read_text()
    text = re.sub(r"^solver .*$", solver_line + " integrator quasistatic strain_step 1e-3",
                  text, flags=re.M)
    text = re.sub(r"^thermo +\d+", "thermo 1", text, flags=re.M)
    deck = folder / "in.deck"
    deck.write_text(text)
    interp = Interpreter(output_dir=folder, stdout=io.StringIO())
    t0 = time.perf_counter()
    try:
        status = interp.run_file(str(deck))
    except NumericalFailure as err:          # the tight reference stops on a sweep cap
        status = f"NumericalFailure: {str(err)[:60]}..."
    finally:
        interp.close()
    seconds = time.perf_counter() - t0
    rows = list(csv.DictReader((folder / "thermo.csv").read_text().splitlines()))
    return rows, status, seconds


def summary(rows):
    """phi at the marks, max phi, deepest penetration (mean diameters), sweeps."""
    pe = np.array([float(r["PE"]) for r in rows])
    phi = np.array([float(r["phi"]) for r in rows])
    marks = [float(phi[np.argmax(pe >= m)]) if np.any(pe >= m) else float("nan") for m in MARKS]
    pen = [float(r["penetration"]) for r in rows if r["penetration"] not in ("", "nan")]
    sweeps = sum(int(r["nlgs_sweeps"]) for r in rows)
    return marks, float(phi.max()), max(pen) if pen else float("nan"), sweeps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="labels (substrings) of the variants to run")
    args = ap.parse_args()
    head = ("| NLGS stop | " + " | ".join(f"phi at P/E {m:g}" for m in MARKS)
            + " | max phi | deepest penetration / d | sweeps | steps | wall | end |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, line) in enumerate(VARIANTS.items()):
            if args.only and not any(o in label for o in args.only):
                continue
            folder = Path(tmp) / f"v{i}"
            folder.mkdir()
            rows, status, seconds = run_variant(line, folder)
            marks, phi_max, pen, sweeps = summary(rows)
            end = "P/E >= 1" if float(rows[-1]["PE"]) >= 1.0 else f"stopped ({status})"
            print(f"| {label} | " + " | ".join(f"{m:.4f}" for m in marks)
                  + f" | {phi_max:.4f} | {pen:.2e} | {sweeps:,} | {int(rows[-1]['step'])} | "
                    f"{seconds:.1f} s | {end} |", flush=True)


if __name__ == "__main__":
    main()
