"""The rigid preparation (``prepare jam``) of decks/in.pentagons: steps, wall
time, NLGS sweeps per step and the jammed state (phi_0, Z_0) for several
rigid steps (fractions of the confinement time <d> sqrt(rho/S)) and NLGS
over-relaxations, all in one run so the ratios compare on a noisy machine.

    python benchmarks/rigid_prep.py --n 100 --step 0.02 0.05 0.1 --relax 1.0
"""

from __future__ import annotations

import argparse
import io
import os
import re
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DECK = Path(__file__).resolve().parents[1] / "decks" / "in.pentagons"


def prep_deck(step, relax, tol):
    """decks/in.pentagons up to its ``prepare`` line, with the rigid step and
    the NLGS relaxation and tolerance given."""
    text = DECK.read_text()
    head = text[:text.index("\nprepare")]
    head = re.sub(r"(?m)^solver\s.*$", f"solver     nlgs tol {tol} theta 0.5 relax {relax}", head)
    prepare = re.search(r"(?m)^prepare\s.*$", text).group(0)
    return head + "\n" + prepare + f" step {step}\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--step", type=float, nargs="+", default=[0.02, 0.05, 0.1])
    ap.add_argument("--relax", type=float, nargs="+", default=[1.0])
    ap.add_argument("--tol", type=float, default=1e-4)
    args = ap.parse_args()

    from deckrun.interpreter import Interpreter

    print(f"N = {args.n}, mu = {args.mu}, NLGS tol {args.tol}")
    print(f"{'step':>6} {'relax':>5} {'steps':>6} {'wall s':>7} {'sweeps/step':>11} "
          f"{'max sweeps':>10} {'phi_0':>7} {'Z_0':>5}")
    for relax in args.relax:
        for step in args.step:
            out = Path(tempfile.mkdtemp(prefix="rigid_prep_"))
            deck = out / "prep.deck"
            deck.write_text(prep_deck(step, relax, args.tol))
            sweeps = []
            interp = Interpreter(variables={"N": [str(args.n)], "mu": [str(args.mu)]},
                                 output_dir=out, stdout=io.StringIO())
            engine_step = None
            t0 = time.perf_counter()
            # count sweeps through the engine's stats after every step
            from deckrun.solver.engine import Engine
            if engine_step is None:
                engine_step = Engine.step

                def counted(self, h, _orig=engine_step):
                    st = _orig(self, h)
                    sweeps.append(st.sweeps)
                    return st
                Engine.step = counted
            try:
                interp.run_file(str(deck))
            finally:
                Engine.step = engine_step
            wall = time.perf_counter() - t0
            scene = interp.sim.scene
            print(f"{step:6.3f} {relax:5.2f} {scene.jam.steps:6d} {wall:7.1f} "
                  f"{sum(sweeps) / max(len(sweeps), 1):11.0f} {max(sweeps, default=0):10d} "
                  f"{scene.jam.phi0:7.4f} {scene.jam_Z:5.2f}", flush=True)


if __name__ == "__main__":
    main()
