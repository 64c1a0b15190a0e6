"""Quasi-static against dynamic compaction: the agreement table of
docs/speed_accuracy.md ("The quasi-static integrator").

Runs one small scene (N soft particles, T3-ANP 92, jammed rigid, then
compressed to P/E = target) twice per case -- ``solver integrator
quasistatic`` at the paper's I0 = 1e-4, and ``integrator dynamic theta 1``
at 10 h0 and a faster I0 (the reference) -- and prints phi, Z, Gamma and
P_stress/P of both at the P/E marks (phi and Gamma interpolated between
thermo rows, Z and the stress ratio of the first row past the mark), with
the steps and wall time of each run.

    python benchmarks/quasistatic_agreement.py                    # 4 cases, N = 16
    python benchmarks/quasistatic_agreement.py --shape "polygon 5" --mu 0.8 \\
        --ref-inertial 1e-3 --strain-step 3e-5
    python benchmarks/quasistatic_agreement.py --anderson 5    # + QS with Anderson NLGS
    python benchmarks/quasistatic_agreement.py --mu 0 --strain-step 1e-4 \
        --strain-step 4e-4      # several load steps against one reference
    python benchmarks/quasistatic_agreement.py --mu 0 --solver "rotation_margin 2"
    python benchmarks/quasistatic_agreement.py --mu 0 --anderson 5 --solver "contact_solve nlgs"

With several ``--strain-step`` values each case runs its dynamic reference
once and one quasi-static compaction per step; the table has a row per
mark and step.

Every run here uses plain NLGS (the "QS" columns: how the tables of
docs/speed_accuracy.md were made), though the decks' default for the
soft stage is Anderson(5). With ``--anderson M`` each
case also runs the quasi-static compaction with the Anderson-accelerated
NLGS (``solver ... anderson M``) from the same jammed state (the rigid
preparation is plain either way: ``prepare jam ... anderson 0``, though
the preparation's default is Anderson(5)) and the table gains its columns: the
agreement of plain and accelerated NLGS, each against the same dynamic
reference.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DECK = """variable   N      index 16
variable   mu     index 0.4
variable   shape  index "polygon 5"
variable   seed   index 11
variable   I0     index 1.0e-4
variable   integ  index quasistatic
variable   hx     index 0
variable   target index 0.1
variable   ss     index 1e-4
variable   nlgsacc index 0
variable   E      equal 1.0e6
units      si
seed       ${seed}
material   rubber neohookean E ${E} nu 0.495 density 1000
particles  create ${N} shape ${shape} diameter 1.0e-3 spread 0.8 1.2 material rubber
mesh       triangles 92 formulation T3-ANP
friction   particle-particle ${mu} particle-wall 0.0
walls      box
solver     nlgs tol 1e-4 theta 0.5 anderson 0
prepare    jam stress $(1.0e-4*v_E) anderson 0
solver     nlgs tol 1e-4 theta 1.0 integrator ${integ} strain_step ${ss} anderson ${nlgsacc}
if "${hx} > 0" then "timestep $(v_hx*4.55e-6)"
compress   isotropic inertial ${I0}
thermo     1 step time dt phi P P_stress PE Z gamma
run        until PE >= ${target}
"""
MARKS = (1e-3, 1e-2, 5e-2, 1e-1, 3e-1)


def run_case(folder: Path, solver: str = "", **variables) -> tuple[dict, float, int]:
    """Run the scene with ``variables`` (and ``solver`` keywords appended to
    the soft stage's solver line); returns (thermo columns, wall s, soft steps)."""
    deck = folder / "case.deck"
    deck.write_text(DECK.replace("anderson ${nlgsacc}\n", f"anderson ${{nlgsacc}} {solver}\n")
                    if solver else DECK)
    args = [sys.executable, "-m", "deckrun", str(deck), "-o", str(folder)]
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    t0 = time.perf_counter()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    with open(folder / "thermo.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    cols = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0]}   # "" = undefined
    return cols, wall, int(cols["step"][-1] - cols["step"][0])


def at_mark(cols, mark):
    """Values at the first crossing of P/E = mark after the softening transient."""
    pe = cols["PE"]
    hits = np.flatnonzero(pe >= mark)
    hits = hits[hits > 5]
    if not hits.size:
        return None
    i = hits[0]
    j = i - 1
    w = (mark - pe[j]) / (pe[i] - pe[j]) if pe[i] != pe[j] else 1.0
    out = {k: cols[k][j] + w * (cols[k][i] - cols[k][j]) for k in ("phi", "gamma")}
    out["Z"] = cols["Z"][i]
    out["ratio"] = cols["P_stress"][i] / cols["P"][i]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--shape", action="append", help='"polygon 5" or disk (repeatable)')
    ap.add_argument("--mu", type=float, action="append", help="friction (repeatable)")
    ap.add_argument("--target", type=float, default=0.1)
    ap.add_argument("--strain-step", type=float, action="append",
                    help="quasi-static load step (repeatable; default 1e-4)")
    ap.add_argument("--ref-inertial", type=float, default=1e-2)
    ap.add_argument("--anderson", type=int, default=0,
                    help="also run the quasi-static case with Anderson NLGS of this memory")
    ap.add_argument("--solver", default="",
                    help="also run the quasi-static case with these keywords on its solver line")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    # one variant run: Anderson (A), solver keywords (S), or both on one run (AS)
    variant = ("A" if args.anderson else "") + ("S" if args.solver else "") or None
    shapes = args.shape or ["polygon 5", "disk"]
    mus = args.mu or [0.0, 0.8]
    steps = args.strain_step or [1e-4]
    root = Path(args.out or tempfile.mkdtemp(prefix="qs_agreement_"))
    print(f"N = {args.n}, seed {args.seed}; QS: I0 = 1e-4, strain_step "
          f"{', '.join(f'{x:g}' for x in steps)}; reference: dynamic theta 1, 10 h0, "
          f"I0 = {args.ref_inertial:g}; runs in {root}")
    extra = (f" phi QS-{variant} | dphi {variant} | Z QS-{variant} | Gamma QS-{variant} | "
             f"P_stress/P QS-{variant} |" if variant else "")
    print("| case | strain step | P/E | phi QS | phi dyn | dphi | Z QS | Z dyn | Gamma QS | "
          "Gamma dyn | P_stress/P QS |" + extra)
    print("|---|---|---|---|---|---|---|---|---|---|---|" + "---|" * (5 if variant else 0))
    costs = []
    for shape in shapes:
        for mu in mus:
            tag = f"{shape.split()[0]}_mu{mu:g}"
            common = dict(N=args.n, seed=args.seed, shape=shape, mu=mu, target=args.target)
            (root / f"dyn_{tag}").mkdir(parents=True, exist_ok=True)
            dyn, t_dyn, n_dyn = run_case(root / f"dyn_{tag}", integ="dynamic",
                                         I0=args.ref_inertial, hx=10, **common)
            for ss in steps:
                stag = tag if len(steps) == 1 else f"{tag}_ss{ss:g}"
                (root / f"qs_{stag}").mkdir(parents=True, exist_ok=True)
                qs, t_qs, n_qs = run_case(root / f"qs_{stag}", integ="quasistatic", I0=1e-4,
                                          ss=ss, **common)
                acc = None
                if variant:
                    (root / f"qs{variant}_{stag}").mkdir(parents=True, exist_ok=True)
                    acc, t_acc, n_acc = run_case(root / f"qs{variant}_{stag}", solver=args.solver,
                                                 integ="quasistatic", I0=1e-4, ss=ss,
                                                 nlgsacc=args.anderson, **common)
                costs.append((f"{tag}, strain step {ss:g}", n_qs, t_qs, n_dyn, t_dyn)
                             + ((n_acc, t_acc) if acc else ()))
                for mark in MARKS:
                    a, b = at_mark(qs, mark), at_mark(dyn, mark)
                    if a is None or b is None:
                        continue
                    row = (f"| {shape} mu {mu:g} | {ss:g} | {mark:g} | {a['phi']:.4f} | "
                           f"{b['phi']:.4f} | {a['phi'] - b['phi']:+.4f} | {a['Z']:.3f} | "
                           f"{b['Z']:.3f} | {a['gamma']:.3f} | {b['gamma']:.3f} | "
                           f"{a['ratio']:.4f} |")
                    c = at_mark(acc, mark) if acc else None
                    if acc and c is None:
                        row += " - | - | - | - | - |"
                    elif c is not None:
                        row += (f" {c['phi']:.4f} | {c['phi'] - b['phi']:+.4f} | {c['Z']:.3f} | "
                                f"{c['gamma']:.3f} | {c['ratio']:.4f} |")
                    print(row, flush=True)
    print("\ncost (steps from jamming to the target, wall s including the preparation):")
    for tag, n_qs, t_qs, n_dyn, t_dyn, *acc in costs:
        print(f"  {tag}: quasi-static {n_qs} steps {t_qs:.0f} s; dynamic reference "
              f"{n_dyn} steps {t_dyn:.0f} s"
              + (f"; quasi-static with {' and '.join(x for x in ('Anderson' if args.anderson else '', repr(args.solver) if args.solver else '') if x)} "
                 f"{acc[0]} steps {acc[1]:.0f} s" if acc else ""))


if __name__ == "__main__":
    main()
