"""Geometric figures: rearrangement (paper Fig. 5), circularity (Fig. 6a) and
local vs volumetric strain (Fig. 13)."""

from __future__ import annotations

import numpy as np

from deckrun.plots.definitions import paper_local_strain_at_jamming
from deckrun.plots.registry import figure
from deckrun.plots.run_data import PlotDataError
from deckrun.plots.style import (MARKER, finite, group_by_shape, legend, new_figure, note, proxy,
                                 run_color)

#: fraction of the recorded phi range, at its top, over which theta is averaged
#: to estimate the asymptote theta_phi (phi -> phi_max)
THETA_TAIL = 0.2


def theta_asymptote(phi, theta, tail: float = THETA_TAIL) -> float:
    """Mean theta over the top ``tail`` fraction of the recorded phi range
    (the paper's theta_phi, the value as phi -> phi_max). phi, theta: ndarray(shape=[n])."""
    phi, theta = finite(phi, theta)
    if phi.size == 0:
        return float("nan")
    lo = phi.max() - tail * (phi.max() - phi.min())
    return float(theta[phi >= lo].mean())


@figure("rearrangement", paper="Fig. 5",
        summary="mean theta vs phi (Fig. 5 inset) and its asymptote vs mu")
def rearrangement(runs):
    """Mean rearrangement parameter theta = <|angle(v_i, x_c - x_i)|>/pi vs phi
    (Fig. 5 inset), and its asymptote theta_phi vs mu (Fig. 5).

    Left: theta(phi) per run (solid: polygons, dashed: disks, as in the
    paper). Right: theta_phi, the mean theta over the top 20 % of each run's
    phi range, vs the friction mu of run.json / --mu, one line per shape.
    """
    fig, axes = new_figure(1, 2)
    ax, ax_mu = axes[0]
    asymptotes: dict = {}
    for k, run in enumerate(runs):
        phi, theta = finite(*run.series("phi", "theta"))
        ls = "--" if run.n_sides == 0 else "-"
        ax.plot(phi, theta, color=run_color(k), linestyle=ls, marker="o", markersize=2.5,
                linewidth=1.0, label=run.label)
        if run.mu is not None:
            asymptotes.setdefault(run.shape_name, []).append(
                (run.mu, theta_asymptote(phi, theta), run.n_sides == 0))
    ax.set_xlabel(r"$\phi$")
    ax.set_ylabel(r"$\hat\theta$")
    ax.set_title(r"mean rearrangement $\hat\theta(\phi)$", fontsize="medium")
    legend(ax)
    if asymptotes:
        for shape, points in asymptotes.items():
            points.sort()
            mu, value, disk = zip(*points)
            ax_mu.plot(mu, value, color="k", linestyle="--" if disk[0] else "-", marker="o",
                       markersize=4, label=shape)
        legend(ax_mu)
    else:
        note(ax_mu, "friction unknown:\ngive 'mu' in run.json or --mu")
    ax_mu.set_xlabel(r"$\mu$")
    ax_mu.set_ylabel(r"$\hat\theta_\phi$")
    ax_mu.set_title(r"asymptote $\hat\theta_\phi$ vs friction", fontsize="medium")
    fig.suptitle("Fig. 5: particle rearrangement", fontsize="medium")
    return fig


@figure("circularity", paper="Fig. 6a",
        summary="R/R_0 vs phi")
def circularity(runs):
    """Circularity R/R_0 vs phi, R = <4 pi V_i / a_i^2>, R_0 = the first recorded R
    (the jammed state). One panel per particle shape (paper: disks in the inset)."""
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        for k, run in members:
            phi, r = finite(*run.series("phi", "R"))
            r0 = r[0]
            ax.plot(phi, r / r0, color=run_color(k), marker="o", markersize=2.5, linewidth=1.0,
                    label=f"{run.label}: $\\hat R_0$ = {r0:.4f}")
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"$\hat R/\hat R_0$")
        ax.set_title(title, fontsize="medium")
        legend(ax)
    fig.suptitle("Fig. 6a: circularity vs packing fraction", fontsize="medium")
    return fig


#: local_strain's ``strain`` option -> (what it is, legend symbol)
LOCAL_STRAINS = {
    "ours": ("eps_l = <ln(l/l_0)> over the current contacts", r"\varepsilon_\ell"),
    "paper": ("the paper's <ln(l/<d>)> over the current contacts, less its value at jamming",
              r"\varepsilon_\ell^{paper}"),
    "persist": ("<ln(l/l_0)> over the contacts that last from jamming",
                r"\varepsilon_\ell^{persist}"),
}


def local_strain_series(run, strain: str = "ours"):
    """(eps_l, eps_v) of a run, both ndarray(shape=[n]), on the steps where both
    are recorded. ``strain`` (:data:`LOCAL_STRAINS`): "ours" the thermo
    ``eps_l``; "paper" ``eps_l_paper`` less its value at jamming
    (:func:`deckrun.plots.definitions.paper_local_strain_at_jamming`);
    "persist" ``eps_l_persist``. eps_v is ``eps`` (ln(phi/phi_0), current
    areas), or ln(phi/phi_0) of the run's phi (``--phi-from``)."""
    if strain not in LOCAL_STRAINS:
        raise PlotDataError(f"local_strain: strain must be one of {', '.join(LOCAL_STRAINS)}, "
                            f"got {strain!r}")
    column = {"ours": "eps_l", "paper": "eps_l_paper", "persist": "eps_l_persist"}[strain]
    if run.has_column("eps") and run.phi_from == "current":
        eps_l, eps_v = finite(*run.series(column, "eps"))
    else:
        eps_l, phi = finite(*run.series(column, "phi"))
        eps_v = np.log(phi / run.phi_jam)
    if strain == "paper":
        eps_l = eps_l - paper_local_strain_at_jamming(run)
    return eps_l, eps_v


@figure("local_strain", paper="Fig. 13",
        summary="eps_v vs |eps_l| with the line |eps_l| = eps_v/4", jamming=("phi_0",))
def local_strain(runs, eps_max=None, strain="ours"):
    """Volumetric strain eps_v = ln(phi/phi_0) vs local strain |eps_l|
    (negative in compression), with the paper's line |eps_l| = eps_v / 4.

    ``strain`` chooses the local strain: "ours" (default; thermo ``eps_l``,
    <ln(l/l_0)> over the force-bearing pairs, l_0 the distance of the same
    two centres at jamming), "paper" (``eps_l_paper``, the paper's
    <ln(l/<d>)> over them, less its value at jamming) or "persist"
    (``eps_l_persist``, <ln(l/l_0)> over the pairs in contact since
    jamming). eps_v is the ``eps`` column, else ln(phi/phi_jam).
    ``eps_max`` keeps only eps_v <= eps_max (the small-deformation domain
    of the paper's figure). One panel per particle shape.
    """
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    symbol = LOCAL_STRAINS.get(strain, LOCAL_STRAINS["ours"])[1]
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        top = 0.0
        for k, run in members:
            eps_l, eps_v = local_strain_series(run, strain)
            if eps_max is not None:
                keep = eps_v <= float(eps_max)
                eps_l, eps_v = eps_l[keep], eps_v[keep]
            x = np.abs(eps_l)
            if x.size:
                top = max(top, float(x.max()))
            ax.plot(x, eps_v, color=run_color(k), label=run.label, **MARKER)
        line = np.linspace(0.0, top if top > 0 else 1.0, 50)
        ax.plot(line, 4.0 * line, color="k", linestyle="-", linewidth=1.2)
        ax.set_xlabel(f"$|{symbol}|$")
        ax.set_ylabel(r"$\varepsilon_v$")
        ax.set_title(title, fontsize="medium")
        handles, _ = ax.get_legend_handles_labels()
        legend(ax, handles + [proxy(f"$|{symbol}| = \\varepsilon_v/4$")], loc="upper left")
    fig.suptitle("Fig. 13: volumetric vs local strain", fontsize="medium")
    return fig
