"""Frictionless contact problems of a live compaction, solved by point NLGS
(Anderson, the default) and by body-pair blocks (``contact_solve blocks``),
against the exact answer.

Runs ``decks/in.pentagons`` (N pentagons, mu = 0) from ``particles create``
through the rigid jam and the quasi-static compaction to P/E = ``--pe``,
then keeps the contact problems of the next ``--steps`` steps (every Newton
iteration's). Each is solved from its warm start by both sweeps at
tol 1e-4 and 1e-6 and by the semismooth Newton of
:mod:`deckrun.solver.active_set` (exact to round-off); printed per problem:
sweeps, wall ms, and the relative l2 error of the normal impulses against
the exact ones; then the medians.

    python benchmarks/frictionless_contact_solve.py --n 100 --pe 0.03 --steps 3
"""

from __future__ import annotations

import argparse
import copy
import io
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

DECK = Path(__file__).resolve().parents[1] / "decks" / "in.pentagons"


def capture(n: int, pe: float, steps: int, out: Path):
    """The frictionless contact problems (ContactProblem, warm start) of
    ``steps`` quasi-static steps after P/E first reaches ``pe``."""
    import deckrun.solver.contact_solve as CS
    from deckrun.interpreter import Interpreter

    kept, live = [], {"on": False}
    solve = CS.solve_nlgs

    def recording(prob, r0=None, **kw):
        if live["on"]:
            kept.append((copy.deepcopy(prob), None if r0 is None else np.array(r0)))
        return solve(prob, r0, **kw)

    CS.solve_nlgs = recording
    try:
        text = DECK.read_text().replace("run        until PE >= ${PE_final}",
                                        f"run        until PE >= {pe}")
        (out / "deck").write_text(text)
        interp = Interpreter(output_dir=out, stdout=io.StringIO(),
                             variables={"N": [str(n)], "mu": ["0.0"]})
        interp.run_file(str(out / "deck"))
        live["on"] = True
        interp.sim.run(steps)
    finally:
        CS.solve_nlgs = solve
    return kept


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--pe", type=float, default=0.03)
    ap.add_argument("--steps", type=int, default=3)
    args = ap.parse_args()
    from deckrun.solver.active_set import solve_active_set
    from deckrun.solver.nlgs import solve_nlgs

    out = Path(tempfile.mkdtemp(prefix="frictionless_solve_"))
    problems = capture(args.n, args.pe, args.steps, out)
    print(f"N = {args.n} pentagons, mu = 0, {len(problems)} contact problems of {args.steps} "
          f"steps from P/E {args.pe:g}")
    print("| problem | contacts | method | tol | sweeps | ms | error vs exact |")
    print("|---|---|---|---|---|---|---|")
    rows = {}
    for k, (prob, r0) in enumerate(problems):
        exact = solve_active_set(prob, None if r0 is None else r0.copy(), max_iterations=80)
        if not exact.converged:
            continue
        ref = exact.r[:, 0]
        for blocks in (False, True):
            for tol in (1e-4, 1e-6):
                solve_nlgs(prob, None if r0 is None else r0.copy(), tol=tol, max_sweeps=10,
                           check_every=10, anderson=5, blocks=blocks)      # compiled
                t0 = time.perf_counter()
                res = solve_nlgs(prob, None if r0 is None else r0.copy(), tol=tol,
                                 max_sweeps=20000, check_every=10, anderson=5, blocks=blocks)
                ms = 1e3 * (time.perf_counter() - t0)
                err = float(np.linalg.norm(res.r[:, 0] - ref) / np.linalg.norm(ref))
                name = "blocks" if blocks else "nlgs"
                rows.setdefault((name, tol), []).append((res.sweeps, ms, err))
                print(f"| {k} | {prob.nc} | {name} | {tol:g} | {res.sweeps} | {ms:.1f} | "
                      f"{err:.1e} |", flush=True)
    print("\nmedians: | method | tol | sweeps | ms | error vs exact |")
    for (name, tol), vals in rows.items():
        s, t, e = zip(*vals)
        print(f"| {name} | {tol:g} | {statistics.median(s):.0f} | {statistics.median(t):.1f} | "
              f"{statistics.median(e):.1e} |")


if __name__ == "__main__":
    main()
