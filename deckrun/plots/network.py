"""Contact-network figures: coordination Z - Z_0 (paper Fig. 7) and
connectivity P_c (Fig. 8)."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from deckrun.analysis import compaction
from deckrun.plots.registry import figure
from deckrun.plots.style import (MARKER, finite, group_by_shape, legend, linestyle, new_figure,
                                 positive, proxy, run_color)

XI_PAPER = 5.1
EXPONENT = 0.5


@figure("coordination", paper="Fig. 7",
        summary="Z - Z_0 vs phi - phi_0, log-log, with xi (phi - phi_0)^0.5",
        jamming=("phi_0", "Z_0"))
def coordination(runs):
    """Reduced coordination Z - Z_0 vs phi - phi_0, log-log, with the power law
    xi (phi - phi_0)^0.5 for the paper's xi = 5.1 (black) and for xi fitted
    to each run (dashed, its colour; Z_0 fixed, exponent 0.5).

    Z_0 is run.json's ``Z_jam`` or the first recorded Z; phi_0 the run's
    ``phi_jam``. Samples with Z <= Z_0 or phi <= phi_0 do not show on log
    axes. One panel per particle shape.
    """
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        lo, hi = np.inf, 0.0
        for k, run in members:
            c = run_color(k)
            phi, z = finite(*run.series("phi", "Z"))
            phi_jam, z_jam = run.phi_jam, run.z_jam
            dphi, dz = positive(phi - phi_jam, z - z_jam)
            if np.count_nonzero(phi > phi_jam):
                xi = compaction.fit_coordination(phi, z, phi_jam, z_jam, EXPONENT).xi
                label = f"{run.label}: $\\xi$ = {xi:.2f}"
            else:
                xi, label = float("nan"), f"{run.label}: no $\\phi > \\phi_0$"
            ax.plot(dphi, dz, color=c, label=label, **MARKER)
            if dphi.size and np.isfinite(xi):
                lo, hi = min(lo, float(dphi.min())), max(hi, float(dphi.max()))
                grid = np.geomspace(dphi.min(), dphi.max(), 50)
                ax.plot(grid, xi * grid ** EXPONENT, color=c, linestyle="--", linewidth=1.0,
                        zorder=3)
        if not np.isfinite(lo):
            lo, hi = 1e-4, 1e-1
        grid = np.geomspace(lo, hi, 50)
        ax.plot(grid, XI_PAPER * grid ** EXPONENT, color="k", linestyle="-", linewidth=1.4,
                zorder=1.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\phi - \phi_0$")
        ax.set_ylabel(r"$Z - Z_0$")
        ax.set_title(title, fontsize="medium")
        handles, _ = ax.get_legend_handles_labels()
        handles += [proxy(r"$\xi(\phi-\phi_0)^{0.5}$, $\xi$ = 5.1"),
                    proxy(r"fitted $\xi$", ls="--")]
        legend(ax, handles, loc="upper left")
    fig.suptitle("Fig. 7: coordination vs packing fraction", fontsize="medium")
    return fig


def connectivity_series(run, table: str, c_values):
    """phi at each connectivity output step and P_c there.

    Returns phi : ndarray(shape=[k]) and p_c : ndarray(shape=[len(c_values), k]);
    a c absent from a table has P_c = 0.
    """
    tables = run.tables(table, "connectivity", required=("c", "P_c"))
    phi = run.phi_at([t.step for t in tables])
    p_c = np.zeros((len(c_values), len(tables)))
    for j, item in enumerate(tables):
        cs = item.table.columns["c"]
        ps = item.table.columns["P_c"]
        for i, c in enumerate(c_values):
            hit = cs == c
            if hit.any():
                p_c[i, j] = ps[hit][0]
    return phi, p_c


@figure("connectivity", paper="Fig. 8",
        summary="P_c vs phi for c = 3..7 from the connectivity tables")
def connectivity(runs, table="connectivity", c_values=(3, 4, 5, 6, 7)):
    """Connectivity P_c (fraction of non-rattlers with c contacts) vs phi for
    c = 3..7, from the table files TABLE_NNNNNN.csv (columns c, P_c) of every
    output step, phi taken from thermo.csv at that step.

    Colour: c; line style: run. One panel per particle shape.
    """
    c_values = tuple(int(c) for c in c_values)
    cmap = colormaps["tab10"]
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        for j, (k, run) in enumerate(members):
            phi, p_c = connectivity_series(run, table, c_values)
            order = np.argsort(phi)
            for i, c in enumerate(c_values):
                ax.plot(phi[order], p_c[i, order], color=cmap(i), linestyle=linestyle(j),
                        marker="o", markersize=2.5, linewidth=1.0)
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"$P_c$")
        ax.set_title(title, fontsize="medium")
        handles = [proxy(f"$P_{{{c}}}$", color=cmap(i)) for i, c in enumerate(c_values)]
        if len(members) > 1:
            handles += [proxy(run.label, ls=linestyle(j)) for j, (_, run) in enumerate(members)]
        legend(ax, handles, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle("Fig. 8: particle connectivity vs packing fraction", fontsize="medium")
    return fig
