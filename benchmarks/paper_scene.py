"""The paper's scene: N soft pentagons (92 T3-ANP elements each), mu = 0.4,
jammed rigid under S = 1e-4 E, then compressed at I0 = 1e-4 towards
P/E = 0.3 (quasi-statically: ``solver integrator auto``), for as long as a
wall-clock budget allows; or a table of such runs over shape, N and mu.

For each case it prints the rigid preparation time, then the soft stage:
steps, wall time, time per step split into detection / FEM / condensation
(K_eff, Cholesky, G_b) / NLGS / output (thermo, dumps), NLGS sweeps per
step, and the state reached (phi, P/E, Z, Gamma). LMGC90 on this kind of
machine: 2.79 s per step on 500 soft disks (1.52 s of it in detection); our
target is a tenth.

    python benchmarks/paper_scene.py                 # N = 500, one hour
    python benchmarks/paper_scene.py --n 100 --budget 300 --inertial 1e-2
    python benchmarks/paper_scene.py --n 2000 --restart OUT/jammed.restart --strain 0.01
    python benchmarks/paper_scene.py --n 100 500 --mu 0 0.4 0.8 --shape pentagon disk \\
        --budget 600 --table table.md --json table.json

It also prints the box strain the soft stage covered and the wall time per
unit of it (the cost per strain at N = 100, 500, 2000 of
docs/speed_accuracy.md: ``--strain`` runs the same strain window at each N).

The deck is decks/in.pentagons (``--shape pentagon``), decks/in.disks
(``--shape disk``) or decks/in.mixture (``--shape mixture``: a quarter of
the disks rigid; it has no ``fidelity`` variable, so ``--fidelity`` does
not change it) itself, run up to its final ``run`` line with -var N, mu,
fidelity (and I0 with ``--inertial``); the benchmark then runs until
P/E >= target (or the box strain ``--strain``) or the budget's deadline.

Several values of ``--n``, ``--mu`` or ``--shape`` run every combination one
after the other in this process (shape, then N, then mu), each in its own
folder OUT/<shape>_N<N>_mu<mu> (one case: OUT itself), ``--budget`` seconds
of soft stage each; then one markdown table, a row per case, is printed
(``--table FILE`` also writes it, ``--json FILE`` its rows). The first
case's preparation time includes the numba compilation of the process.

The table's columns (times in s of wall clock, sums over the soft stage):

* prep steps, prep s: the rigid preparation's steps, and the wall time of
  the deck up to its ``run`` line (meshing, ``prepare jam``, compilation;
  with ``--restart``, the restart's preparation steps and the time to
  read it);
* soft steps, soft s: the soft stage's accepted steps and wall time;
* stop: ``reached``, or ``budget hit at P/E x``;
* Newton med/mean: Newton iterations per step; sweeps med/mean: NLGS sweeps
  per step (``StepStats.sweeps``, summed over the step's Newton iterations;
  with ``contact_solve newton|hybrid`` the NLGS sweeps before a Newton
  solve);
* the split of ``soft s``, from the ``StepStats`` timers of the accepted
  attempts (``deckrun/solver/moreau_jean.py``):

  - detect: contact detection at the step's detection configuration, and
    the re-detections within the step with their contact problems;
  - FEM: internal forces and tangent stiffnesses (the residuals of every
    Newton iteration, the tangents re-assembled for the bodies not yet
    converged, their rotation corrections);
  - cond: ``StepStats.t_condensation``, which holds all of ``condense()``
    -- K_eff = M + (theta h)^2 K built and Cholesky-factorised (or a
    kept factorisation checked), the boundary compliances G_b, the free
    velocities (a Cholesky solve of the residual) -- and, after each
    contact solve in ``contact_solve()``, the back-substitution of the
    contact impulses v = v_free + K_eff^-1 H^T r; after a restart also
    the refactorisation of the kept factorisations;
  - contact: ``StepStats.t_nlgs``, the contact solve alone (NLGS, or the
    semismooth Newton of ``contact_solve newton|hybrid`` and its NLGS
    fallback);
  - output: the soft stage's wall time outside ``Engine.step`` (thermo,
    dumps, computes, progress, the end-of-run output);
  - cut: the engine time of the steps beyond their accepted attempt (the
    attempts a step control cut, and the step control around them);
  - other: the accepted attempts' time the four timers leave out (the
    step's set-up, the rigid bodies' and walls' free velocities, the
    state update); detect + FEM + cond + contact + output + cut + other =
    soft s;
* cuts: step cuts (``StepStats.retries`` summed);
* Nt solves, Nt sets, Nt fallbacks: the semismooth Newton contact solves
  (``newton_solves``, ``newton_set_iterations``, ``newton_fallbacks``
  summed over the steps; 0 with ``contact_solve nlgs``);
* phi, P/E, Z, Gamma: the end state; strain: the box strain the soft stage
  covered; s/strain: soft s per unit of it.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import math
import os
import re
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
# this checkout's deckrun, the one its decks belong to, wherever the script is started from
sys.path.insert(0, str(ROOT))
#: the deck of each ``--shape``
DECKS = {"pentagon": ROOT / "decks" / "in.pentagons", "disk": ROOT / "decks" / "in.disks",
         "mixture": ROOT / "decks" / "in.mixture"}
DECK = DECKS["pentagon"]


@dataclass(frozen=True)
class Options:
    """The settings every case of a table shares (see ``--help``):
    budget (s of soft stage per case), inertial (I0 or None: the deck's),
    target (P/E), strain (box strain or None: stop at the target instead),
    fidelity (the deck's preset), solver / prepare (keywords appended to
    the deck's solver / prepare line), restart (a jammed restart file or
    None; one case only), thermo (steps between thermo rows or None: the
    deck's)."""

    budget: float = 3600.0
    inertial: float | None = None
    target: float = 0.3
    strain: float | None = None
    fidelity: str = "paper"
    solver: str = ""
    prepare: str = ""
    restart: str | None = None
    thermo: int | None = None


#: the table's columns: (row key, header, format of the value)
COLUMNS = (
    ("shape", "shape", "{}"),
    ("N", "N", "{:d}"),
    ("mu", "mu", "{:g}"),
    ("prep_steps", "prep steps", "{:d}"),
    ("prep_s", "prep s", "{:.1f}"),
    ("soft_steps", "soft steps", "{:d}"),
    ("soft_s", "soft s", "{:.1f}"),
    ("stop", "stop", "{}"),
    ("newton_median", "Newton med", "{:g}"),
    ("newton_mean", "Newton mean", "{:.2f}"),
    ("sweeps_median", "sweeps med", "{:g}"),
    ("sweeps_mean", "sweeps mean", "{:.1f}"),
    ("t_detection", "detect s", "{:.2f}"),
    ("t_fem", "FEM s", "{:.2f}"),
    ("t_condensation", "cond s", "{:.2f}"),
    ("t_contact", "contact s", "{:.2f}"),
    ("t_output", "output s", "{:.2f}"),
    ("t_cut", "cut s", "{:.2f}"),
    ("t_other", "other s", "{:.2f}"),
    ("step_cuts", "cuts", "{:d}"),
    ("newton_solves", "Nt solves", "{:d}"),
    ("newton_set_iterations", "Nt sets", "{:d}"),
    ("newton_fallbacks", "Nt fallbacks", "{:d}"),
    ("phi", "phi", "{:.4f}"),
    ("PE", "P/E", "{:.4g}"),
    ("Z", "Z", "{:.3f}"),
    ("gamma", "Gamma", "{:.3f}"),
    ("strain", "strain", "{:.4g}"),
    ("s_per_strain", "s/strain", "{:.4g}"),
)


def deck_text(shape: str, options: Options) -> str:
    """The text of the ``shape`` deck without its ``run`` line, with the
    ``--solver`` / ``--prepare`` keywords appended and, with a restart,
    its particles ... prepare lines replaced by ``read_restart``."""
    text = DECKS[shape].read_text()
    text = re.sub(r"(?m)^run\s.*$", "", text)            # the benchmark drives the run itself
    if options.solver:
        if re.search(r"(?m)^solver\s", text):
            text = re.sub(r"(?m)^(solver\s.*)$", lambda m: f"{m.group(1)} {options.solver}", text)
        else:      # the canonical deck sets its knobs by `fidelity`: add a solver line
            text = re.sub(r"(?m)^(prepare\s)", f"solver     nlgs {options.solver}\n\\1", text,
                          count=1)
    if options.prepare:
        text = re.sub(r"(?m)^(prepare\s.*)$", lambda m: f"{m.group(1)} {options.prepare}", text)
    if options.thermo:
        text = re.sub(r"(?m)^(thermo\s+)\d+", lambda m: f"{m.group(1)}{options.thermo}", text)
    if options.restart:
        # the jammed state of an earlier run; only the compression is redone
        solver = re.search(r"(?m)^solver\s.*$", text)
        text = re.sub(r"(?ms)^particles\s.*?^prepare\s[^\n]*\n",
                      f"read_restart {Path(options.restart).resolve()}\n"
                      + (solver.group(0) + "\n" if solver else ""), text)
    return text


def _median(values, empty=float("nan")):
    values = list(values)
    return statistics.median(values) if values else empty


def _mean(values, empty=float("nan")):
    values = list(values)
    return statistics.fmean(values) if values else empty


def run_case(shape: str, n: int, mu: float, options: Options, out: Path, echo=print) -> dict:
    """Run one case in the folder ``out``: the deck up to its ``run`` line
    (writes out/jammed.restart unless it started from one), then the soft
    stage until the target or the budget. Prints the case's figures
    through ``echo`` and returns its table row (keys of :data:`COLUMNS`,
    plus reached, stop_PE, target, strain_target, budget_s, fidelity,
    inertial, out)."""
    from deckrun.driver.protocol import box_of
    from deckrun.interpreter import Interpreter
    from deckrun.simulation import Condition

    out.mkdir(parents=True, exist_ok=True)
    deck = out / f"{DECKS[shape].name}.bench"
    deck.write_text(deck_text(shape, options))
    variables = {"N": [str(n)], "mu": [str(mu)], "fidelity": [options.fidelity]}
    if options.inertial is not None:
        variables["I0"] = [repr(options.inertial)]
    interp = Interpreter(variables=variables, output_dir=out, stdout=io.StringIO())
    t0 = time.perf_counter()
    interp.run_file(str(deck))
    t_prep = time.perf_counter() - t0
    if not options.restart:
        interp.sim.write_restart(out / "jammed.restart")
    sim = interp.sim
    scene = sim.scene
    engine = scene.engine
    echo(f"N = {n}, mu = {mu}: rigid preparation {scene.jam.steps} steps in "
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
    target = options.target

    def box_side():
        box = box_of(engine, scene.box_walls)
        return float(min(box[1] - box[0], box[3] - box[2]))

    side0 = box_side()
    if options.strain is None:
        until = Condition(f"PE >= {target}", frozenset({"PE"}), lambda v: v["PE"] >= target)
    else:
        until = Condition(f"box strain >= {options.strain}", frozenset({"PE"}),
                          lambda v: 1.0 - box_side() / side0 >= options.strain)
    t_start = time.perf_counter()
    scene.run(condition=until, max_steps=10**9, deadline=t_start + options.budget)
    wall = time.perf_counter() - t_start
    pe = sim.thermo_value("PE")
    strain = 1.0 - box_side() / side0
    reached = pe >= target if options.strain is None else strain >= options.strain
    vals = scene.output.values(["phi", "PE", "Z", "gamma", "P_stress", "P"])
    steps = len(stats)
    parts = {k: [getattr(s, k) for s in stats[5:]] or [0.0]
             for k in ("t_detection", "t_fem", "t_condensation", "t_nlgs", "t_total")}
    med = {k: statistics.median(v) for k, v in parts.items()}
    total = {k: sum(getattr(s, k) for s in stats)
             for k in ("t_detection", "t_fem", "t_condensation", "t_nlgs", "t_total")}
    engine_total = total["t_total"]
    # StepStats.t_total times the accepted attempt only: the attempts a step
    # control cut (retries) are the rest of the engine's wall time
    failed = sum(step_walls) - engine_total
    output = wall - sum(step_walls)
    other = output / max(steps, 1)
    sweeps = _median((s.sweeps for s in stats), 0)
    newton = _median((s.newton_iterations for s in stats), 0)
    retries = sum(s.retries for s in stats)
    graced = sum(s.penetration_graced for s in stats)
    factored = sum(s.bodies_factored for s in stats)
    kept = sum(s.bodies_kept for s in stats)
    echo(f"integrator {engine.integrator.name}: median step {_median(s.h for s in stats):.3g} s, "
         f"{retries} step cuts, {graced} capped solves kept (penetration grace), "
         f"Newton iterations per step (median) {newton}, "
         f"total engine time {engine_total:.1f} s (detection {total['t_detection']:.1f}, "
         f"FEM {total['t_fem']:.1f}, condensation {total['t_condensation']:.1f}, "
         f"NLGS {total['t_nlgs']:.1f}); cut attempts {failed:.1f} s more; "
         f"K_eff factorisations {factored}, kept from an earlier step {kept} "
         f"(accepted attempts)")
    echo(f"soft stage: {steps} steps in {wall:.1f} s ({'reached' if reached else 'budget hit at'} "
         f"P/E = {pe:.4g}); time per step (median, s): detection {med['t_detection']:.4f}, "
         f"FEM {med['t_fem']:.4f}, G_b/condensation {med['t_condensation']:.4f}, "
         f"NLGS {med['t_nlgs']:.4f}, engine total {med['t_total']:.4f}, "
         f"output+analysis (mean) {other:.4f}; NLGS sweeps per step (median) {sweeps}")
    echo(f"box strain of the soft stage {strain:.4g} (side {side0:.5g} -> {box_side():.5g} m): "
         f"{wall / max(strain, 1e-300):.4g} s of wall time per unit strain, "
         f"{steps / max(strain, 1e-300):.4g} steps per unit strain")
    echo(f"state: phi = {vals['phi']:.4f}, P/E = {vals['PE']:.4g}, Z = {vals['Z']:.3f}, "
         f"Gamma = {vals['gamma']:.3f}, P_stress/P = {vals['P_stress'] / vals['P']:.3f}")
    if med["t_total"] > 0:
        echo(f"LMGC90 reference: 2.79 s per step (500 soft disks); ratio "
             f"{2.79 / med['t_total']:.1f}x faster per step (different machine, disks)")
    else:
        echo("LMGC90 reference: no comparison (fewer than 6 soft steps ran)")
    echo(f"output folder: {out}")

    timed = total["t_detection"] + total["t_fem"] + total["t_condensation"] + total["t_nlgs"]
    return {
        "shape": shape, "N": int(n), "mu": float(mu),
        "prep_steps": int(scene.jam.steps), "prep_s": t_prep,
        "soft_steps": steps, "soft_s": wall,
        "stop": "reached" if reached else f"budget hit at P/E {pe:.4g}",
        "newton_median": newton, "newton_mean": _mean(s.newton_iterations for s in stats),
        "sweeps_median": sweeps, "sweeps_mean": _mean(s.sweeps for s in stats),
        "t_detection": total["t_detection"], "t_fem": total["t_fem"],
        "t_condensation": total["t_condensation"], "t_contact": total["t_nlgs"],
        "t_output": output, "t_cut": failed, "t_other": engine_total - timed,
        "step_cuts": retries,
        "newton_solves": sum(s.newton_solves for s in stats),
        "newton_set_iterations": sum(s.newton_set_iterations for s in stats),
        "newton_fallbacks": sum(s.newton_fallbacks for s in stats),
        "phi": float(vals["phi"]), "PE": float(vals["PE"]), "Z": float(vals["Z"]),
        "gamma": float(vals["gamma"]),
        "strain": strain, "s_per_strain": wall / strain if strain > 0 else float("inf"),
        "reached": bool(reached), "stop_PE": float(pe), "target": target,
        "strain_target": options.strain, "budget_s": options.budget,
        "fidelity": options.fidelity, "inertial": options.inertial, "out": str(out),
    }


def case_folder(out: Path, shape: str, n: int, mu: float, several: bool) -> Path:
    """OUT itself for a single case, else OUT/<shape>_N<n>_mu<mu>."""
    return out / f"{shape}_N{n}_mu{mu:g}" if several else out


def run_table(shapes, ns, mus, options: Options = Options(), out=None, echo=print) -> list[dict]:
    """Run every (shape, N, mu) of the lists one after the other (shape,
    then N, then mu), each in its folder under ``out`` (default: a new
    temporary folder), and return their rows (see :func:`run_case`)."""
    cases = list(itertools.product(shapes, ns, mus))
    for shape in shapes:
        if shape not in DECKS:
            raise ValueError(f"shape {shape!r} must be one of {', '.join(DECKS)}")
    if options.restart and len(cases) > 1:
        raise ValueError(f"a jammed restart is one case's state: --restart with {len(cases)} "
                         "cases")
    out = Path(out or tempfile.mkdtemp(prefix="paper_scene_"))
    rows = []
    for i, (shape, n, mu) in enumerate(cases):
        if len(cases) > 1:
            echo(f"== case {i + 1}/{len(cases)}: shape {shape}, N = {n}, mu = {mu:g}")
        rows.append(run_case(shape, n, mu, options,
                             case_folder(out, shape, n, mu, len(cases) > 1), echo=echo))
    return rows


def format_cell(value, fmt: str) -> str:
    """One table cell: ``fmt`` of the value, ``-`` for a missing one (NaN:
    no soft step ran)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)


def markdown_table(rows) -> str:
    """The rows as a markdown table, one line per case, columns of
    :data:`COLUMNS` (the module docstring says what each holds)."""
    lines = ["| " + " | ".join(head for _, head, _ in COLUMNS) + " |",
             "|" + "|".join("---" if key in ("shape", "stop") else "---:"
                            for key, _, _ in COLUMNS) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(format_cell(row[key], fmt) for key, _, fmt in COLUMNS)
                     + " |")
    return "\n".join(lines) + "\n"


def json_rows(rows) -> str:
    """The rows as a JSON list (NaN and infinity, which JSON lacks, as null)."""
    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v
    return json.dumps([{k: clean(v) for k, v in row.items()} for row in rows], indent=1) + "\n"


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[500],
                    help="particles, one or several (paper: 500)")
    ap.add_argument("--mu", type=float, nargs="+", default=[0.4],
                    help="particle-particle friction, one or several (default 0.4)")
    ap.add_argument("--shape", nargs="+", choices=sorted(DECKS), default=["pentagon"],
                    help="pentagon (decks/in.pentagons), disk (decks/in.disks) and/or "
                         "mixture (decks/in.mixture)")
    ap.add_argument("--budget", type=float, default=3600.0,
                    help="wall-clock seconds for the soft stage of each case")
    ap.add_argument("--inertial", type=float, default=None,
                    help="override the deck's I0 (1e-4) to see a whole compaction sooner")
    ap.add_argument("--target", type=float, default=0.3, help="stop at P/E >= target")
    ap.add_argument("--strain", type=float, default=None,
                    help="stop instead once the box side has shrunk by this strain since the "
                         "soft stage began (a window of equal strain for the cost per strain "
                         "at several N)")
    ap.add_argument("--out", default=None,
                    help="output folder (default: a temporary one); several cases each get "
                         "OUT/<shape>_N<N>_mu<mu>")
    ap.add_argument("--restart", default=None,
                    help="start from this jammed state (written as OUT/jammed.restart by a "
                         "previous run); one case only")
    ap.add_argument("--fidelity", default="paper", help="the deck's fidelity preset")
    ap.add_argument("--solver", default="",
                    help="keywords appended to the deck's solver line, e.g. 'check_every 1' "
                         "(an A/B of one setting on one code version)")
    ap.add_argument("--prepare", default="",
                    help="keywords appended to the deck's prepare line, e.g. 'anderson 5' (the "
                         "rigid preparation's NLGS acceleration; --solver's is the soft stage's)")
    ap.add_argument("--thermo", type=int, default=None,
                    help="steps between thermo rows (default: the deck's 100; 10 for "
                         "benchmarks/solver_agreement.py at N = 100)")
    ap.add_argument("--table", default=None, help="also write the markdown table to this file")
    ap.add_argument("--json", default=None, help="write the table's rows as JSON to this file")
    return ap


def main(argv=None) -> list[dict]:
    ap = parser()
    args = ap.parse_args(argv)
    n_cases = len(args.shape) * len(args.n) * len(args.mu)
    if args.restart and n_cases > 1:
        ap.error(f"--restart starts one case from its jammed state; {n_cases} cases given "
                 "(one --n, --mu and --shape with --restart)")
    options = Options(budget=args.budget, inertial=args.inertial, target=args.target,
                      strain=args.strain, fidelity=args.fidelity, solver=args.solver,
                      prepare=args.prepare, restart=args.restart, thermo=args.thermo)
    rows = run_table(args.shape, args.n, args.mu, options, out=args.out)
    table = markdown_table(rows)
    print()
    print(table, end="")
    if args.table:
        Path(args.table).write_text(table)
    if args.json:
        Path(args.json).write_text(json_rows(rows))
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
