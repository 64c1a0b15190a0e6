"""The time left of a run, predicted from the run's own history.

A run's progress bar (:class:`deckrun.driver.outputs.Progress`) feeds an
:class:`EtaEstimator` one sample per step: the step (counted from the
start of the ``run`` command, also across ``--resume``), the *work clock*
(seconds spent stepping, what came before the first step -- numba
compiling, a resumed run reading its checkpoint -- left out) and, for
``run until NAME op NUMBER``, the quantity's value. It predicts

* the steps left: for ``run N`` the steps to N; for ``run until Q >=
  target`` from the trend of the quantity over the recent steps
  (:meth:`EtaEstimator.steps_left`, the model below), at most the run's
  step cap;
* the cost of a step: the work clock over the steps of the recent window
  (:data:`COST_WINDOW`), not the average since the start: on the run
  measured below a step took 0.07 s up to P/E 0.1 and 0.3 to 1.3 s past it
  (step cuts, and the load of the shared machine);
* the time left, their product (NaN, drawn ``--``, until the window holds
  :data:`MIN_SAMPLES` samples or while the quantity does not move towards
  the target; never negative).

The model of the quantity (``run until``): ``y = log Q`` (``y = Q`` when Q
or the target is not positive) is fitted by least squares as a straight
line in ``u = s ** p`` (``s`` the step) over the last :data:`TREND_WINDOW`
of the steps, for each p of :data:`TREND_EXPONENTS` (0.2, 0.3, ..., 1),
and the line that fits best is followed from the current value to the
target. p = 1 is an exponential in the steps (a relaxation), followed
exactly; p -> 0 (``u = log s``) would be a power law ``Q ~ s ** k``. P/E
of a packing compressed from jamming stiffens: its local exponent ``k = d
log Q / d log s`` grew from 1.5 to 2.7 along ``decks/in.pentagons -var N
100`` (mu 0.4, 1346 quasi-static steps of a near constant strain step, so
that the step counts the box strain). On that run's history, at 5 / 10
/ 25 / 50 / 75 / 90 % of its steps, a power law fitted to the recent
steps predicted 2.96 / 2.12 / 1.95 / 1.81 / 1.36 / 1.23x the steps left,
an exponential 0.16 / 0.28 / 0.54 / 0.88 / 0.96 / 0.98x, and the best
line of the family 0.86 / 0.98 / 0.96 / 0.98 / 1.02 / 1.02x; let p go
down to 0 and the early window, whose exponent is still low, picks the
power law (2.96 and 2.12x at 5 and 10 %; ``benchmarks/eta_replay.py``
replays such histories). The frictionless run (``-var mu 0.0``, 1522
steps) is harder: its P/E stalls during rearrangements (the trend is lost
for a while near 25 % of the steps: ``--``) and its last 300 steps were
cut to a quarter of the load increment, so the family's line predicted
1.82 / 1.01 / 0.83 / 0.64 / 0.61x the steps left at 10 / 25 / 50 / 75 /
90 % of its wall time (a power law 2.31 / 1.86 / 1.18 / 0.85 / 0.68x, an
exponential 1.00 / 1.01 / 0.83 / 0.64 / 0.55x). The price: a pure power law is predicted short, 0.6x of the
steps left at a tenth of the steps, 0.875x at half, 0.96x at 90 %.

The samples are thinned to at most :data:`HISTORY_POINTS` (every other
one dropped when full, the latest always kept), so that a run of 10^6
steps costs as little, and a checkpoint stores them
(:meth:`EtaEstimator.history` -> :class:`ProgressHistory`, restored by
:meth:`EtaEstimator.from_history`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the fraction of the steps done (the latest) over which the quantity's trend is fitted
TREND_WINDOW = 0.3
#: ... and over which the cost of a step is measured
COST_WINDOW = 0.2
#: samples a window needs before an estimate is given
MIN_SAMPLES = 30
#: the exponents p of the abscissae s ** p tried for the straight line of
#: log Q; the one that fits the window best is followed (no p below 0.2:
#: see the module doc)
TREND_EXPONENTS = tuple(np.round(np.linspace(0.2, 1.0, 9), 10))
#: a trend that would take more than this many windows to reach the target
#: is taken as flat (the time left unknown)
FLAT_TREND = 1000.0
#: samples kept at most (thinned two to one when full)
HISTORY_POINTS = 512


@dataclass
class ProgressHistory:
    """What the progress of a ``run`` needs to go on after ``deckrun
    --resume`` (a checkpoint stores it: record ``run_progress``).

    start_value : the until-quantity at the run's start (its lowest value
        since; None: no quantity, or none seen yet)
    elapsed_s : wall seconds since the run command began (the "elapsed" shown)
    work_s : seconds spent stepping (the ETA's clock)
    fraction : the fraction done shown last
    steps : (k,) int64, the step of each kept sample (from the run's start)
    work : (k,) float64, the work clock at it (s)
    values : (k,) float64, the quantity at it (NaN: no quantity)
    """

    start_value: float | None = None
    elapsed_s: float = 0.0
    work_s: float = 0.0
    fraction: float = 0.0
    steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    work: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))


class EtaEstimator:
    """Steps and seconds left of one run (see the module doc).

    target, relation : the until-condition's number and operator (``>=``,
        ``>``, ``<=``, ``<``), None for ``run N`` or a condition that is
        not ``NAME op NUMBER``
    max_steps : the run's steps (``run N``) or step cap (``run until``),
        counted from the run's start; None or 0: no cap
    """

    def __init__(self, target=None, relation=None, max_steps=None):
        self.target = None if target is None else float(target)
        self.relation = relation
        self.max_steps = int(max_steps) if max_steps else None
        self._steps: list[int] = []
        self._work: list[float] = []
        self._values: list[float] = []

    # ------------------------------------------------------------ samples
    def add(self, step, work_s, value=None):
        """One sample: ``step`` (int, from the run's start), ``work_s`` (s of
        stepping so far), ``value`` (the quantity; None or non-finite: none).
        A step not after the latest sample replaces it."""
        v = float("nan") if value is None else float(value)
        if not math.isfinite(v):
            v = float("nan")
        if self._steps and step <= self._steps[-1]:
            self._steps[-1], self._work[-1], self._values[-1] = int(step), float(work_s), v
            return
        self._steps.append(int(step))
        self._work.append(float(work_s))
        self._values.append(v)
        if len(self._steps) > HISTORY_POINTS:
            # keep the odd ones counted from the end: the latest stays
            last = len(self._steps) - 1
            keep = slice(last % 2, None, 2)
            self._steps, self._work, self._values = (
                self._steps[keep], self._work[keep], self._values[keep])

    @property
    def samples(self) -> int:
        """How many samples are kept."""
        return len(self._steps)

    @property
    def latest_step(self) -> int | None:
        """The step of the latest sample (None: none)."""
        return self._steps[-1] if self._steps else None

    def _window(self, fraction):
        """Index of the first sample of the window spanning the last
        ``fraction`` of the steps (at least MIN_SAMPLES samples), or None."""
        n = len(self._steps)
        if n < MIN_SAMPLES + 1:
            return None
        s = np.asarray(self._steps)
        first = int(np.searchsorted(s, s[-1] * (1.0 - fraction), side="left"))
        return max(0, min(first, n - 1 - MIN_SAMPLES))

    # ------------------------------------------------------------ estimates
    def seconds_per_step(self) -> float:
        """Work seconds per step over the last COST_WINDOW of the steps (NaN: too few)."""
        i = self._window(COST_WINDOW)
        if i is None:
            return float("nan")
        ds = self._steps[-1] - self._steps[i]
        dw = self._work[-1] - self._work[i]
        return dw / ds if ds > 0 and dw >= 0 else float("nan")

    def steps_left(self) -> float:
        """Steps to the end of the run: to the step cap for ``run N``; to the
        until-quantity's target along its recent trend, at most to the cap;
        NaN when unknown (too few samples, the quantity flat or moving
        away from the target)."""
        step = self._steps[-1] if self._steps else 0
        cap = float(self.max_steps - step) if self.max_steps else math.inf
        if self.target is None:
            return max(cap, 0.0) if math.isfinite(cap) else float("nan")
        trend = self._steps_to_target()
        return max(min(trend, cap), 0.0) if math.isfinite(trend) else float("nan")

    def _steps_to_target(self) -> float:
        i = self._window(TREND_WINDOW)
        if i is None:
            return float("nan")
        s = np.asarray(self._steps[i:], float)
        q = np.asarray(self._values[i:])
        ok = np.isfinite(q) & (s > 0)
        if ok.sum() < MIN_SAMPLES:
            return float("nan")
        s, q = s[ok], q[ok]
        target, now = self.target, float(q[-1])          # the latest value known
        if (self.relation in (">=", ">") and now >= target) or \
                (self.relation in ("<=", "<") and now <= target):
            return 0.0
        # log Q when it and the target are positive (P/E spans decades), else Q
        logarithmic = target > 0 and bool(np.all(q > 0))
        y = np.log(q) if logarithmic else q
        y_target, y_now = (math.log(target), math.log(now)) if logarithmic else (target, now)
        fit = _best_trend(s, y)
        if fit is None:
            return float("nan")
        p, slope, u = fit
        u_left = (y_target - y_now) / slope
        if not u_left > 0:                               # moving away from the target
            return float("nan")
        if u_left > FLAT_TREND * (u[-1] - u[0]):
            return float("nan")                          # (nearly) flat: no trend to follow
        u_end = u[-1] + u_left
        with np.errstate(over="ignore"):
            end = math.exp(min(u_end, 700.0)) if p == 0 else u_end ** (1.0 / p)
        left = end - float(self._steps[-1])
        return left if math.isfinite(left) else float("nan")

    def time_left(self) -> float:
        """Seconds left: steps left times the recent seconds per step (NaN: unknown)."""
        left, cost = self.steps_left(), self.seconds_per_step()
        if not (math.isfinite(left) and math.isfinite(cost)):
            return float("nan")
        return max(left * cost, 0.0)

    # ------------------------------------------------------------ checkpoints
    def history(self, **progress) -> ProgressHistory:
        """The samples (and the progress fields ``progress``: start_value,
        elapsed_s, work_s, fraction) as a :class:`ProgressHistory`."""
        return ProgressHistory(steps=np.asarray(self._steps, np.int64),
                               work=np.asarray(self._work, float),
                               values=np.asarray(self._values, float), **progress)

    @classmethod
    def from_history(cls, saved: ProgressHistory, target=None, relation=None, max_steps=None):
        """An estimator holding the samples of ``saved`` (a checkpoint's)."""
        est = cls(target, relation, max_steps)
        est._steps = [int(s) for s in saved.steps]
        est._work = [float(w) for w in saved.work]
        est._values = [float(v) for v in saved.values]
        return est


def _best_trend(s, y):
    """The straight line ``y = a + slope u``, ``u = s ** p`` (``log s`` for
    p = 0), of least squares over the samples ``s`` (k,) and ``y`` (k,),
    for the exponent p of TREND_EXPONENTS that leaves the smallest
    residual: ``(p, slope, u)``, or None when no line has a slope."""
    best = None
    yc = y - y.mean()
    for p in TREND_EXPONENTS:
        u = np.log(s) if p == 0 else s ** p
        du = u - u.mean()
        spread = float(du @ du)
        if not spread > 0:
            continue
        slope = float(du @ yc) / spread
        residual = float(yc @ yc) - slope * slope * spread
        if slope != 0 and math.isfinite(slope) and (best is None or residual < best[0]):
            best = (residual, p, slope, u)
    return None if best is None else best[1:]
