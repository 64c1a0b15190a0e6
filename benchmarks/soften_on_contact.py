"""What ``solver soften contact`` saves: a compaction from a loose packing,
run with the particles soft from the start and with each particle meshed at
its first contact, and the two results side by side.

Scene: N soft disks (or pentagons), d = 1 mm, spread 0.8-1.2, neo-Hookean
E = 1 MPa, nu = 0.495, mu = 0.4, placed at phi = 0.5 (``--phi-init``) in a box whose walls
move in at a fixed speed (default 0.0375 m/s, the LMGC90 cross-check's),
Moreau-Jean at the default soft step, until P/E >= target. Prints for each
mode the steps and wall time of the gas phase (until every particle is
soft in the ``contact`` run) and of the whole run, and the final phi, Z,
P/E of both.

    python benchmarks/soften_on_contact.py                 # 40 disks, P/E 1e-3
    python benchmarks/soften_on_contact.py --shape "polygon 5" --n 100
    python benchmarks/soften_on_contact.py --phi-init 0.25 --fixed --max-steps 3000
"""

from __future__ import annotations

import argparse
import io
import os
import time
from pathlib import Path
import tempfile

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DECK = """units      si
seed       {seed}
material   gel neohookean E 1.0e6 nu 0.495 density 1000
mesh       triangles 92 formulation T3-ANP
particles  create {n} shape {shape} diameter 1.0e-3 spread 0.8 1.2 material gel phi_init {phi}
walls      box
friction   particle-particle 0.4 particle-wall 0.0
solver     nlgs tol 1e-4 integrator dynamic soften {soften}
compress   isotropic velocity {v}
thermo     100000 step phi PE Z
"""


def run(mode, args, folder, split_at=None):
    from deckrun.interpreter import Interpreter
    from deckrun.solver.bodies import RIGID

    it = Interpreter(output_dir=folder, stdout=io.StringIO())
    it.run_text(DECK.format(seed=args.seed, n=args.n, shape=args.shape, soften=mode, v=args.v,
                            phi=args.phi_init),
                folder=folder)
    scene = it.sim.scene
    scene.run(steps=0)
    gas_steps = gas_time = None
    n = len(scene.particles)
    soft_at = {}                   # quarter of the particles soft -> step
    steps, t0 = 0, time.perf_counter()
    while True:
        scene.run(steps=1)
        steps += 1
        n_soft = int((scene.engine.store.kind != RIGID).sum())
        for q in (1, 2, 3, 4):
            if q not in soft_at and n_soft >= q * n / 4:
                soft_at[q] = steps
        if gas_steps is None and (steps == split_at or split_at is None and n_soft == n):
            gas_steps, gas_time = steps, time.perf_counter() - t0
        # P/E from the wall forces only: the other thermo quantities would
        # cost an analysis snapshot per step in both runs
        if steps >= args.max_steps or (not args.fixed and
                                       scene.output.values(["PE"])["PE"] >= args.target):
            break
    wall = time.perf_counter() - t0
    return dict(steps=steps, wall=wall, gas_steps=gas_steps, gas_time=gas_time,
                soft_at=soft_at, **scene.output.values(["phi", "PE", "Z"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--shape", default="disk", help='disk or "polygon 5"')
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--v", type=float, default=0.0375, help="wall speed, m/s")
    ap.add_argument("--phi-init", type=float, default=0.5, help="packing fraction of the placement")
    ap.add_argument("--target", type=float, default=1e-3, help="stop at P/E >= target")
    ap.add_argument("--max-steps", type=int, default=200000)
    ap.add_argument("--fixed", action="store_true",
                    help="run exactly --max-steps steps (the same stretch of a gas phase "
                         "in both modes) instead of stopping at the target")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="soften_"))
    print(f"N = {args.n} {args.shape}, seed {args.seed}, phi_init {args.phi_init:g}, "
          f"walls at {args.v:g} m/s, "
          f"to P/E = {args.target:g}; runs in {root}")
    (root / "warm").mkdir()
    small = argparse.Namespace(**{**vars(args), "n": 4, "max_steps": 3})
    run("contact", small, root / "warm")          # numba caches and gmsh meshes, not timed
    res = {}
    for mode in ("contact", "start"):
        (root / mode).mkdir()
        # the gas phase ends when the contact run's last particle turns soft
        split = None if mode == "contact" else (res["contact"]["gas_steps"] or -1)
        res[mode] = run(mode, args, root / mode, split_at=split)
    print("| soften | steps | wall s | gas phase: steps / wall s | phi | Z | P/E |")
    print("|---|---|---|---|---|---|---|")
    for mode, r in res.items():
        g = "not over" if r["gas_steps"] is None else f"{r['gas_steps']} / {r['gas_time']:.1f}"
        print(f"| {mode} | {r['steps']} | {r['wall']:.1f} | {g} | {r['phi']:.5f} | "
              f"{r['Z']:.3f} | {r['PE']:.3e} |")
    q = res["contact"]["soft_at"]
    print("contact run: a quarter / half / three quarters / all of the particles soft at steps "
          + " / ".join(str(q.get(k, "-")) for k in (1, 2, 3, 4)))
    c, s = res["contact"], res["start"]
    print(f"contact - start: dphi {c['phi'] - s['phi']:+.2e}, dZ {c['Z'] - s['Z']:+.3f}, "
          f"steps {c['steps'] - s['steps']:+d}; time ratio {c['wall'] / s['wall']:.2f}")


if __name__ == "__main__":
    main()
