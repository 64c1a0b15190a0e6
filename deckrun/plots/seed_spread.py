"""The seed spread of a study, and the paper's trends judged against it.

A seed study is the study deck run for several seeds of the packing
(``-var seed 2026 2027 2028``, usually at a smaller N): one case folder per
(shape, mu, seed). :func:`seed_tables_markdown` groups its cases by shape
and friction and writes

* the mean and standard deviation over the seeds of the quantities the
  paper's claims rest on (:data:`QUANTITIES`, read by
  :func:`deckrun.plots.study_page.case_values`);
* each trend in mu (every step to the next friction, and over the whole
  frictional range: :func:`mu_steps`) as the difference of the seed means
  with Welch's t, and the same step in a single-seed study at a larger N
  judged against the seed spread scaled to that N as 1/sqrt(N) (a bulk
  average over N particles; an assumption, stated with the table): one
  table each, a row per shape and quantity, a column per step.

A difference counts as resolved when its |t| exceeds the two-sided 95 %
quantile of Student's t (Welch's degrees of freedom for the seed means;
those of the two seed spreads for a single-seed difference).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import stats

from deckrun.plots.markdown_tables import table as _table
from deckrun.plots.run_data import PlotDataError

#: (column title, CaseValues -> value, decimals) of the spread table
QUANTITIES: tuple[tuple[str, Callable, int], ...] = (
    ("phi_0", lambda v: v.phi_jam, 4),
    ("Z_0", lambda v: v.z_jam, 2),
    ("Z_0 (2 N_c / N_p)", lambda v: v.z_nc_jam, 2),
    ("phi at P/E 0.3", lambda v: v.end["phi"], 4),
    ("Z at P/E 0.3", lambda v: v.end["Z"], 2),
    ("Gamma at phi 0.95", lambda v: v.at_phi[0.95]["gamma"], 3),
    ("SD(P_i)/<P_i> at phi 0.95", lambda v: v.at_phi[0.95]["SD"], 3),
    ("xi_end", lambda v: v.xi_end, 2),
    ("phi_max where K diverges", lambda v: v.phi_max_modulus, 4),
    ("P / P_sd at P/E 1e-3", lambda v: v.p_over_psd[1e-3], 2),
    ("theta asymptote", lambda v: v.theta_inf, 2),
    ("R/R_0 peak", lambda v: v.r_peak, 4),
)
#: two-sided level of the resolved/not-resolved call
CONFIDENCE = 0.95


@dataclass
class Spread:
    """Mean, sample standard deviation (ddof 1) and count of one quantity
    over the seeds of one case; NaN where fewer than two seeds have it."""

    mean: float
    sd: float
    n: int

    @classmethod
    def of(cls, values) -> "Spread":
        x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
        if x.size == 0:
            return cls(math.nan, math.nan, 0)
        sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
        return cls(float(np.mean(x)), sd, int(x.size))


def group_cases(values) -> dict[tuple[str, float], list]:
    """CaseValues grouped by (shape, mu), each group in the order given."""
    groups: dict[tuple[str, float], list] = defaultdict(list)
    for v in values:
        groups[(v.shape, v.mu)].append(v)
    return dict(groups)


def welch(a: Spread, b: Spread) -> tuple[float, float]:
    """(t, degrees of freedom) of Welch's test for mean b - mean a; NaN
    without two seeds on each side."""
    if a.n < 2 or b.n < 2 or not (math.isfinite(a.sd) and math.isfinite(b.sd)):
        return math.nan, math.nan
    va, vb = a.sd ** 2 / a.n, b.sd ** 2 / b.n
    se = math.sqrt(va + vb)
    if se == 0.0:
        return math.nan, math.nan
    dof = (va + vb) ** 2 / (va ** 2 / (a.n - 1) + vb ** 2 / (b.n - 1))
    return (b.mean - a.mean) / se, dof


def single_seed_t(delta: float, a: Spread, b: Spread, n_seeds: int,
                  n_single: int) -> tuple[float, float]:
    """(t, degrees of freedom) of a difference ``delta`` between two
    single-seed runs of N = ``n_single`` particles, against the seed
    spreads a, b measured at N = ``n_seeds`` and scaled by
    sqrt(n_seeds / n_single)."""
    if a.n < 2 or b.n < 2 or not math.isfinite(delta):
        return math.nan, math.nan
    se = math.sqrt((a.sd ** 2 + b.sd ** 2) * n_seeds / n_single)
    if se == 0.0:
        return math.nan, math.nan
    return delta / se, float(a.n + b.n - 2)


def resolved(t: float, dof: float) -> str:
    """'yes' when |t| exceeds Student's two-sided :data:`CONFIDENCE`
    quantile at ``dof``, 'no' when not, '-' when t is unknown."""
    if not (math.isfinite(t) and math.isfinite(dof)) or dof <= 0:
        return "-"
    return "yes" if abs(t) > stats.t.ppf(0.5 + CONFIDENCE / 2, dof) else "no"


def plus_minus(s: Spread, digits: int) -> str:
    """'mean ± sd' with ``digits`` decimals; the mean alone without an sd, '-' without a mean."""
    if not math.isfinite(s.mean):
        return "-"
    if not math.isfinite(s.sd):
        return f"{s.mean:.{digits}f}"
    return f"{s.mean:.{digits}f} ± {s.sd:.{digits}f}"


def _n_particles(values) -> int:
    ns = {v.n_particles for v in values if v.n_particles}
    if len(ns) != 1:
        raise PlotDataError(f"the cases hold {len(ns)} particle counts ({sorted(ns)}): "
                            "a seed study compares one N")
    return ns.pop()


def mu_steps(mus) -> list[tuple[float, float]]:
    """The steps in mu the trends are judged on, for the sorted frictions
    ``mus``: each step to the next friction, and with more than three
    frictions also the whole frictional range (the second to the last)."""
    steps = list(zip(mus[:-1], mus[1:]))
    if len(mus) > 3:
        steps.append((mus[1], mus[-1]))
    return steps


def step_cell(delta: float, t: float, dof: float, digits: int) -> str:
    """'+0.12 (+3.4), yes': a difference, its t and whether it is resolved; '-' without t."""
    if not math.isfinite(t):
        return "-"
    return f"{delta:+.{digits}f} ({t:+.1f}), {resolved(t, dof)}"


def seed_tables_markdown(seed_values, single_values=()) -> str:
    """The spread and trend tables (see the module docstring) as Markdown.

    seed_values : CaseValues of the seed study (several seeds per shape and mu).
    single_values : CaseValues of a single-seed study of the same cases at
        a larger N (the page's main study), whose steps in mu are judged
        against the scaled spread; () leaves those columns out.
    """
    groups = group_cases(seed_values)
    if not groups:
        raise PlotDataError("the seed study holds no case")
    n_seeds_n = _n_particles(seed_values)
    seeds = sorted({v.seed for v in seed_values if v.seed is not None})
    single = {(v.shape, v.mu): v for v in single_values}
    n_single = _n_particles(single_values) if single else 0
    spread = {key: {title: Spread.of(get(v) for v in group) for title, get, _ in QUANTITIES}
              for key, group in groups.items()}
    shapes = list(dict.fromkeys(v.shape for v in seed_values))     # in the order given
    seed_list = ", ".join(str(s) for s in seeds)
    out = [f"#### The seed spread: N = {n_seeds_n}, seeds {seed_list}", "",
           "Mean ± standard deviation over the seeds of each case.", ""]
    for title_range in (QUANTITIES[:6], QUANTITIES[6:]):
        out += _table(["case", "seeds"] + [t for t, _, _ in title_range],
                      [[f"{shape}, mu {mu:g}", str(len(groups[(shape, mu)]))]
                       + [plus_minus(spread[(shape, mu)][t], d) for t, _, d in title_range]
                       for shape, mu in sorted(groups, key=lambda k: (shapes.index(k[0]), k[1]))])
        out.append("")
    out += [f"#### Trends in mu against the seed spread ({CONFIDENCE:.0%}, two-sided)", "",
            "Each cell: the step's difference (its t), and whether it is resolved.", ""]
    shape_steps = {shape: mu_steps(sorted(mu for s, mu in groups if s == shape))
                   for shape in shapes}
    all_steps = list(dict.fromkeys(step for shape in shapes for step in shape_steps[shape]))
    seed_rows, single_rows = [], []
    for shape in shapes:
        for title, get, digits in QUANTITIES:
            seed_cells, single_cells = {}, {}
            for lo, hi in shape_steps[shape]:
                a, b = spread[(shape, lo)][title], spread[(shape, hi)][title]
                t, dof = welch(a, b)
                seed_cells[(lo, hi)] = step_cell(b.mean - a.mean, t, dof, digits)
                va, vb = single.get((shape, lo)), single.get((shape, hi))
                delta = get(vb) - get(va) if va is not None and vb is not None else math.nan
                t1, dof1 = single_seed_t(delta, a, b, n_seeds_n, n_single)
                single_cells[(lo, hi)] = step_cell(delta, t1, dof1, digits)
            if shape_steps[shape]:
                seed_rows.append([shape, title] + [seed_cells.get(k, "-") for k in all_steps])
                single_rows.append([shape, title] + [single_cells.get(k, "-") for k in all_steps])
    header = ["shape", "quantity"] + [f"{lo:g} -> {hi:g}" for lo, hi in all_steps]
    out += [f"N = {n_seeds_n}, {len(seeds)} seeds: the difference of the seed means "
            "(Welch's t).", ""]
    out += _table(header, seed_rows)
    if single:
        out += ["", f"N = {n_single}, one seed: the difference, judged against the "
                f"N = {n_seeds_n} spread scaled by sqrt({n_seeds_n} / {n_single}) (a bulk "
                "average over N particles; the wall layer's share also falls with N).", ""]
        out += _table(header, single_rows)
    return "\n".join(out) + "\n"
