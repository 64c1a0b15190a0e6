"""The speed/accuracy front: every fidelity knob, measured on the paper's
quasi-static protocol, with and without friction, pentagons and disks.

Scene (one per shape x mu): N soft particles (default 16, seed 11 for
pentagons and 12 for disks: 16 frictionless disks of seed 11 as the 44-gons
of the T6 mesh never met the jamming criterion, the walls creeping at
I ~ 2e-4 for 5000 steps),
d = 1 mm, spread 0.8-1.2, neo-Hookean E = 1 MPa, nu = 0.495,
rho = 1000 kg/m^3, friction mu between particles and none at the walls,
jammed rigid under S = 1e-4 E (``prepare jam``: the same for every variant
with the same particle outline -- every pentagon variant; a disk jams as
the polygon of its mesh's boundary, 14 to 44 sides here, so disk variants
that change the mesh start from another packing), then compressed by the
four walls. Each
variant changes knobs of that deck (element, triangles per particle, a
graded mesh, the integrator and its step, the NLGS tolerance, or a
``fidelity`` preset) and runs to the same box strain from its jammed state,
e_box = ln(phi_initial / phi_initial at jamming) (the box area relative to
the jammed one; phi_initial uses the particles' undeformed areas, so it
measures the box, not the particles). The strains compared are those at
which the reference run passes P/E = ``--pe`` / 2 and ``--pe`` (default
0.01, the end of every run).

The reference is T6-ANP (92 triangles, P2 with a continuous P1
dilatation), quasi-static at a third of the default strain step, NLGS tol
1e-5 (``--ref`` names another variant: ``--ref "preset accurate"``, T6-ANP
at the default step and tol, costs a third of it where the compaction is
long). ``--compare pe`` compares where each run itself passes each P/E
mark instead (phi, Z, Gamma at equal P/E, the paper's P/E-phi curve, and
the relative box strain it took; every run, the reference too, runs to
the last mark, all at once). Errors at equal strain:
d phi and d Z absolute, d(P/E) relative, at both strains (linear
interpolation in e_box between the thermo rows of each step). Cost: the
CPU time of the compression run (``run``, after the preparation; one
thread, so CPU time is the single-core time without the waits of a shared
machine, whose wall times of two identical runs differed by 1.4x) per unit
of box strain, and the steps.

Every variant runs in its own process, two at a time (``--jobs``), so the
costs are per core on a shared machine: compare ratios measured in one
invocation.

    python benchmarks/fidelity_front.py                       # 4 scenes, N = 16
    python benchmarks/fidelity_front.py --scenes pentagon:0 --only 'T3-ANP 92'
    python benchmarks/fidelity_front.py --report /tmp/front/results.json   # table + PNG only

Writes ``results.json`` in the work folder, the markdown table to stdout,
and ``docs/img/front_n{N}.png`` (``--png``).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SHAPES = {"pentagon": "polygon 5", "disk": "disk"}

DECK = """units      si
seed       {seed}
variable   E equal 1.0e6
material   rubber neohookean E ${{E}} nu 0.495 density 1000
particles  create {n} shape {shape} diameter 1.0e-3 spread 0.8 1.2 material rubber
{mesh}
friction   particle-particle {mu} particle-wall 0.0
walls      box
{fidelity}
solver     nlgs tol 1e-4 theta 0.5
# plain NLGS jams as when docs/speed_accuracy.md's tables were made
prepare    jam stress $(1.0e-4*v_E) max_steps 6000 anderson 0
{solver}
{timestep}
compress   isotropic inertial {inertial}
thermo     1 step time phi phi_initial PE Z gamma newton_iters nlgs_sweeps
"""

#: variant name -> deck pieces. ``solver`` is the line after the jam (the
#: compression's); ``h`` a multiple of the default dynamic step; ``preset``
#: a ``fidelity`` preset given before the settings (its knobs then apply
#: where the deck names none).
VARIANTS: dict[str, dict] = {
    "T3-ANP 92 (paper)": dict(),
    "T3-ANP 40": dict(tri=40),
    "T3-ANP 200": dict(tri=200),
    "T3-ANP 92 graded 40": dict(boundary=40),
    "T3 92": dict(element="T3"),
    "T3-ES 92": dict(element="T3-ES"),
    "T3-ES 200": dict(element="T3-ES", tri=200),
    "T3-ES 40": dict(element="T3-ES", tri=40),
    "T3-ES 60": dict(element="T3-ES", tri=60),
    "T6-ANP 24": dict(element="T6-ANP", tri=24),
    "T3-ES 40 strain step x2": dict(element="T3-ES", tri=40, strain_scale=2.0),
    "T3-ES 40 strain step x3": dict(element="T3-ES", tri=40, strain_scale=3.0),
    "T3-ES 40 tol 1e-3": dict(element="T3-ES", tri=40, tol=1e-3),
    "T3-ES 24": dict(element="T3-ES", tri=24),
    "T3-ES 24 strain step x2": dict(element="T3-ES", tri=24, strain_scale=2.0),
    "T3-ANP 40 strain step x2": dict(tri=40, strain_scale=2.0),
    "T6 92 (P2/P0)": dict(element="T6"),
    "T6-ANP 92": dict(element="T6-ANP"),
    "T6-ANP 40": dict(element="T6-ANP", tri=40),
    "strain step x3": dict(strain_scale=3.0),
    "strain step /3": dict(strain_scale=1 / 3),
    "tol 1e-3": dict(tol=1e-3),
    "tol 1e-5": dict(tol=1e-5),
    "dynamic h0, I0 1e-2": dict(integrator="dynamic", inertial=1e-2),
    "dynamic 4 h0 theta 0.6, I0 1e-2": dict(integrator="dynamic", inertial=1e-2, h=4.0,
                                            theta=0.6),
    "preset fast": dict(preset="fast"),
    "preset paper": dict(preset="paper"),
    "preset accurate": dict(preset="accurate"),
    "REF T6-ANP 92 strain /3 tol 1e-5": dict(element="T6-ANP", strain_scale=1 / 3, tol=1e-5),
}
REF = "REF T6-ANP 92 strain /3 tol 1e-5"
#: "strain": compare at the box strains where the reference passes the
#: marks (every variant runs to the reference's last one); "pe": where
#: each run passes the P/E marks itself (every run to the last mark, all at
#: once: phi at equal P/E, the paper's P/E-phi curve, and the box strain it
#: takes to get there) -- ``--compare``
COMPARE = "strain"
BASELINE = "T3-ANP 92 (paper)"


def default_strain_step(mu: float) -> float:
    """The quasi-static integrator's default strain step at particle friction mu
    (its ``default_strain_step``, ``frictional_strain_step`` above ``frictional_above``)."""
    from deckrun.solver.integrators.quasistatic import QuasiStaticSettings

    s = QuasiStaticSettings()
    return s.frictional_strain_step if mu > s.frictional_above else s.default_strain_step


def deck_text(v: dict, shape: str, mu: float, n: int, seed: int) -> str:
    """The deck of variant ``v`` (a VARIANTS entry) for one scene."""
    preset = v.get("preset")
    mesh = []
    if not preset or any(k in v for k in ("tri", "element", "boundary")):
        mesh = [f"mesh       triangles {v.get('tri', 92)} formulation {v.get('element', 'T3-ANP')}"
                + (f" boundary {v['boundary']}" if "boundary" in v else "")]
    integrator = v.get("integrator", "quasistatic")
    solver = f"solver     nlgs theta {v.get('theta', 0.5):g} integrator {integrator}"
    if not preset:
        solver += f" tol {v.get('tol', 1e-4):g}"
    if "strain_scale" in v:
        solver += f" strain_step {v['strain_scale'] * default_strain_step(mu):.6g}"
    timestep = ""
    if "h" in v:
        timestep = "timestep   $({h:g}*v_h0)".format(h=v["h"])
    return DECK.format(seed=seed, n=n, shape=SHAPES[shape], mu=mu, mesh="\n".join(mesh),
                       fidelity=f"fidelity   {preset}" if preset else "",
                       solver=solver, timestep=timestep, inertial=v.get("inertial", 1e-4))


# ------------------------------------------------------------ one variant (child process)

def run_one(spec: dict) -> dict:
    """Run one variant in this process: prepare, then compress until the
    box strain ``spec['e_end']`` (or P/E >= spec['pe'] when e_end is None).
    Returns the thermo columns of the compression and its wall time."""
    from deckrun.errors import DeckrunError
    from deckrun.interpreter import Interpreter

    folder = Path(spec["folder"])
    folder.mkdir(parents=True, exist_ok=True)
    it = Interpreter(output_dir=folder, stdout=io.StringIO())
    text = spec["deck"]
    if "$(" in text and "v_h0" in text:
        pre, post = text.split("timestep", 1)
        it.run_text(pre, folder=folder)
        h0 = it.sim.scene.default_timestep(soft=True)
        it.run_text(f"variable h0 equal {h0:.17g}\ntimestep" + post, folder=folder)
    else:
        it.run_text(text, folder=folder)
    scene = it.sim.scene
    pi0 = float(it.sim.thermo_value("phi_initial"))
    if spec["e_end"] is None:
        cond = f"PE >= {spec['pe']:g}"
    else:
        cond = f"phi_initial >= {pi0 * math.exp(spec['e_end']) * (1 + 2e-4):.12g}"
    msg = ""
    t, c = time.perf_counter(), time.process_time()
    try:
        it.run_text(f"run until {cond} max_steps 400000\n", folder=folder)
    except DeckrunError as err:           # a failure is part of the answer
        msg = f"{type(err).__name__}: {err}".splitlines()[0][:300]
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    with open(folder / "thermo.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    cols = {k: [float(r[k]) if r[k] != "" else float("nan") for r in rows] for k in rows[0]}
    return dict(cols=cols, wall=wall, cpu=cpu, msg=msg, phi_initial_jam=pi0,
                formulation=scene.settings.mesh_settings.formulation,
                triangles=scene.settings.mesh_settings.triangles,
                tol=scene.settings.solver_settings.tol)


# ------------------------------------------------------------ analysis

def box_strain(cols: dict) -> np.ndarray:
    pi = np.asarray(cols["phi_initial"])
    return np.log(pi / pi[0])


def at_strain(cols: dict, e: float) -> dict | None:
    """phi, P/E, Z, Gamma at box strain e (phi and P/E linear in e between
    the two rows around it; Z and Gamma, which jump, of the row past it;
    Gamma is NaN in results recorded without it)."""
    eb = box_strain(cols)
    hits = np.flatnonzero(eb >= e)
    if not hits.size or hits[0] == 0:
        return None
    i = hits[0]
    j = i - 1
    w = (e - eb[j]) / (eb[i] - eb[j]) if eb[i] != eb[j] else 1.0
    out = {k: cols[k][j] + w * (cols[k][i] - cols[k][j]) for k in ("phi", "PE")}
    out["Z"] = cols["Z"][i]
    out["gamma"] = cols["gamma"][i] if "gamma" in cols else float("nan")
    return out


def at_pe(cols: dict, m: float) -> dict | None:
    """phi, box strain, Z, Gamma where a run first passes P/E = m (phi and
    the strain linear in P/E between the two rows around it; Z and Gamma of
    the row past it); None if it never does."""
    eb, pe = box_strain(cols), np.asarray(cols["PE"])
    hits = np.flatnonzero((pe >= m) & (np.arange(pe.size) > 3))
    if not hits.size:
        return None
    i = hits[0]
    w = (m - pe[i - 1]) / (pe[i] - pe[i - 1]) if pe[i] != pe[i - 1] else 1.0
    return dict(phi=cols["phi"][i - 1] + w * (cols["phi"][i] - cols["phi"][i - 1]),
                e=float(eb[i - 1] + w * (eb[i] - eb[i - 1])), PE=m, Z=cols["Z"][i],
                gamma=cols["gamma"][i] if "gamma" in cols else float("nan"), row=int(i))


def derived(cols: dict, n_sides: int) -> dict:
    """The paper's derived quantities of one compaction (thermo columns from
    the jammed state on): xi_end = (Z_end - Z_0) / (phi_end - phi_0)^0.5,
    phi_max fitted by the compaction model with that run's least-squares xi
    (deckrun.analysis.compaction, as ``python -m deckrun.plots`` fits a
    case), and Gamma at jamming (that of the first compression step: the
    jammed state itself carries no force from the soft stage). phi_0 and
    Z_0 are the jammed state's (the first row). NaN where undefined."""
    from deckrun.analysis import compaction

    nan = float("nan")
    phi = np.asarray(cols["phi"], dtype=float)
    z = np.asarray(cols["Z"], dtype=float)
    pe = np.asarray(cols["PE"], dtype=float)
    gamma = np.asarray(cols.get("gamma", [nan] * phi.size), dtype=float)
    out = dict(xi_end=nan, phi_max=nan, gamma_jam=nan)
    if phi.size < 4 or not np.isfinite(phi[0]):
        return out
    est = compaction.xi_estimates(phi, z, phi[0], z[0])
    out["xi_end"] = est.end
    loaded = np.flatnonzero(pe > 0)
    out["gamma_jam"] = float(gamma[loaded[0]]) if loaded.size else nan
    if np.isfinite(est.fit):
        try:
            fit = compaction.fit_phi_max(phi, pe, phi[0], n_sides, z[0], est.fit)
            out["phi_max"] = nan if fit.failed else fit.phi_max
        except ValueError:
            pass
    return out


def marks_of(ref: dict, pe_marks) -> list[float]:
    """Box strains at which the reference passes each P/E mark."""
    eb, pe = box_strain(ref["cols"]), np.asarray(ref["cols"]["PE"])
    out = []
    for m in pe_marks:
        hits = np.flatnonzero((pe >= m) & (np.arange(pe.size) > 3))
        if hits.size:
            i = hits[0]
            w = (m - pe[i - 1]) / (pe[i] - pe[i - 1])
            out.append(float(eb[i - 1] + w * (eb[i] - eb[i - 1])))
    return out


def _compared(cols: dict, pe_marks, strains) -> list:
    """The state of one run at each mark: at the reference's box strains
    (COMPARE "strain") or where the run itself passes each P/E (COMPARE
    "pe"); None where it does not get there."""
    if COMPARE == "pe":
        return [at_pe(cols, m) for m in pe_marks]
    return [at_strain(cols, e) for e in strains]


def _window(cols: dict, pe_end: float, e_end: float) -> dict:
    """The rows of a run up to the end of the compared window: up to the
    box strain e_end (COMPARE "strain") or to the row that first passes
    P/E pe_end (COMPARE "pe")."""
    if COMPARE == "pe":
        hit = at_pe(cols, pe_end)
        n = hit["row"] + 1 if hit else len(cols["PE"])
        return {k: c[:n] for k, c in cols.items()}
    keep = [i for i, e in enumerate(box_strain(cols)) if e <= e_end * (1 + 1e-6)]
    return {k: [c[i] for i in keep] for k, c in cols.items()}


def summarise(results: dict, pe_marks) -> list[dict]:
    """One row per (scene, variant): cost and errors against the scene's
    reference. ``dpe`` is the relative P/E error at equal box strain
    (COMPARE "strain"), or the relative box-strain error at equal P/E
    (COMPARE "pe": how much later or earlier the run reaches each P/E)."""
    rows = []
    for scene, variants in results.items():
        ref = variants.get(REF)
        if ref is None:
            continue
        marks = marks_of(ref, pe_marks)
        refs = _compared(ref["cols"], pe_marks, marks)
        n_sides = 5 if scene.startswith("pentagon") else 0
        e_last = marks[-1] if marks else 0.0
        ref_derived = derived(_window(ref["cols"], pe_marks[-1], e_last), n_sides)
        for name, r in variants.items():
            eb = box_strain(r["cols"])
            steps = len(eb) - 1
            e_reached = float(eb[-1])
            cpu = r.get("cpu")                  # absent in results of before 2026-12-17 11:30
            row = dict(scene=scene, name=name, steps=steps, wall=r["wall"], cpu=cpu, msg=r["msg"],
                       e_end=e_last, e_reached=e_reached,
                       cost=(r["wall"] if cpu is None else cpu) / max(e_reached, 1e-12),
                       newton=float(np.nanmedian(r["cols"]["newton_iters"][1:] or [np.nan])),
                       sweeps=float(np.nanmedian(r["cols"]["nlgs_sweeps"][1:] or [np.nan])))
            for k, (v, rv) in enumerate(zip(_compared(r["cols"], pe_marks, marks), refs)):
                tag = f"{pe_marks[k]:g}"
                if v is None or rv is None:
                    row[tag] = None
                    continue
                dpe = (v["e"] / rv["e"] - 1) if COMPARE == "pe" else v["PE"] / rv["PE"] - 1
                row[tag] = dict(phi=v["phi"], PE=v["PE"], Z=v["Z"], gamma=v["gamma"],
                                dphi=v["phi"] - rv["phi"], dpe=dpe,
                                dZ=v["Z"] - rv["Z"], dgamma=v["gamma"] - rv["gamma"])
            mine = derived(_window(r["cols"], pe_marks[-1], e_last), n_sides)
            row["derived"] = {k: dict(value=mine[k], d=mine[k] - ref_derived[k])
                              for k in mine}
            rows.append(row)
    return rows


def _dpe_title() -> str:
    return "d e_box / e_box" if COMPARE == "pe" else "d(P/E)"


def table(rows: list[dict], pe_marks) -> str:
    tags = [f"{m:g}" for m in pe_marks]
    out = [f"| scene | variant | steps | wall (s) | CPU (s) | CPU s per unit strain | "
           f"Newton / sweeps (median) | "
           + " | ".join(f"P/E at {t} | {_dpe_title()} | d phi | d Z | d Gamma" for t in tags)
           + " | xi_end | phi_max fitted | Gamma at jamming |",
           "|---|---|---|---|---|---|---|" + "---|---|---|---|---|" * len(tags) + "---|---|---|"]
    for r in rows:
        cells = []
        for tag in tags:
            v = r.get(tag)
            if v is None:
                cells += ["—"] * 5
            elif r["name"] == REF:
                cells += [f"{v['PE']:.5f}", "(ref)", f"{v['phi']:.4f}", f"{v['Z']:.2f}",
                          f"{v['gamma']:.3f}"]
            else:
                cells += [f"{v['PE']:.5f}", f"{100 * v['dpe']:+.1f} %", f"{v['dphi']:+.4f}",
                          f"{v['dZ']:+.2f}", f"{v['dgamma']:+.3f}"]
        for key, digits in (("xi_end", 2), ("phi_max", 4), ("gamma_jam", 3)):
            d = r.get("derived", {}).get(key)
            if d is None or not math.isfinite(d["value"]):
                cells.append("—")
            elif r["name"] == REF:
                cells.append(f"{d['value']:.{digits}f}")
            else:
                cells.append(f"{d['value']:.{digits}f} ({d['d']:+.{digits}f})")
        name = r["name"] + (" **FAILED**" if r["msg"] else "")
        cpu = "—" if r["cpu"] is None else f"{r['cpu']:.1f}"
        out.append(f"| {r['scene']} | {name} | {r['steps']} | {r['wall']:.1f} | {cpu} | {r['cost']:.0f} | "
                   f"{r['newton']:.0f} / {r['sweeps']:.0f} | " + " | ".join(cells) + " |")
    fails = [r for r in rows if r["msg"]]
    if fails:
        out.append("\nFailures:\n")
        out += [f"- {r['scene']}, {r['name']} (at box strain {r['e_reached']:.4f} of "
                f"{r['e_end']:.4f}): `{r['msg']}`" for r in fails]
    return "\n".join(out)


def plot(rows: list[dict], pe_marks, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    scenes.sort(key=lambda sc: (not sc.startswith("pentagon"), sc))
    tags = [f"{m:g}" for m in pe_marks]
    # the largest error over the marks: a setting is as good as its worst
    # point of the compaction
    at = (f"P/E = {tags[0]}" if len(tags) == 1 else
          f"the worst of P/E = {', '.join(tags)}")
    fig, axes = plt.subplots(2, len(scenes), figsize=(4.2 * len(scenes), 8.4), squeeze=False)
    names = [n for n in VARIANTS if n != REF]
    # one marker per kind of knob, one colour per variant within it
    kinds = {"o": ("T3-ANP 40", "T3-ANP 200", "T3-ANP 92 graded 40", "T3-ES 92", "T3-ES 200"),
             "s": ("T3 92", "T6 92 (P2/P0)", "T6-ANP 92", "T6-ANP 40", "T6-ANP 24"),
             "P": ("T3-ES 40", "T3-ES 60", "T3-ES 40 strain step x2", "T3-ANP 40 strain step x2",
                   "T3-ES 40 strain step x3", "T3-ES 40 tol 1e-3", "T3-ES 24",
                   "T3-ES 24 strain step x2"),
             "^": ("strain step x3", "strain step /3", "dynamic h0, I0 1e-2",
                   "dynamic 4 h0 theta 0.6, I0 1e-2"),
             "D": ("tol 1e-3", "tol 1e-5")}
    cmap = plt.get_cmap("tab10")
    style = {}
    for marker, group in kinds.items():
        for i, n in enumerate(group):
            style[n] = dict(color=cmap(i), marker=marker)
    style[BASELINE] = dict(color="0.3", marker="*", ms=13)
    for n, m in (("preset fast", "v"), ("preset paper", "s"), ("preset accurate", "^")):
        style[n] = dict(color="k", marker=m, ms=13, mfc="none", mew=2)
    for n in names:
        style.setdefault(n, dict(color="0.5", marker="x"))
    for c, scene in enumerate(scenes):
        for rr, (key, label, scale) in enumerate(
                (("dpe", (f"|d e_box| / e_box at equal P/E, {at}" if COMPARE == "pe"
                          else f"|d(P/E)| / (P/E), {at}"), 1.0),
                 ("dphi", f"|d phi|{' at equal P/E' if COMPARE == 'pe' else ''}, {at}", 1.0))):
            ax = axes[rr][c]
            for r in rows:
                if (r["scene"] != scene or r["name"] == REF or r["msg"]
                        or not all(r.get(t) for t in tags)):
                    continue
                err = max(max(abs(r[t][key]) for t in tags) * scale,
                          1e-5 if key == "dpe" else 1e-6)
                st = dict(style[r["name"]])
                ms = st.pop("ms", 7)
                ax.loglog(r["cost"], err, ls="none", ms=ms, label=r["name"], **st)
            # labelled ticks at 1, 2, 5 x 10^k: a front can span less than a decade
            ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xlabel("CPU s per unit of box strain")
            ax.set_ylabel(label)
            ax.set_title(scene)
            ax.grid(True, which="both", alpha=0.3)
    handles, labels = {}, {}
    for ax in axes.flat:
        for h, l in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(l, h)
    order = [n for n in names if n in handles]
    fig.legend([handles[n] for n in order], order, loc="lower center", ncol=4, fontsize=8,
               frameon=False, numpoints=1)
    fig.suptitle(f"deckrun speed/accuracy front: error against {REF.removeprefix('REF ')} vs "
                 "cost", fontsize=11)
    fig.tight_layout(rect=(0, 0.14, 1, 0.97))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)


# ------------------------------------------------------------ driver

def child(spec_path: str) -> None:
    spec = json.loads(Path(spec_path).read_text())
    out = run_one(spec)
    Path(spec["folder"], "result.json").write_text(json.dumps(out))


def _folder_name(name: str) -> str:
    return name.replace(" ", "_").replace("/", "d")


def launch(spec: dict) -> dict:
    """Run one variant in a child process; a folder holding the result of
    the same spec already (an interrupted invocation) is reused."""
    folder = Path(spec["folder"])
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "result.json"
    if done.exists() and json.loads((folder / "spec.json").read_text()) == spec:
        cached = json.loads(done.read_text())
        # a variant's CPU time is its cost on the plot (runs before it was
        # recorded are redone); the reference's cost is not plotted
        if "cpu" in cached or Path(spec["folder"]).name == _folder_name(REF):
            return cached
    done.unlink(missing_ok=True)
    (folder / "spec.json").write_text(json.dumps(spec))
    proc = subprocess.run([sys.executable, __file__, "--child", str(folder / "spec.json")],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return dict(cols={"phi_initial": [1.0], "phi": [0], "PE": [0], "Z": [0],
                          "newton_iters": [0], "nlgs_sweeps": [0]},
                    wall=0.0, msg="crashed: " + proc.stderr.strip().splitlines()[-1][:300])
    return json.loads((folder / "result.json").read_text())


def main(argv=None):
    global REF, COMPARE         # --ref, --compare: read by summarise, table and plot
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--pe", type=float, default=0.01, help="end mark: the reference's P/E "
                                                            "(the first mark is half of it)")
    ap.add_argument("--marks", default=None,
                    help="comma list of the P/E marks compared (default: --pe / 2, --pe); "
                         "the last is the end of every run")
    ap.add_argument("--scenes", default="pentagon:0,pentagon:0.4,disk:0:12,disk:0.4:12",
                    help="comma list of shape:mu[:seed] (default seed --seed)")
    ap.add_argument("--only", default=None, help="comma list of variant names (the reference "
                                                 "always runs)")
    ap.add_argument("--ref", default=REF, help="the variant the others are measured against "
                                               f"(default {REF!r})")
    ap.add_argument("--compare", choices=("strain", "pe"), default="strain",
                    help="compare at the reference's box strains of the marks (default) or "
                         "where each run passes the P/E marks (phi at equal P/E)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=None)
    ap.add_argument("--report", default=None, help="results.json of an earlier run: table + PNG")
    ap.add_argument("--png", default=None, help="the figure (default docs/img/front_n{N}.png)")
    args = ap.parse_args(argv)
    if args.png is None:
        args.png = str(REPO / "docs" / "img" / f"front_n{args.n}.png")
    if args.ref not in VARIANTS:
        ap.error(f"--ref: no variant {args.ref!r}")
    REF, COMPARE = args.ref, args.compare
    if args.child:
        return child(args.child)
    pe_marks = (args.pe / 2, args.pe)
    if args.marks:
        pe_marks = tuple(sorted(float(m) for m in args.marks.split(",")))
        args.pe = pe_marks[-1]
    if args.report:
        results = json.loads(Path(args.report).read_text())
    else:
        work = Path(args.work or tempfile.mkdtemp(prefix="fidelity_front_"))
        names = list(VARIANTS) if not args.only else \
            [REF] + [n for n in args.only.split(",") if n != REF]
        results = {}
        t0 = time.perf_counter()
        print(f"work folder {work}; N = {args.n}, seed {args.seed}", flush=True)
        scenes = [s.split(":") for s in args.scenes.split(",")]

        def scene_spec(shape, mu, seed, name, e_end):
            return dict(folder=str(work / f"{shape}_mu{mu}_seed{seed}"
                                   / _folder_name(name)),
                        deck=deck_text(VARIANTS[name], shape, float(mu), args.n, seed),
                        e_end=e_end, pe=args.pe)

        scenes = [(sc[0], sc[1], int(sc[2]) if len(sc) > 2 else args.seed) for sc in scenes]
        with ThreadPoolExecutor(args.jobs) as pool:
            refs = {f"{s} mu {m}": pool.submit(launch, scene_spec(s, m, seed, REF, None))
                    for s, m, seed in scenes}
            if COMPARE == "pe":         # no run waits for the reference
                early = {(f"{s} mu {m}", n): pool.submit(launch, scene_spec(s, m, seed, n, None))
                         for s, m, seed in scenes for n in names if n != REF}
            futures = {}
            for (s, m, seed) in scenes:
                key = f"{s} mu {m}"
                ref = refs[key].result()
                results[key] = {REF: ref}
                e_end = float(box_strain(ref["cols"])[-1])
                print(f"{key}: reference {len(ref['cols']['PE']) - 1} steps, {ref['wall']:.0f} s, "
                      f"box strain {e_end:.4f} {ref['msg']}", flush=True)
                for n in names:
                    if n != REF:
                        futures[(key, n)] = early[(key, n)] if COMPARE == "pe" else \
                            pool.submit(launch, scene_spec(s, m, seed, n, e_end))
            for (key, n), f in futures.items():
                r = f.result()
                results[key][n] = r
                print(f"  {key} | {n}: {len(r['cols']['PE']) - 1} steps, {r['wall']:.1f} s "
                      f"{r['msg']}", flush=True)
        (work / "results.json").write_text(json.dumps(results))
        print(f"all in {time.perf_counter() - t0:.0f} s; {work / 'results.json'}")
    rows = summarise(results, pe_marks)
    print(table(rows, pe_marks))
    plot(rows, pe_marks, Path(args.png))
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
