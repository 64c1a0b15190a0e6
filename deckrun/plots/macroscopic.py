"""Macroscopic compaction figures: phi(P/E) (paper Fig. 2) and K/E(phi) (Fig. 3).

Both overlay the corrected compaction model of REFERENCE.md §A
(deckrun.analysis.compaction) on each run: phi_max is fitted to the run's
(phi, P/E) series; Z_0 is run.json's ``Z_jam`` or the first recorded Z; xi
comes from the run's Z(phi) with the exponent 0.5 when Z is recorded, by
the figure's option ``xi``: ``"fit"`` (ours, the default: least squares
over every sample, Z_0 fixed) or ``"end"`` (the paper's definition,
(Z_max - Z_0)/(phi_max - phi_0)^0.5 from the run's end state); without Z,
Z_0 = 4 and xi = 5.1, the paper's values. phi_0 is the run's ``phi_jam``;
c(n_s) needs ``n_sides``.

A fit that does not describe its run is drawn as failed: a PlotWarning
says so, the legend and a red note in the panel say "fit failed" and why.
It fails when phi_max ends at a bound of its search (at the upper bound:
the data rise too slowly for any asymptote, as on a run without a jamming
stage; at the lower bound: the model diverges at the last sample; no model
curve is drawn, there is no optimum to draw), when phi_max exceeds 1, and,
for a run whose ``model_scatter`` holds the seed spread of its case
(:class:`deckrun.plots.model_spread.SeedScatter`), when either curve misses
the data by more than that spread (:func:`deckrun.plots.model_spread.judge_fit`;
the note gives the level, data - model and its t). The last two keep their
model curve, dotted, so that the reader sees how it fails.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from deckrun.analysis import compaction
from deckrun.plots.definitions import XI_CHOICES, run_xi
from deckrun.plots.model_spread import ModelJudgement, curve_samples, judge_fit
from deckrun.plots.registry import figure
from deckrun.plots.run_data import PlotDataError, PlotWarning, RunData
from deckrun.plots.style import (MARKER, finite, group_by_shape, legend, new_figure, positive,
                                 proxy, run_color)

XI_PAPER = 5.1
Z_JAM_PAPER = 4.0
EXPONENT = 0.5


@dataclass(frozen=True)
class RunCompaction:
    """A run's compaction series and its model.

    phi, pe : ndarray(shape=[n])  packing fraction and P/E (dimensionless), by step
    fit : compaction.CompactionFit (phi_max, phi_jam, n_sides, z_jam, xi, exponent, rms)
    xi_source : str  where xi comes from: "fit" or "end" (the run's Z(phi), see
                     the module docstring), "paper" (5.1, assumed: no Z(phi) to use)
    judgement : model_spread.ModelJudgement or None  the fit's curves against the
                     seed spread of the run's case (None: no spread to judge by, or
                     the fit failed already)
    """

    phi: np.ndarray
    pe: np.ndarray
    fit: compaction.CompactionFit
    xi_source: str
    judgement: ModelJudgement | None = None

    @property
    def miss(self):
        """The level (model_spread.LevelCheck) at which the fit misses the data
        by more than the seed spread, None when it does not or was not judged."""
        return None if self.judgement is None else self.judgement.miss

    @property
    def failed(self) -> bool:
        """True when the fit failed (:attr:`CompactionFit.failed`) or misses
        the data by more than the seed spread."""
        return self.fit.failed or self.miss is not None

    @property
    def xi_fitted(self) -> bool:
        """True when xi comes from the run's Z(phi), False for the paper's 5.1."""
        return self.xi_source != "paper"


def run_compaction(run: RunData, figure_name: str, xi: str = "fit") -> RunCompaction:
    """Fit the compaction model to one run (see the module docstring); ``xi``:
    "fit" or "end", which estimate of xi the model takes."""
    if xi not in XI_CHOICES:
        raise PlotDataError(f"{figure_name}: xi must be one of {', '.join(XI_CHOICES)}, got "
                            f"{xi!r}")
    n_sides = run.require_n_sides(figure_name)
    phi, pe = finite(*run.series("phi", "PE"))
    phi_jam = run.phi_jam
    source = "paper"
    if run.has_column("Z"):
        z_jam = run.z_jam
        phi_z, _ = finite(*run.series("phi", "Z"))
        if np.count_nonzero(phi_z > phi_jam) >= 2:
            estimates = run_xi(run)
            value = estimates.fit if xi == "fit" else estimates.end
            if np.isfinite(value):
                source = xi
        if source == "paper":
            value = XI_PAPER
    else:
        z_jam = float(run.meta.get("Z_jam", Z_JAM_PAPER))
        value = XI_PAPER
    xi_value = float(value)
    if not np.any(phi > phi_jam):
        raise PlotDataError(f"run folder '{run.folder}': no recorded phi above phi_jam = "
                            f"{phi_jam:g}; the compaction model cannot be fitted")
    try:
        fit = compaction.fit_phi_max(phi, pe, phi_jam, n_sides, z_jam, xi_value, EXPONENT,
                                     phi_max_upper=phi_max_bound(phi))
    except ValueError as err:
        raise PlotDataError(f"run folder '{run.folder}': cannot fit phi_max ({err})") from None
    comp = RunCompaction(phi, pe, fit, source, _judge(run, fit, phi, pe))
    if comp.failed:
        warnings.warn(PlotWarning(
            f"{figure_name}: run folder '{run.folder}': {fit_failure(comp)} -- the compaction "
            f"model does not describe this run (drawn as failed"
            f"{', its model dotted' if comp.fit.at_bound is None else ', no model curve'})"),
            stacklevel=2)
    return comp


def _judge(run: RunData, fit, phi, pe) -> ModelJudgement | None:
    """The fit against the seed spread of the run's case (None: the fit failed
    already, or the run has no spread for its case or no particle count)."""
    scatter = run.model_scatter
    n_run = int(run.meta.get("n_particles") or 0)
    if fit.failed or scatter is None or n_run <= 0:
        return None
    case = scatter.case(run.shape_name)
    if case is None:
        return None
    return judge_fit(fit, curve_samples(phi, pe), case, scatter.n_particles, n_run)


def fit_failure(comp: RunCompaction) -> str:
    """'fit failed: phi_max at bound 1.5' (upper), '... at bound max(phi) = 0.86'
    (lower), 'fit failed: phi_max = 1.0228 > 1' (unphysical) or 'fit failed:
    misses phi by -0.0123 at P/E 0.1 (t -5.2 against the seed spread)'."""
    fit = comp.fit
    if comp.miss is not None:                 # judged only when the fit did not fail
        return f"fit failed: {comp.miss.describe()}"
    if fit.unphysical:
        return f"fit failed: phi_max = {fit.phi_max:.4f} > {compaction.PHI_MAX_PHYSICAL:g}"
    if fit.at_bound == "upper":
        return f"fit failed: phi_max at bound {fit.phi_max_upper:g}"
    return f"fit failed: phi_max at bound max(phi) = {fit.phi_max_lower:.4g}"


def mark_failed_fits(ax, failures, corner: str = "upper left") -> None:
    """A red note in a corner of the panel ("upper left" or "lower right") listing
    the runs whose fit failed ([(label, text)])."""
    if failures:
        x, y, ha, va = (0.03, 0.97, "left", "top") if corner == "upper left" else \
            (0.97, 0.03, "right", "bottom")
        ax.text(x, y, "\n".join(f"{label}: {text}" for label, text in failures),
                transform=ax.transAxes, ha=ha, va=va, fontsize="small", color="tab:red",
                bbox=dict(facecolor="white", edgecolor="tab:red", alpha=0.85))


def phi_max_bound(phi) -> float:
    """Upper bound of the phi_max search for a recorded phi series (ndarray(shape=[n]))."""
    return max(1.5, float(np.nanmax(phi)) + 0.5)


def xi_label(comp: RunCompaction) -> str:
    """'xi_fit = 4.14', 'xi_end = 4.50' or 'xi = 5.1 assumed': the xi of the model."""
    if comp.xi_source == "paper":
        return f"$\\xi$ = {XI_PAPER} assumed"
    return f"$\\xi_{{{comp.xi_source}}}$ = {comp.fit.xi:.2f}"


def phi_max_label(comp: RunCompaction) -> str:
    """'phi_max = 0.9749', or 'fit failed' (the reason is in the panel's note,
    :func:`failure_note`)."""
    if comp.failed:
        return "fit failed"
    return f"$\\phi_{{max}}$ = {comp.fit.phi_max:.4f}"


def failure_note(comp: RunCompaction) -> str:
    """The panel's note of a failed fit: :func:`fit_failure` in the figure's
    symbols, a miss without 'against the seed spread' (the caption says it)."""
    text = fit_failure(comp) if comp.miss is None else \
        f"fit failed: {comp.miss.describe(short=True)}"
    return text.replace("phi_max", "$\\phi_{max}$").replace("misses phi", "misses $\\phi$")


def draws_failed_model(comp: RunCompaction) -> bool:
    """True for a failed fit whose optimum lies inside its search (phi_max
    above 1, or curves outside the seed spread): drawn dotted."""
    return comp.failed and comp.fit.at_bound is None


def model_phi_grid(fit: compaction.CompactionFit, n: int = 400) -> np.ndarray:
    """phi from phi_0 towards phi_max, dense at both ends: ndarray(shape=[n])."""
    t = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))
    return fit.phi_jam + (fit.phi_max - fit.phi_jam) * t * (1.0 - 1e-6)


@figure("phi_pe", paper="Fig. 2",
        summary="phi vs P/E, lin and log, with Eq. Pgsd (dashed) and fitted Eq. Pglobal (solid)",
        jamming=("phi_0", "Z_0"))
def phi_pe(runs, xi="fit"):
    """Packing fraction phi vs reduced pressure P/E, lin-lin and log-lin.

    Markers: the runs. Solid: the compaction model (corrected Eq. Pglobal)
    with phi_max fitted to each run, xi by ``xi`` ("fit": ours, least
    squares; "end": the paper's, from the end points; the legend names it).
    Dashed: the small-deformation limit P_sd/E = phi ln(phi/phi_0)/c(n_s)
    (Eq. Pgsd). One row per particle shape.
    """
    groups = group_by_shape(runs)
    fig, axes = new_figure(len(groups), 2)
    for row, (title, members) in enumerate(groups):
        ax_lin, ax_log = axes[row]
        failures, comps = [], []
        for k, run in members:
            c = run_color(k)
            comp = run_compaction(run, "phi_pe", xi)
            comps.append(comp)
            fit = comp.fit
            label = f"{run.label}: {phi_max_label(comp)}, {xi_label(comp)}"
            limit = 1.05 * float(np.nanmax(comp.pe))
            if comp.failed:
                failures.append((run.label, failure_note(comp)))
            if comp.failed and not draws_failed_model(comp):
                grid = p_model = np.empty(0)
            else:
                grid = model_phi_grid(fit)
                p_model = compaction.pressure_model(grid, fit.phi_jam, fit.phi_max, fit.n_sides,
                                                    fit.z_jam, fit.xi, fit.exponent)
            keep = np.isfinite(p_model) & (p_model <= limit)
            sd_grid = np.linspace(fit.phi_jam, float(comp.phi.max()), 200)
            p_sd = compaction.pressure_small_deformation(sd_grid, fit.phi_jam, fit.n_sides)
            keep_sd = p_sd <= limit
            # on the log axis the curves start at half the smallest recorded P/E
            # (they reach P/E = 0 only at phi_0)
            floor = 0.5 * float(np.min(positive(comp.pe)[0], initial=np.inf))
            for ax, log in ((ax_lin, False), (ax_log, True)):
                x, y = positive(comp.pe, comp.phi) if log else (comp.pe, comp.phi)
                ax.plot(x, y, color=c, label=label, **MARKER)
                curves = [(p_sd[keep_sd], sd_grid[keep_sd], "--", 1.0)]
                if grid.size:
                    curves.insert(0, (p_model[keep], grid[keep],
                                      ":" if comp.failed else "-", 1.4))
                for px, py, ls, lw in curves:
                    if log:
                        px, py = positive(px, py)
                        px, py = px[px >= floor], py[px >= floor]
                    ax.plot(px, py, color=c, linestyle=ls, linewidth=lw)
        for ax, scale in ((ax_lin, "lin-lin"), (ax_log, "log-lin")):
            ax.set_xlabel(r"$P/E$")
            ax.set_ylabel(r"$\phi$")
            ax.set_title(f"{title}, {scale}", fontsize="medium")
        ax_log.set_xscale("log")
        mark_failed_fits(ax_log, failures)
        ax_lin.set_xlim(left=0.0)
        ax_lin.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
        handles, _ = ax_lin.get_legend_handles_labels()
        if len(failures) < len(members):          # some model curve is drawn
            handles.append(proxy("model, Eq. Pglobal (fitted $\\phi_{max}$)"))
        if any(draws_failed_model(c) for c in comps):
            handles.append(proxy("model of a failed fit", ls=":"))
        handles.append(proxy("small deformation, Eq. Pgsd", ls="--"))
        legend(ax_lin, handles, loc="lower right")
    fig.suptitle(r"Fig. 2: packing fraction vs reduced pressure", fontsize="medium")
    return fig


@figure("bulk_modulus", paper="Fig. 3",
        summary="K/E vs phi from the (phi, P/E) series, with Eq. Kglobal",
        jamming=("phi_0", "Z_0"))
def bulk_modulus(runs, window=7, xi="fit"):
    """Bulk modulus K/E = phi d(P/E)/dphi vs phi, with the model (corrected Eq. Kglobal).

    Markers: K/E from each run's (phi, P/E) series by local least-squares
    slopes (deckrun.analysis.compaction.bulk_modulus, ``window`` samples).
    Solid: the model with phi_max and xi (option ``xi``) as in phi_pe. Log
    K axis. One panel per particle shape.
    """
    groups = group_by_shape(runs)
    fig, axes = new_figure(1, len(groups))
    for col, (title, members) in enumerate(groups):
        ax = axes[0, col]
        failures, comps = [], []
        for k, run in members:
            c = run_color(k)
            comp = run_compaction(run, "bulk_modulus", xi)
            comps.append(comp)
            fit = comp.fit
            phi_u, _, k_e = compaction.bulk_modulus(comp.phi, comp.pe, window=int(window))
            x, y = positive(phi_u, k_e)
            ax.plot(x, y, color=c, label=f"{run.label}: {phi_max_label(comp)}, {xi_label(comp)}",
                    **MARKER)
            if comp.failed:
                failures.append((run.label, failure_note(comp)))
                if not draws_failed_model(comp):
                    continue
            top = min(float(comp.phi.max()), fit.phi_max - 1e-6 * (fit.phi_max - fit.phi_jam))
            grid = np.linspace(fit.phi_jam, top, 300)
            k_model = compaction.bulk_modulus_model(grid, fit.phi_jam, fit.phi_max, fit.n_sides,
                                                    fit.z_jam, fit.xi, fit.exponent)
            ax.plot(*positive(grid, k_model), color=c, linestyle=":" if comp.failed else "-",
                    linewidth=1.4)
        ax.set_yscale("log")
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(r"$K/E$")
        ax.set_title(title, fontsize="medium")
        handles, _ = ax.get_legend_handles_labels()
        if len(failures) < len(members):
            handles.append(proxy("model, Eq. Kglobal"))
        if any(draws_failed_model(c) for c in comps):
            handles.append(proxy("model of a failed fit", ls=":"))
        legend(ax, handles, loc="upper left")
        mark_failed_fits(ax, failures, corner="lower right")
    fig.suptitle("Fig. 3: bulk modulus vs packing fraction", fontsize="medium")
    return fig
