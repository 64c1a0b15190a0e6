"""The paper's scene: N soft pentagons (92 T3-ANP elements each), mu = 0.4,
jammed rigid under S = 1e-4 E, then compressed at I0 = 1e-4 towards
P/E = 0.3 (quasi-statically: ``solver integrator auto``), for as long as a
wall-clock budget allows.

Prints the rigid preparation time, then the soft stage: steps, wall time,
time per step split into detection / FEM / condensation (K_eff, Cholesky,
G_b) / NLGS / output (thermo, dumps), NLGS sweeps per step, and the state
reached (phi, P/E, Z, Gamma). LMGC90 on this kind of machine: 2.79 s per
step on 500 soft disks (1.52 s of it in detection); our target is a tenth.

    python benchmarks/paper_scene.py                 # N = 500, one hour
    python benchmarks/paper_scene.py --n 100 --budget 300 --inertial 1e-2
    python benchmarks/paper_scene.py --n 2000 --restart OUT/jammed.restart --strain 0.01

It also prints the box strain the soft stage covered and the wall time per
unit of it (the cost per strain at N = 100, 500, 2000 of
docs/speed_accuracy.md: ``--strain`` runs the same strain window at each N).

The deck is decks/in.pentagons itself, run up to its final ``run`` line;
the benchmark then runs until P/E >= target or the budget's deadline.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DECK = Path(__file__).resolve().parents[1] / "decks" / "in.pentagons"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500, help="particles (paper: 500)")
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--budget", type=float, default=3600.0, help="wall-clock seconds for the soft stage")
    ap.add_argument("--inertial", type=float, default=None,
                    help="override the deck's I0 (1e-4) to see a whole compaction sooner")
    ap.add_argument("--target", type=float, default=0.3, help="stop at P/E >= target")
    ap.add_argument("--strain", type=float, default=None,
                    help="stop instead once the box side has shrunk by this strain since the "
                         "soft stage began (a window of equal strain for the cost per strain "
                         "at several N)")
    ap.add_argument("--out", default=None, help="output folder (default: a temporary one)")
    ap.add_argument("--restart", default=None,
                    help="start from this jammed state (written as OUT/jammed.restart by a previous run)")
    ap.add_argument("--fidelity", default="paper", help="the deck's fidelity preset")
    ap.add_argument("--solver", default="",
                    help="keywords appended to the deck's solver line, e.g. 'check_every 1' "
                         "(an A/B of one setting on one code version)")
    ap.add_argument("--prepare", default="",
                    help="keywords appended to the deck's prepare line, e.g. 'anderson 5' (the "
                         "rigid preparation's NLGS acceleration; --solver's is the soft stage's)")
    args = ap.parse_args()

    from deckrun.interpreter import Interpreter
    from deckrun.driver.protocol import box_of
    from deckrun.simulation import Condition

    text = DECK.read_text()
    text = re.sub(r"(?m)^run\s.*$", "", text)            # the benchmark drives the run itself
    if args.solver:
        if re.search(r"(?m)^solver\s", text):
            text = re.sub(r"(?m)^(solver\s.*)$", lambda m: f"{m.group(1)} {args.solver}", text)
        else:      # the canonical deck sets its knobs by `fidelity`: add a solver line
            text = re.sub(r"(?m)^(prepare\s)", f"solver     nlgs {args.solver}\n\\1", text, count=1)
    if args.prepare:
        text = re.sub(r"(?m)^(prepare\s.*)$", lambda m: f"{m.group(1)} {args.prepare}", text)
    out = Path(args.out or tempfile.mkdtemp(prefix="paper_scene_"))
    out.mkdir(parents=True, exist_ok=True)
    deck = out / "in.pentagons.bench"
    deck.write_text(text)
    if args.restart:
        # the jammed state of an earlier run; only the compression is redone
        solver = re.search(r"(?m)^solver\s.*$", text)
        text = re.sub(r"(?ms)^particles\s.*?^prepare\s[^\n]*\n",
                      f"read_restart {Path(args.restart).resolve()}\n"
                      + (solver.group(0) + "\n" if solver else ""), text)
        deck.write_text(text)
    variables = {"N": [str(args.n)], "mu": [str(args.mu)], "fidelity": [args.fidelity]}
    if args.inertial is not None:
        variables["I0"] = [repr(args.inertial)]
    interp = Interpreter(variables=variables,
                         output_dir=out, stdout=io.StringIO())
    t0 = time.perf_counter()
    interp.run_file(str(deck))
    t_prep = time.perf_counter() - t0
    if not args.restart:
        interp.sim.write_restart(out / "jammed.restart")
    sim = interp.sim
    scene = sim.scene
    engine = scene.engine
    print(f"N = {args.n}, mu = {args.mu}: rigid preparation {scene.jam.steps} steps in "
          f"{t_prep:.1f} s (incl. meshing and numba compilation), phi_0 = {scene.jam.phi0:.4f}, "
          f"Z_0 = {scene.jam_Z:.2f}, wall speed {scene.compression_speed:.3g} m/s, "
          f"h = {sim.timestep or scene.default_timestep(soft=True):.3g} s")

    # collect every step's statistics and the output time
    stats = []
    step = engine.step

    step_walls = []

    def recording_step(h=None):
        t = time.perf_counter()
        s = step(h)
        step_walls.append(time.perf_counter() - t)
        stats.append(s)
        return s

    engine.step = recording_step
    target = args.target

    def box_side():
        box = box_of(engine, scene.box_walls)
        return float(min(box[1] - box[0], box[3] - box[2]))

    side0 = box_side()
    if args.strain is None:
        until = Condition(f"PE >= {target}", frozenset({"PE"}), lambda v: v["PE"] >= target)
    else:
        until = Condition(f"box strain >= {args.strain}", frozenset({"PE"}),
                          lambda v: 1.0 - box_side() / side0 >= args.strain)
    t_start = time.perf_counter()
    scene.run(condition=until, max_steps=10**9, deadline=t_start + args.budget)
    wall = time.perf_counter() - t_start
    pe = sim.thermo_value("PE")
    strain = 1.0 - box_side() / side0
    reached = pe >= args.target if args.strain is None else strain >= args.strain
    vals = scene.output.values(["phi", "PE", "Z", "gamma", "P_stress", "P"])
    steps = len(stats)
    parts = {k: [getattr(s, k) for s in stats[5:]] or [0.0]
             for k in ("t_detection", "t_fem", "t_condensation", "t_nlgs", "t_total")}
    med = {k: statistics.median(v) for k, v in parts.items()}
    engine_total = sum(s.t_total for s in stats)
    # StepStats.t_total times the accepted attempt only: the attempts a step
    # control cut (retries) are the rest of the engine's wall time
    failed = sum(step_walls) - engine_total
    other = (wall - sum(step_walls)) / max(steps, 1)
    sweeps = statistics.median(s.sweeps for s in stats) if stats else 0
    newton = statistics.median(s.newton_iterations for s in stats) if stats else 0
    retries = sum(s.retries for s in stats)
    graced = sum(s.penetration_graced for s in stats)
    factored = sum(s.bodies_factored for s in stats)
    kept = sum(s.bodies_kept for s in stats)
    print(f"integrator {engine.integrator.name}: median step {statistics.median(s.h for s in stats):.3g} s, "
          f"{retries} step cuts, {graced} capped solves kept (penetration grace), "
          f"Newton iterations per step (median) {newton}, "
          f"total engine time {engine_total:.1f} s (detection {sum(s.t_detection for s in stats):.1f}, "
          f"FEM {sum(s.t_fem for s in stats):.1f}, condensation {sum(s.t_condensation for s in stats):.1f}, "
          f"NLGS {sum(s.t_nlgs for s in stats):.1f}); cut attempts {failed:.1f} s more; "
          f"K_eff factorisations {factored}, kept from an earlier step {kept} "
          f"(accepted attempts)")
    print(f"soft stage: {steps} steps in {wall:.1f} s ({'reached' if reached else 'budget hit at'} "
          f"P/E = {pe:.4g}); time per step (median, s): detection {med['t_detection']:.4f}, "
          f"FEM {med['t_fem']:.4f}, G_b/condensation {med['t_condensation']:.4f}, "
          f"NLGS {med['t_nlgs']:.4f}, engine total {med['t_total']:.4f}, "
          f"output+analysis (mean) {other:.4f}; NLGS sweeps per step (median) {sweeps}")
    print(f"box strain of the soft stage {strain:.4g} (side {side0:.5g} -> {box_side():.5g} m): "
          f"{wall / max(strain, 1e-300):.4g} s of wall time per unit strain, "
          f"{steps / max(strain, 1e-300):.4g} steps per unit strain")
    print(f"state: phi = {vals['phi']:.4f}, P/E = {vals['PE']:.4g}, Z = {vals['Z']:.3f}, "
          f"Gamma = {vals['gamma']:.3f}, P_stress/P = {vals['P_stress'] / vals['P']:.3f}")
    if med["t_total"] > 0:
        print(f"LMGC90 reference: 2.79 s per step (500 soft disks); ratio "
              f"{2.79 / med['t_total']:.1f}x faster per step (different machine, disks)")
    else:
        print("LMGC90 reference: no comparison (fewer than 6 soft steps ran)")
    print(f"output folder: {out}")


if __name__ == "__main__":
    main()
