"""The compaction model judged against the seed spread of the data.

A fit of the compaction model (:func:`deckrun.plots.macroscopic.run_compaction`)
describes a run only if its curves stay within the run's seed-to-seed
scatter. Two curves are checked, each at a few reduced pressures that every
case of a compaction to P/E = 0.3 reaches:

* phi(P/E), paper Fig. 2: the run's phi where it first reaches each P/E of
  :data:`PHI_CHECK_PE` against the model's phi at that P/E;
* K/E(phi), paper Fig. 3: ln K/E of the run (the local slopes of
  :func:`deckrun.analysis.compaction.bulk_modulus`) where it first reaches
  each P/E of :data:`K_CHECK_PE`, against ln K/E of the model at the same
  phi (so that a miss in phi is not counted twice).

The yardstick is the standard deviation of the same quantity over the seeds
of a seed study, pooled over the frictions of the run's shape
(:class:`SeedScatter` says why), scaled to the run's N as sqrt(N_seeds / N)
(a bulk average over N particles; the same assumption as the trend tables
of :mod:`deckrun.plots.seed_spread`). A level misses when data - model is
resolved against that spread by the page's one test
(:func:`deckrun.plots.seed_spread.resolved`: Student's t, two-sided 95 %,
the pooled spread's degrees of freedom), and a fit that misses at any level
is reported and drawn as failed, with that level, the difference and its
t. Fig. 3's curve is the paper's Kglobal, which drops terms of phi
d(P/E)/dphi: on data that follow the fitted P/E exactly it lies 0.09-0.16
below in ln K/E (phi_0 0.80, phi_max 0.99), so a miss in K can be that
approximation rather than the P/E model. Each level is a separate test:
with the seven levels a fit that describes its run is called a miss
somewhat more often than one time in twenty; the t printed with each miss
says by how much it was exceeded.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from deckrun.analysis import compaction
from deckrun.plots.seed_spread import resolved
from deckrun.plots.style import finite, first_crossing

#: reduced pressures at which the model's phi(P/E) is compared with the run's
PHI_CHECK_PE = (1e-3, 1e-2, 0.1, 0.3)
#: reduced pressures at whose phi the model's K/E is compared with the run's
K_CHECK_PE = (1e-2, 0.1, 0.3)
#: the quantities checked: (name in the reports, the levels)
QUANTITIES = (("phi", PHI_CHECK_PE), ("ln K/E", K_CHECK_PE))


@dataclass(frozen=True)
class CurveSamples:
    """One run's values at the check levels: ``values[(quantity, P/E)]``,
    phi or ln K/E (dimensionless) where the run first reaches that P/E (NaN
    where it does not); ``phi_at`` the run's phi there, for the model's K."""

    values: dict
    phi_at: dict


def curve_samples(phi, p_over_e, window: int = 7) -> CurveSamples:
    """The check values (:class:`CurveSamples`) of a compaction series:
    phi, p_over_e ndarray(shape=[n]) in recorded order; ``window`` the
    samples of each local slope of the bulk modulus."""
    phi, pe = finite(np.asarray(phi, float), np.asarray(p_over_e, float))
    values, phi_at = {}, {}
    for level in sorted(set(PHI_CHECK_PE) | set(K_CHECK_PE)):
        phi_at[level] = first_crossing(pe, phi, level)
    for level in PHI_CHECK_PE:
        values[("phi", level)] = phi_at[level]
    phi_u, p_u, k = compaction.bulk_modulus(phi, pe, window=window)
    with np.errstate(divide="ignore", invalid="ignore"):
        ln_k = np.where(k > 0, np.log(np.where(k > 0, k, 1.0)), np.nan)
    for level in K_CHECK_PE:
        values[("ln K/E", level)] = first_crossing(p_u, ln_k, level)
    return CurveSamples(values, phi_at)


@dataclass(frozen=True)
class PooledSpread:
    """The seed standard deviation of one check value, pooled over the cases
    of one shape: sd, and its degrees of freedom (the seeds less one,
    summed over the cases)."""

    sd: float
    dof: int

    @classmethod
    def of(cls, groups) -> "PooledSpread":
        """From the values of each case ([[value per seed] per case]; NaNs dropped)."""
        squares, dof = 0.0, 0
        for values in groups:
            x = np.asarray([v for v in values if math.isfinite(v)], float)
            if x.size > 1:
                squares += float(np.sum((x - x.mean()) ** 2))
                dof += x.size - 1
        return cls(math.sqrt(squares / dof) if dof else math.nan, dof)


@dataclass
class SeedScatter:
    """The seed spread of :class:`CurveSamples`, pooled per shape.

    Three seeds give each case's standard deviation with two degrees of
    freedom: one such estimate in ten is below 0.32 of the true value, so
    single-case spreads would call good fits misses. The spread of phi and
    ln K/E at a fixed P/E shows no trend with the friction in the shipped
    seed study (pentagons' phi at P/E 0.1: 0.0039-0.0058 over the five
    frictions), so each shape's is pooled over its frictions (ten degrees
    of freedom for five frictions of three seeds).

    n_particles : int   N of the seed study
    spread : dict       shape -> {(quantity, P/E): PooledSpread}
    frictions : dict    shape -> the frictions it was pooled over
    """

    n_particles: int
    spread: dict = field(default_factory=dict)
    frictions: dict = field(default_factory=dict)

    @classmethod
    def of(cls, cases, n_particles: int) -> "SeedScatter":
        """From [(shape, mu, CurveSamples)] of a seed study at N = ``n_particles``."""
        grouped = defaultdict(lambda: defaultdict(list))
        for shape, mu, samples in cases:
            grouped[shape][float(mu)].append(samples)
        spread = {}
        for shape, by_mu in grouped.items():
            checks = next(iter(by_mu.values()))[0].values
            spread[shape] = {check: PooledSpread.of([[s.values[check] for s in members]
                                                     for members in by_mu.values()])
                             for check in checks}
        frictions = {shape: sorted(by_mu) for shape, by_mu in grouped.items()}
        return cls(int(n_particles), spread, frictions)

    def case(self, shape: str) -> dict | None:
        """{(quantity, P/E): PooledSpread} of a shape (for any friction: the
        spread is pooled over the study's), None when the study lacks it."""
        return self.spread.get(shape)


@dataclass(frozen=True)
class LevelCheck:
    """data - model of one quantity at one P/E, with its t against the scaled
    seed spread and that spread's degrees of freedom (NaN when not judged)."""

    quantity: str
    level: float
    delta: float
    t: float
    dof: float

    @property
    def misses(self) -> bool:
        return resolved(self.t, self.dof) == "yes"

    def difference(self) -> str:
        """'+0.0063 at P/E 0.1 (t +6.6)' (4 decimals for phi, 2 for ln K/E)."""
        digits = 4 if self.quantity == "phi" else 2
        return f"{self.delta:+.{digits}f} at P/E {self.level:g} (t {self.t:+.1f})"

    def describe(self, short: bool = False) -> str:
        """'misses phi by +0.0063 at P/E 0.1 (t +6.6 against the seed spread)';
        ``short``: without 'against the seed spread' (a figure's note)."""
        text = f"misses {self.quantity} by {self.difference()}"
        return text if short else text[:-1] + " against the seed spread)"


@dataclass(frozen=True)
class ModelJudgement:
    """Every level's check of one fit; ``miss`` the missed level with the
    largest |t| (None: the fit stays within the spread at every level)."""

    checks: tuple

    @property
    def miss(self) -> LevelCheck | None:
        missed = [c for c in self.checks if c.misses]
        return max(missed, key=lambda c: abs(c.t)) if missed else None

    def worst(self, quantity: str) -> LevelCheck | None:
        """The judged level of ``quantity`` with the largest |t| (None: none judged)."""
        judged = [c for c in self.checks if c.quantity == quantity and math.isfinite(c.t)]
        return max(judged, key=lambda c: abs(c.t)) if judged else None


def model_values(fit: compaction.CompactionFit, samples: CurveSamples) -> dict:
    """The model's values at the check levels: phi at each P/E, and ln K/E
    at the run's phi there; NaN where the run or the model has none."""
    args = (fit.phi_jam, fit.phi_max, fit.n_sides, fit.z_jam, fit.xi, fit.exponent)
    out = {}
    for level in PHI_CHECK_PE:
        out[("phi", level)] = compaction.model_phi_at_pressure(level, *args)
    for level in K_CHECK_PE:
        phi = samples.phi_at[level]
        k = float(compaction.bulk_modulus_model(phi, *args)) \
            if math.isfinite(phi) and phi < fit.phi_max else math.nan
        out[("ln K/E", level)] = math.log(k) if k > 0 else math.nan
    return out


def judge_fit(fit: compaction.CompactionFit, samples: CurveSamples, case_spread: dict,
              n_seeds: int, n_run: int) -> ModelJudgement:
    """Each level's data - model against ``case_spread`` ({(quantity, P/E):
    PooledSpread} at N = ``n_seeds``) scaled to the run's N = ``n_run``."""
    model = model_values(fit, samples)
    scale = math.sqrt(n_seeds / n_run) if n_run > 0 and n_seeds > 0 else math.nan
    checks = []
    for quantity, levels in QUANTITIES:
        for level in levels:
            key = (quantity, level)
            delta = samples.values[key] - model[key]
            s = case_spread.get(key)
            t = dof = math.nan
            if s is not None and s.dof >= 1 and math.isfinite(delta) and s.sd > 0:
                t, dof = delta / (s.sd * scale), float(s.dof)
            checks.append(LevelCheck(quantity, level, float(delta), float(t), dof))
    return ModelJudgement(tuple(checks))


def seed_scatter(runs) -> SeedScatter:
    """The :class:`SeedScatter` of a seed study's runs (RunData: several
    seeds per shape and friction, one N); PlotDataError when they hold
    several N or do not record it."""
    from deckrun.plots.run_data import PlotDataError

    counts = {int(run.meta.get("n_particles") or 0) for run in runs}
    if len(counts) != 1 or 0 in counts:
        raise PlotDataError(f"a seed study compares one recorded N, its runs hold "
                            f"{sorted(counts)}")
    cases = [(run.shape_name, run.mu, curve_samples(*run.series("phi", "PE")))
             for run in runs if run.mu is not None]
    return SeedScatter.of(cases, counts.pop())


def _check_cell(check: LevelCheck | None) -> str:
    return "-" if check is None else check.difference()


def judgement_table_markdown(rows, scatter: SeedScatter) -> str:
    """The judged fits as a Markdown table: rows [(case, N, element,
    ModelJudgement or None, fit note)]; the largest |t| of each curve and
    the verdict. Cases without a judgement (a fit failed before, or no
    spread for the case) say why in the verdict."""
    from deckrun.plots.markdown_tables import table

    body = []
    for case, n, element, judgement, note in rows:
        if judgement is None:
            body.append([case, str(n), element, "-", "-", note or "no seed spread for the case"])
            continue
        verdict = "describes the run" if judgement.miss is None else \
            f"fails: {judgement.miss.quantity} at P/E {judgement.miss.level:g}"
        body.append([case, str(n), element, _check_cell(judgement.worst("phi")),
                     _check_cell(judgement.worst("ln K/E")), verdict])
    out = [f"#### The compaction model against the seed spread (N = {scatter.n_particles} "
           "seeds, scaled to each case's N)", "",
           "Each curve's largest difference data - model over its levels (phi at P/E "
           + ", ".join(f"{p:g}" for p in PHI_CHECK_PE) + "; ln K/E at the phi of P/E "
           + ", ".join(f"{p:g}" for p in K_CHECK_PE) + "), its t against the case's seed "
           "spread; a resolved difference at any level fails the fit.", ""]
    out += table(["case", "N", "element", "phi: data - model", "ln K/E: data - model",
                  "verdict"], body)
    return "\n".join(out) + "\n"
