"""Do two compactions agree? The agreement table a solver change must pass
against the solver before it (docs/speed_accuracy.md): phi, Z, Gamma and
P_stress/P of each run at P/E = 1e-3, 1e-2, 0.05, 0.1, 0.3, and each later
run's difference from the first against the criteria |dphi| <= 0.002,
|dZ| <= 0.25, |dGamma| <= 0.03, P_stress/P within 1 % of 1.

A run is a folder holding the ``thermo.csv`` of ``benchmarks/paper_scene.py
--out`` (its columns step, phi, P, P_stress, PE, Z, gamma), or that file
itself. The values at a mark are interpolated linearly in ln P/E between
the two thermo rows around its first crossing (rows every 10 steps:
``paper_scene.py --thermo 10``); a run that never reaches a mark shows "-".

    python benchmarks/paper_scene.py --n 100 --mu 0 --thermo 10 --out A
    python benchmarks/paper_scene.py --n 100 --mu 0 --thermo 10 --out B \\
        --restart A/jammed.restart --solver "contact_solve blocks"
    python benchmarks/solver_agreement.py A B

Prints one markdown table, a row per mark and run, and the number of
failed criteria; exits with status 1 if any failed.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

#: the P/E marks of the agreement table
MARKS = (1e-3, 1e-2, 0.05, 0.1, 0.3)
#: the largest differences from the first run that still agree
LIMITS = {"phi": 0.002, "Z": 0.25, "gamma": 0.03}
#: the largest |P_stress / P - 1| that agrees
RATIO_LIMIT = 0.01


def read_thermo(run: Path) -> dict[str, np.ndarray]:
    """The thermo columns of a run folder (or a thermo.csv), as float arrays
    (an empty cell, an undefined value, is NaN)."""
    path = run / "thermo.csv" if run.is_dir() else run
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise SystemExit(f"{path}: no thermo rows")
    return {k: np.array([float(r[k]) if r[k] not in ("", None) else np.nan for r in rows])
            for k in rows[0]}


def at_mark(cols: dict[str, np.ndarray], mark: float) -> dict[str, float] | None:
    """phi, Z, Gamma and P_stress/P where P/E first reaches ``mark``
    (linear in ln P/E between the rows around the crossing); None if the
    run never reaches it."""
    pe = cols["PE"]
    hits = np.flatnonzero(pe >= mark)
    if not hits.size:
        return None
    i = int(hits[0])
    if i == 0:
        return {k: float(cols[k][0]) for k in ("phi", "Z", "gamma")} | {
            "ratio": float(cols["P_stress"][0] / cols["P"][0])}
    j = i - 1
    lo, hi = math.log(max(pe[j], 1e-300)), math.log(pe[i])
    w = (math.log(mark) - lo) / (hi - lo) if hi > lo else 1.0
    out = {k: float(cols[k][j] + w * (cols[k][i] - cols[k][j])) for k in ("phi", "Z", "gamma")}
    ratio = cols["P_stress"] / cols["P"]
    out["ratio"] = float(ratio[j] + w * (ratio[i] - ratio[j]))
    return out


def agreement_rows(runs: list[Path]) -> tuple[list[list[str]], int]:
    """The table's rows (mark, run, phi, Z, Gamma, P_stress/P, differences
    from the first run) and the number of failed criteria."""
    tables = [read_thermo(r) for r in runs]
    rows, failed = [], 0
    for mark in MARKS:
        ref = at_mark(tables[0], mark)
        for k, (run, cols) in enumerate(zip(runs, tables)):
            v = at_mark(cols, mark)
            if v is None:
                rows.append([f"{mark:g}", run.name, "-", "-", "-", "-", ""])
                continue
            notes = []
            if abs(v["ratio"] - 1.0) > RATIO_LIMIT:
                notes.append(f"P_stress/P off by {v['ratio'] - 1:+.3f}")
                failed += 1
            if k > 0 and ref is not None:
                for key, limit in LIMITS.items():
                    d = v[key] - ref[key]
                    notes.append(f"d{key} {d:+.4f}" + (" FAIL" if abs(d) > limit else ""))
                    failed += abs(d) > limit
            rows.append([f"{mark:g}", run.name, f"{v['phi']:.4f}", f"{v['Z']:.3f}",
                         f"{v['gamma']:.3f}", f"{v['ratio']:.4f}", ", ".join(notes)])
    return rows, failed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path,
                    help="run folders (or thermo.csv files); the first is the reference")
    args = ap.parse_args(argv)
    rows, failed = agreement_rows(args.runs)
    print("| P/E | run | phi | Z | Gamma | P_stress/P | against the first |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"\n{failed} criteria failed (|dphi| <= {LIMITS['phi']}, |dZ| <= {LIMITS['Z']}, "
          f"|dGamma| <= {LIMITS['gamma']}, |P_stress/P - 1| <= {RATIO_LIMIT})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
