"""The rigid preparation (``prepare jam``) of decks/in.pentagons: steps, wall
time, NLGS sweeps per step and the jammed state (phi_0, Z_0) for several
rigid steps (fractions of the confinement time <d> sqrt(rho/S)) and NLGS
over-relaxations, all in one run so the ratios compare on a noisy machine.

    python benchmarks/rigid_prep.py --n 100 --step 0.02 0.05 0.1 --relax 1.0
    python benchmarks/rigid_prep.py --n 500 --step 0.02 --anderson 0 5
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DECK = Path(__file__).resolve().parents[1] / "decks" / "in.pentagons"


def prep_deck(step, relax, tol, seed, anderson=0, deck=DECK):
    """decks/in.pentagons up to its ``prepare`` line, with the rigid step,
    the NLGS relaxation, Anderson memory and tolerance and the seed given."""
    text = Path(deck).read_text()
    text = re.sub(r"(?m)^seed\s.*$", f"seed       {seed}", text)
    head = text[:text.index("\nprepare")]
    # the canonical deck has no solver line (its knobs come from `fidelity`)
    head = re.sub(r"(?m)^solver\s.*$\n?", "", head)
    head += f"\nsolver     nlgs tol {tol} theta 0.5 relax {relax}"
    prepare = re.search(r"(?m)^prepare\s.*$", text).group(0)
    # the preparation's own NLGS acceleration (the solver line's is the soft stage's)
    return head + "\n" + prepare + f" step {step} anderson {anderson}\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--step", type=float, nargs="+", default=[0.02, 0.05, 0.1])
    ap.add_argument("--relax", type=float, nargs="+", default=[1.0])
    ap.add_argument("--anderson", type=int, nargs="+", default=[0],
                    help="NLGS Anderson memories to compare (0: plain NLGS)")
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, nargs="+", default=[2026])
    ap.add_argument("--deck", default=str(DECK),
                    help="the deck whose preparation is run (default decks/in.pentagons)")
    args = ap.parse_args()

    from deckrun.interpreter import Interpreter

    print(f"N = {args.n}, mu = {args.mu}, NLGS tol {args.tol}")
    print(f"{'seed':>5} {'step':>6} {'relax':>5} {'AA':>3} {'steps':>6} {'wall s':>7} {'sweeps/step':>11} "
          f"{'max sweeps':>10} {'phi_0':>7} {'Z_0':>5}")
    cases = [(seed, relax, step, m) for seed in args.seed for relax in args.relax
             for step in args.step for m in args.anderson]
    for seed, relax, step, m in cases:
        out = Path(tempfile.mkdtemp(prefix="rigid_prep_"))
        deck = out / "prep.deck"
        deck.write_text(prep_deck(step, relax, args.tol, seed, m, args.deck))
        interp = Interpreter(variables={"N": [str(args.n)], "mu": [str(args.mu)]},
                             output_dir=out, stdout=io.StringIO())
        sweeps = []
        t0 = time.perf_counter()
        with counting_sweeps(sweeps):
            interp.run_file(str(deck))
        wall = time.perf_counter() - t0
        scene = interp.sim.scene
        print(f"{seed:5d} {step:6.3f} {relax:5.2f} {m:3d} {scene.jam.steps:6d} {wall:7.1f} "
              f"{sum(sweeps) / max(len(sweeps), 1):11.0f} {max(sweeps, default=0):10d} "
              f"{scene.jam.phi0:7.4f} {scene.jam_Z:5.2f}", flush=True)


@contextlib.contextmanager
def counting_sweeps(sweeps):
    """Append every engine step's NLGS sweeps to ``sweeps`` while inside."""
    from deckrun.solver.engine import Engine

    original = Engine.step

    def counted(self, h):
        st = original(self, h)
        sweeps.append(st.sweeps)
        return st

    Engine.step = counted
    try:
        yield
    finally:
        Engine.step = original


if __name__ == "__main__":
    main()
