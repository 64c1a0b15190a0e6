"""Mesh convergence and volumetric locking of T3, T3-ANP, T6 (P2/P0) and T6-ANP (P2 with a P1 dilatation).

Measures (linear material, E = 1):
  1. the H1-seminorm (and L2) error on the divergence-free manufactured
     solution of ``deckrun.testing.manufactured`` (unit square, u = 0 on the
     boundary, smoothly distorted + 5 % noisy meshes, cells split along
     the same diagonal (plotted) or alternating ones) for nu = 0.3, 0.495,
     0.4999, against the exact field;
  2. the Lamé ring u_r(a), u_r(b) error (a = 0.5, b = 1, inner pressure
     1e-3, quarter ring, "uniform" and "alternate" diagonal patterns)
     against the closed form of REFERENCE.md §D.
Prints markdown tables (pasted into docs/validation.md) and writes
docs/img/convergence.png.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/fem_convergence.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402,F401
import numpy as np  # noqa: E402

from deckrun.fem import Material  # noqa: E402
from deckrun.testing import manufactured as ms  # noqa: E402
from deckrun.fem.norms import error_norms  # noqa: E402
from deckrun.fem.statics import solve_static  # noqa: E402
from deckrun.testing.meshes import ring_sector, unit_square  # noqa: E402

NUS = (0.3, 0.495, 0.4999)
LEVELS = {"T3": (4, 8, 16, 32), "T3-ANP": (4, 8, 16, 32), "T6": (2, 4, 8, 16),
          "T6-ANP": (2, 4, 8, 16)}


def manufactured_errors(form, nu, pattern="uniform"):
    et = "T6" if form.startswith("T6") else "T3"
    mat = Material("linear", 1.0, nu, 1.0)
    rows = []
    for N in LEVELS[form]:
        m = unit_square(N, element_type=et, distort=0.06, perturb=0.05, seed=N, pattern=pattern)
        bnd = m.sides["boundary"]
        r = solve_static(form, mat, m.nodes, m.elements,
                         fixed_dofs=np.concatenate([2 * bnd, 2 * bnd + 1]),
                         body_force=lambda Xq: ms.body_force(Xq, mat.mu))
        l2, h1 = error_norms(et, m.nodes, m.elements, r.u, ms.displacement, ms.gradient)
        rows.append((1.0 / N, m.nodes.shape[0], l2, h1))
    return np.array(rows)


def lame_error(form, nu, pattern, cells_t3=(16, 32)):
    a, b, p = 0.5, 1.0, 1e-3
    et = "T6" if form.startswith("T6") else "T3"
    nr, nt = cells_t3 if et == "T3" else (cells_t3[0] // 2, cells_t3[1] // 2)
    m = ring_sector(a, b, nr, nt, element_type=et, pattern=pattern)
    mat = Material("linear", 1.0, nu, 1.0)
    fixed = np.concatenate([2 * m.sides["start"] + 1, 2 * m.sides["end"]])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed,
                     pressure=[(m.sides["inner"], p)], follower=False)
    exact = lambda rr: (1 + nu) * p * a * a / (b * b - a * a) * ((1 - 2 * nu) * rr + b * b / rr)  # noqa: E731
    ur = lambda idx: np.mean(np.sum(r.u[idx] * m.nodes[idx], 1) / np.hypot(*m.nodes[idx].T))  # noqa: E731
    return ur(m.sides["inner"]) / exact(a) - 1, ur(m.sides["outer"]) / exact(b) - 1, m.nodes.shape[0]


def main(out_png="docs/img/convergence.png"):
    results = {(f, nu): manufactured_errors(f, nu) for f in LEVELS for nu in NUS}
    alternate = {(f, nu): manufactured_errors(f, nu, "alternate") for f in LEVELS for nu in NUS}

    for title, res in (("uniform diagonals (plotted)", results),
                       ("alternating diagonals", alternate)):
        print(f"## Manufactured solution, {title}: H1-seminorm error (finest mesh) and rates\n")
        print("| element | nodes (finest) | nu = 0.3 | nu = 0.495 | nu = 0.4999 | ratio 0.4999/0.3 |"
              " H1 rate (0.3 / 0.4999) | L2 rate (0.3) |")
        print("|---|---|---|---|---|---|---|---|")
        for f in LEVELS:
            e = {nu: res[(f, nu)] for nu in NUS}
            rate = lambda a, c: np.log2(a[-2, c] / a[-1, c])  # noqa: E731
            print(f"| {f} | {int(e[0.3][-1, 1])} | " + " | ".join(f"{e[nu][-1, 3]:.3e}" for nu in NUS)
                  + f" | {e[0.4999][-1, 3] / e[0.3][-1, 3]:.2f} | {rate(e[0.3], 3):.2f} / "
                  f"{rate(e[0.4999], 3):.2f} | {rate(e[0.3], 2):.2f} |")
        print()
    print("Per level, uniform diagonals (h = 1/N, H1 error):\n")
    for f in LEVELS:
        for nu in NUS:
            e = results[(f, nu)]
            print(f"- {f}, nu = {nu}: " + ", ".join(f"N={int(round(1 / h))}: {h1:.3e}"
                                                    for h, _, _, h1 in e))

    print("\n## Lamé ring, relative error of u_r(a) / u_r(b) (561 nodes)\n")
    print("| pattern | element | nu = 0.3 | nu = 0.495 | nu = 0.4999 |")
    print("|---|---|---|---|---|")
    for pattern in ("uniform", "alternate"):
        for f in LEVELS:
            cells = []
            for nu in NUS:
                ea, eb, _ = lame_error(f, nu, pattern)
                cells.append(f"{100 * ea:+.3f}% / {100 * eb:+.3f}%")
            print(f"| {pattern} | {f} | " + " | ".join(cells) + " |")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    colors = {"T3": "tab:red", "T3-ANP": "tab:blue", "T6": "tab:green", "T6-ANP": "tab:purple"}
    styles = {0.3: "-o", 0.495: "--s", 0.4999: ":^"}
    for ax, xkey, xlabel in ((axes[0], 0, "element size h (1 / cells per side)"),
                             (axes[1], 1, "number of nodes")):
        for f in LEVELS:
            for nu in NUS:
                e = results[(f, nu)]
                ax.loglog(e[:, xkey], e[:, 3], styles[nu], color=colors[f], ms=4,
                          label=f"{f}, nu = {nu}")
        ax.set_xlabel(xlabel)
        ax.grid(True, which="both", alpha=0.3)
    h = np.array([1 / 4, 1 / 32])
    axes[0].loglog(h, 0.12 * h, "k-", lw=0.8)
    axes[0].text(1 / 20, 0.12 / 20 * 0.7, "slope 1", fontsize=8)
    h6 = np.array([1 / 2, 1 / 16])
    axes[0].loglog(h6, 0.08 * h6 ** 2, "k-", lw=0.8)
    axes[0].text(1 / 10, 0.08 / 100 * 0.7, "slope 2", fontsize=8)
    ticks = [1 / 32, 1 / 16, 1 / 8, 1 / 4, 1 / 2]
    axes[0].set_xticks(ticks, ["1/32", "1/16", "1/8", "1/4", "1/2"])
    axes[0].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0].set_ylabel("H1-seminorm error")
    axes[0].set_title("Divergence-free manufactured solution (uniform diagonals)")
    axes[1].set_title("Same data vs node count (T6, T6-ANP coincide)")
    axes[1].legend(fontsize=7, ncol=1, loc="lower left")
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=120)
    print(f"\nwrote {out_png}")


if __name__ == "__main__":
    main(*sys.argv[1:])
