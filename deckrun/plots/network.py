"""Contact-network figures: coordination Z - Z_0 (paper Fig. 7) and
connectivity P_c (Fig. 8)."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from deckrun.plots.definitions import run_xi
from deckrun.plots.registry import figure
from deckrun.plots.run_data import PlotDataError
from deckrun.plots.style import (MARKER, finite, group_by_shape, legend, linestyle, new_figure,
                                 positive, proxy, run_color)

XI_PAPER = 5.1
EXPONENT = 0.5


@figure("coordination", paper="Fig. 7",
        summary="Z - Z_0 vs phi - phi_0, log-log, with xi (phi - phi_0)^0.5",
        jamming=("phi_0", "Z_0"))
def coordination(runs):
    """Reduced coordination Z - Z_0 vs phi - phi_0, log-log, with the power law
    xi (phi - phi_0)^0.5 for the paper's xi = 5.1 (black) and, in each run's
    colour, for the run's two estimates of xi (the legend gives both):
    xi_fit, ours, the least-squares xi over every sample (dashed; Z_0 fixed,
    exponent 0.5), and xi_end, the paper's definition (Z_max - Z_0)/(phi_max
    - phi_0)^0.5 from the run's end state (dotted: the line through it).

    Z is the thermo ``Z`` (wall contacts counted for their particle) and
    Z_0 run.json's ``Z_jam`` (the same count at jamming) or the first
    recorded Z; phi_0 the run's ``phi_jam``. Samples with Z <= Z_0 or phi
    <= phi_0 do not show on log axes. One panel per particle shape.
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
            xi = run_xi(run)
            if np.isfinite(xi.fit):
                label = (f"{run.label}: $\\xi_{{fit}}$ = {xi.fit:.2f}, "
                         f"$\\xi_{{end}}$ = {xi.end:.2f}")
            else:
                label = f"{run.label}: no $\\phi > \\phi_0$"
            ax.plot(dphi, dz, color=c, label=label, **MARKER)
            if dphi.size and np.isfinite(xi.fit):
                lo, hi = min(lo, float(dphi.min())), max(hi, float(dphi.max()))
                grid = np.geomspace(dphi.min(), dphi.max(), 50)
                ax.plot(grid, xi.fit * grid ** EXPONENT, color=c, linestyle="--",
                        linewidth=1.0, zorder=3)
                if xi.end > 0:
                    ax.plot(grid, xi.end * grid ** EXPONENT, color=c, linestyle=":",
                            linewidth=1.0, zorder=3)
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
                    proxy(r"$\xi_{fit}$: least squares", ls="--"),
                    proxy(r"$\xi_{end}$: from the end state", ls=":")]
        legend(ax, handles, loc="upper left")
    fig.suptitle("Fig. 7: coordination vs packing fraction", fontsize="medium")
    return fig


#: connectivity's ``particles`` option -> the table column of P_c it reads
PC_COLUMNS = {"all": "P_c", "interior": "P_c_interior"}


def connectivity_series(run, table: str, c_values, particles: str = "all"):
    """phi at each connectivity output step and P_c there, over all non-rattlers
    or the interior ones (``particles``: a key of :data:`PC_COLUMNS`).

    Returns phi : ndarray(shape=[k]) and p_c : ndarray(shape=[len(c_values), k]);
    a c absent from a table has P_c = 0.
    """
    if particles not in PC_COLUMNS:
        raise PlotDataError(f"connectivity: particles must be one of {', '.join(PC_COLUMNS)}, "
                            f"got {particles!r}")
    column = PC_COLUMNS[particles]
    tables = run.tables(table, "connectivity", required=("c", column))
    phi = run.phi_at([t.step for t in tables])
    p_c = np.zeros((len(c_values), len(tables)))
    for j, item in enumerate(tables):
        cs = item.table.columns["c"]
        ps = item.table.columns[column]
        for i, c in enumerate(c_values):
            hit = cs == c
            if hit.any():
                p_c[i, j] = ps[hit][0]
    return phi, p_c


@figure("connectivity", paper="Fig. 8",
        summary="P_c vs phi for c = 3..7 from the connectivity tables")
def connectivity(runs, table="connectivity", c_values=(3, 4, 5, 6, 7), particles="all"):
    """Connectivity P_c (fraction of non-rattlers with c contacts) vs phi for
    c = 3..7, from the table files TABLE_NNNNNN.csv (columns c, P_c) of every
    output step, phi taken from thermo.csv at that step. ``particles``:
    "all" (column P_c: every non-rattler, wall contacts counted) or
    "interior" (column P_c_interior: the non-rattlers with no force-bearing
    wall contact).

    Colour: c; line style: run. One panel per particle shape.
    """
    c_values = tuple(int(c) for c in c_values)
    cmap = colormaps["tab10"]
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        for j, (k, run) in enumerate(members):
            phi, p_c = connectivity_series(run, table, c_values, particles)
            order = np.argsort(phi)
            for i, c in enumerate(c_values):
                ax.plot(phi[order], p_c[i, order], color=cmap(i), linestyle=linestyle(j),
                        marker="o", markersize=2.5, linewidth=1.0)
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"$P_c$" if particles == "all" else r"$P_c$, interior particles")
        ax.set_title(title, fontsize="medium")
        handles = [proxy(f"$P_{{{c}}}$", color=cmap(i)) for i, c in enumerate(c_values)]
        if len(members) > 1:
            handles += [proxy(run.label, ls=linestyle(j)) for j, (_, run) in enumerate(members)]
        legend(ax, handles, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle("Fig. 8: particle connectivity vs packing fraction", fontsize="medium")
    return fig
