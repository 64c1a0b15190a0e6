"""Force and stress transmission figures: normal-force PDF (paper Fig. 10),
participation number Gamma (Fig. 11) and particle-stress PDF and SD (Fig. 12)."""

from __future__ import annotations

import numpy as np

from deckrun.plots.registry import figure
from deckrun.plots.run_data import PlotDataError, select_tables
from deckrun.plots.style import (finite, group_by_shape, legend, linestyle, new_figure, note,
                                 phi_color, phi_colorbar, phi_norm, positive, proxy, run_color)


def pdf_curve(table, folder=None):
    """(x, pdf, width) of one PDF table file: bin centres (bin_centre, else the
    midpoints of bin_left/bin_right), densities and bin widths, ndarray(shape=[bins])."""
    pdf = table.column("pdf", folder)
    if table.has("bin_left") and table.has("bin_right"):
        left, right = table.columns["bin_left"], table.columns["bin_right"]
        x = table.columns["bin_centre"] if table.has("bin_centre") else 0.5 * (left + right)
        width = right - left
    else:
        x = table.column("bin_centre", folder)
        width = np.gradient(x) if x.size > 1 else np.ones_like(x)
    return x, pdf, width


def relative_sd_from_pdf(x, pdf, width) -> float:
    """SD / mean of a distribution given as a histogram (bin centres x, density pdf,
    bin widths width; all ndarray(shape=[bins])): the estimate used when no
    ``SD_rel`` column was recorded."""
    x, pdf, width = finite(x, pdf, width)
    mass = pdf * width
    total = mass.sum()
    if total <= 0:
        return float("nan")
    mean = (mass * x).sum() / total
    var = (mass * (x - mean) ** 2).sum() / total
    return float(np.sqrt(var) / mean) if mean != 0 else float("nan")


def _pdf_curves(runs, table, style, steps, phi, max_curves):
    """[(run index, run, [(phi, x, pdf, width), ...]), ...] for the chosen steps."""
    out = []
    for k, run in enumerate(runs):
        tables = run.tables(table, style, required=("pdf",))
        chosen = select_tables(run, tables, steps, phi, max_curves)
        phis = run.phi_at([t.step for t in chosen])
        curves = [(float(p), *pdf_curve(t.table, run.folder)) for p, t in zip(phis, chosen)]
        out.append((k, run, curves))
    return out


def _draw_pdfs(fig, axes_scales, curves_by_run, xlabel):
    """Draw PDF curves (colour: phi, line style: run) on each (axes, xlog, ylog)."""
    norm = phi_norm([c[0] for _, _, curves in curves_by_run for c in curves])
    for j, (_, run, curves) in enumerate(curves_by_run):
        for phi, x, pdf, _ in curves:
            for ax, xlog, ylog in axes_scales:
                xs, ys = x, pdf
                if xlog and ylog:
                    xs, ys = positive(x, pdf)
                elif ylog:
                    keep = np.isfinite(pdf) & (pdf > 0) & np.isfinite(x)
                    xs, ys = x[keep], pdf[keep]
                ax.plot(xs, ys, color=phi_color(norm, phi), linestyle=linestyle(j),
                        marker="o", markersize=2.0, linewidth=1.0)
    for ax, xlog, ylog in axes_scales:
        if xlog:
            ax.set_xscale("log")
        if ylog:
            ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("PDF")
    handles = [proxy(run.label, ls=linestyle(j)) for j, (_, run, _) in enumerate(curves_by_run)]
    legend(axes_scales[0][0], handles, loc="upper right")
    return norm


@figure("force_pdf", paper="Fig. 10",
        summary="PDF of f_n/<f_n> at several steps, log-lin and log-log")
def force_pdf(runs, table="force_pdf", steps=None, phi=None, max_curves=5):
    """PDF of the normal forces f_n/<f_n> at several output steps, log-lin and
    log-log, from the table files TABLE_NNNNNN.csv (bin_left, bin_right,
    bin_centre, count, pdf).

    Steps: ``steps`` (list of output steps), else the steps nearest each
    target ``phi``, else up to ``max_curves`` evenly spaced. Colour: phi at
    the step (colour bar); line style: run.
    """
    fig, axes = new_figure(1, 2)
    ax_lin, ax_log = axes[0]
    curves = _pdf_curves(runs, table, "force_pdf", steps, phi, max_curves)
    norm = _draw_pdfs(fig, [(ax_lin, False, True), (ax_log, True, True)], curves,
                      r"$f_n/\langle f_n\rangle$")
    ax_lin.set_title("(a) log-lin", fontsize="medium")
    ax_log.set_title("(b) log-log", fontsize="medium")
    phi_colorbar(fig, axes, norm)
    fig.suptitle("Fig. 10: normal force distribution", fontsize="medium")
    return fig


@figure("gamma", paper="Fig. 11",
        summary="participation number Gamma vs phi")
def gamma(runs):
    """Participation number Gamma = <f>^2/<f^2> of the normal forces vs phi
    (column ``gamma``). One panel per particle shape."""
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        for k, run in members:
            phi, g = finite(*run.series("phi", "gamma"))
            ax.plot(phi, g, color=run_color(k), marker="o", markersize=2.5, linewidth=1.0,
                    label=run.label)
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"$\Gamma$")
        ax.set_title(title, fontsize="medium")
        legend(ax)
    fig.suptitle("Fig. 11: participation number vs packing fraction", fontsize="medium")
    return fig


def stress_sd_series(run, table: str):
    """(phi, SD/<P_i>, source): column SD_rel joined to phi when recorded, else
    estimated from every PDF table file (source 'histogram')."""
    if run.has_column("SD_rel"):
        phi, sd = finite(*run.series("phi", "SD_rel"))
        return phi, sd, "SD_rel"
    tables = run.tables(table, "particle_stress", required=("pdf",))
    phi = run.phi_at([t.step for t in tables])
    sd = np.array([relative_sd_from_pdf(*pdf_curve(t.table, run.folder)) for t in tables])
    return phi, sd, "histogram"


@figure("particle_stress", paper="Fig. 12",
        summary="PDF of P_i/<P_i> at several steps; SD/<P_i> vs phi")
def particle_stress(runs, table="particle_stress", steps=None, phi=None, max_curves=5,
                    pdf_of="all"):
    """(a) PDF of the particle stress P_i/<P_i> at several output steps (table
    files TABLE_NNNNNN.csv of 'compute ID particle_stress'), colour: phi;
    (b) its relative standard deviation SD/<P_i> vs phi, one panel per shape:
    the ``SD_rel`` column ('compute ID particle_stress output summary')
    when recorded, else estimated from the PDF tables of every step.

    Step selection as in force_pdf. ``pdf_of``: "all" runs in (a), or
    "first": the first run's only (the paper's Fig. 12a shows one case, (b)
    every friction).
    """
    if pdf_of not in ("all", "first"):
        raise PlotDataError(f"particle_stress: pdf_of must be 'all' or 'first', got {pdf_of!r}")
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, 1 + len(groups))
    ax_pdf = axes[0, 0]
    with_tables = []
    for run in runs[:1] if pdf_of == "first" else runs:
        try:
            run.tables(table, "particle_stress", required=("pdf",))
            with_tables.append(run)
        except PlotDataError as err:
            if not run.has_column("SD_rel"):
                raise PlotDataError(f"{err}; or record SD_rel ('compute ID particle_stress "
                                    f"output summary')") from None
    if with_tables:
        curves = _pdf_curves(with_tables, table, "particle_stress", steps, phi,
                             max_curves)
        norm = _draw_pdfs(fig, [(ax_pdf, False, False)], curves, r"$P_i/\langle P_i\rangle$")
        phi_colorbar(fig, ax_pdf, norm)
    else:
        note(ax_pdf, f"no {table}_NNNNNN.csv tables")
        ax_pdf.set_xlabel(r"$P_i/\langle P_i\rangle$")
        ax_pdf.set_ylabel("PDF")
    title = "(a) particle stress PDF" + (f", {runs[0].shape_name} {runs[0].label}"
                                         if pdf_of == "first" else "")
    ax_pdf.set_title(title, fontsize="medium")
    for col, (title, members) in enumerate(groups, start=1):
        ax = axes[0, col]
        for k, run in members:
            phi_s, sd, source = stress_sd_series(run, table)
            suffix = " (from histograms)" if source == "histogram" else ""
            ax.plot(phi_s, sd, color=run_color(k), marker="o", markersize=2.5, linewidth=1.0,
                    label=run.label + suffix)
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"SD$/\langle P_i\rangle$")
        ax.set_title(f"(b) {title}", fontsize="medium")
        legend(ax)
    fig.suptitle("Fig. 12: particle stress distribution", fontsize="medium")
    return fig
