"""The paper's definitions beside ours, as values of one run folder.

Where the paper (``shared/paper/soft-pentagons.tex``) defines a quantity
otherwise than the statistic a figure draws by default, a run gives both
(``docs/plots.md``, "The paper's definitions and ours"):

* xi of Z - Z_0 = xi (phi - phi_0)^0.5: the paper's from the end points,
  (Z_max - Z_0)/(phi_max - phi_0)^0.5 with the run's end state
  (``xi_end``), ours a least-squares fit over every sample (``xi_fit``);
* phi on current areas (thermo ``phi``) or undeformed ones (``phi_initial``);
* Z_0 with wall contacts counted once (run.json ``Z_jam``), twice as in the
  paper's Z = 2 N_c / N_p (``Z_Nc_jam``), or not at all (``Z_pp_jam``);
* the local strain: ours <ln(l/l_0)> (thermo ``eps_l``) and the paper's
  <ln(l/<d>)> (``eps_l_paper``), also over the contacts that last from
  jamming (``eps_l_paper_persist``, and ``eps_l_persist`` taken from
  jamming).

:func:`definition_rows` lists them for a run's report page;
:func:`summary_values` gives the sweep summary's columns. Nothing here
draws: no matplotlib.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deckrun.analysis import compaction
from deckrun.plots.run_data import PlotDataError, RunData

#: exponent of Z - Z_0 = xi (phi - phi_0)^a (the paper's a)
EXPONENT = 0.5
#: xi of phi_pe and bulk_modulus: "fit" (ours, the default) or "end" (the paper's)
XI_CHOICES = ("fit", "end")


def run_xi(run: RunData) -> compaction.XiEstimates:
    """xi by both definitions (:func:`deckrun.analysis.compaction.xi_estimates`)
    from the run's (phi, Z) series, phi_0 and Z_0 (its jamming reference;
    phi as the run's ``phi_from``). PlotDataError without Z or a reference."""
    phi, z = run.series("phi", "Z")
    return compaction.xi_estimates(phi, z, run.phi_jam, run.z_jam, EXPONENT)


@dataclass(frozen=True)
class DefinitionRow:
    """One quantity by the paper's definition and by ours.

    quantity : what it is; paper, ours : (name, value) with the value a float
    (NaN: not recorded or undefined); note : how the two differ.
    """

    quantity: str
    paper: tuple
    ours: tuple
    note: str


def _last(run: RunData, name: str) -> float:
    """The last finite value of a scalar column (NaN when not recorded)."""
    if not run.has_column(name):
        return math.nan
    _, values = run.column(name)
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if finite.size else math.nan


def _first(run: RunData, name: str) -> float:
    if not run.has_column(name):
        return math.nan
    _, values = run.column(name)
    finite = values[np.isfinite(values)]
    return float(finite[0]) if finite.size else math.nan


def paper_local_strain_at_jamming(run: RunData) -> float:
    """The paper's local strain <ln(l/<d>)> at jamming: the ``eps_l_paper_jam``
    column (``compute ID local_strain``) when recorded, else the first
    recorded ``eps_l_paper`` (the jammed state when the output starts with
    the soft stage, as in the canonical decks); NaN when neither is."""
    value = _first(run, "eps_l_paper_jam")
    return value if math.isfinite(value) else _first(run, "eps_l_paper")


def _xi_or_nan(run: RunData) -> compaction.XiEstimates | None:
    if not run.has_column("Z") or not run.has_jamming_reference:
        return None
    try:
        return run_xi(run)
    except PlotDataError:
        return None


def definition_rows(run: RunData) -> list[DefinitionRow]:
    """The paper's definitions beside ours for one run (values at its end state
    where a quantity evolves)."""
    nan = math.nan
    xi = _xi_or_nan(run)
    current = RunData(run.folder, meta=run.meta, phi_from="current")
    rows = [
        DefinitionRow("xi of Z - Z_0 = xi (phi - phi_0)^0.5",
                      ("xi_end", xi.end if xi else nan), ("xi_fit", xi.fit if xi else nan),
                      "paper: (Z_max - Z_0)/(phi_max - phi_0)^0.5 from the end state; ours: "
                      "least squares over every sample, Z_0 fixed"),
        DefinitionRow("packing fraction at the end",
                      ("phi_initial", _last(current, "phi_initial")),
                      ("phi", _last(current, "phi")),
                      "phi_initial: undeformed areas over the box (phi_0 V_0 / V); phi: "
                      "current areas (the figures' default)"),
        DefinitionRow("coordination at jamming Z_0, the paper's 2 N_c / N_p",
                      ("Z_Nc_jam", float(run.meta.get("Z_Nc_jam", nan))),
                      ("Z_jam", float(run.meta.get("Z_jam", nan))),
                      "Z_Nc_jam: 2 (N_pp + N_pw) / N_p, a wall contact counted twice (4 at the "
                      "isostatic jamming of frictionless disks); Z_jam: (2 N_pp + N_pw) / N_p, "
                      "the contacts per particle, a wall contact counted once (the figures' Z_0)"),
        DefinitionRow("coordination at jamming Z_0, particle pairs only",
                      ("Z_pp_jam", float(run.meta.get("Z_pp_jam", nan))),
                      ("Z_jam", float(run.meta.get("Z_jam", nan))),
                      "Z_pp_jam: 2 N_pp / N_p, wall contacts left out (where the paper's two "
                      "statements of Z agree); Z_jam as above"),
        DefinitionRow("local strain at the end, from jamming",
                      ("eps_l_paper - its value at jamming",
                       _last(run, "eps_l_paper") - paper_local_strain_at_jamming(run)),
                      ("eps_l", _last(run, "eps_l")),
                      "paper: <ln(l/<d>)> over the current contacts; ours: <ln(l/l_0)>, l_0 "
                      "the same two centres' distance at jamming"),
        DefinitionRow("local strain at the end, contacts since jamming",
                      ("eps_l_persist", _last(run, "eps_l_persist")),
                      ("eps_l", _last(run, "eps_l")),
                      "eps_l_persist: <ln(l/l_0)> over the contacts that last from jamming "
                      "(the paper's form less its jamming value on them)"),
    ]
    return rows


#: the sweep summary's columns from a case folder (:func:`summary_values`)
SUMMARY_COLUMNS = ("xi_end", "xi_fit")


def summary_values(folder) -> dict:
    """``xi_end``, ``xi_fit`` of a case folder (NaN when it lacks Z or a jamming
    reference, or is no run folder)."""
    nan = {name: math.nan for name in SUMMARY_COLUMNS}
    try:
        xi = _xi_or_nan(RunData(folder))
    except (PlotDataError, OSError, UnicodeDecodeError):    # a case killed early
        return nan
    if xi is None:
        return nan
    return {"xi_end": xi.end, "xi_fit": xi.fit}
