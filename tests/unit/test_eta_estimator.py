"""The ETA estimator (deckrun.driver.eta) on synthetic histories, and the
progress bar's fraction and ETA from it (deckrun.driver.outputs.Progress,
driven by a fake clock: no timing)."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from deckrun.driver import eta
from deckrun.driver.eta import EtaEstimator, ProgressHistory
from deckrun.driver.outputs import Progress


def feed(est, steps, cost, quantity=None):
    """Add samples for steps 1..steps; ``cost(s)``: seconds of step s;
    ``quantity(s)``: the quantity after it (None: none). Returns the work clock."""
    work = 0.0
    for s in range(1, steps + 1):
        work += cost(s)
        est.add(s, work, None if quantity is None else quantity(s))
    return work


def power_law(s, total=1000, k=2.0, target=0.3):
    """Q = target (s / total) ** k: reaches the target at step ``total``."""
    return target * (s / total) ** k


# ---------------------------------------------------------------- the quantity's trend
@pytest.mark.parametrize("k", [1.0, 2.0, 3.0])
def test_a_power_law_predicts_the_steps_left(k):
    # a straight line in s ** 0.2, the family's flattest, bends less than
    # log s: the steps left are predicted short, the more so the farther
    # the target (0.59x at a tenth of the steps, 0.875x at half)
    for done, low in ((100, 0.55), (250, 0.7), (500, 0.85), (750, 0.9), (900, 0.95)):
        est = EtaEstimator(0.3, ">=")
        feed(est, done, lambda s: 0.1, lambda s: power_law(s, k=k))
        ratio = est.steps_left() / (1000 - done)
        assert low <= ratio <= 1.0, (done, ratio)


def test_an_exponential_predicts_the_steps_left():
    # run until ke < 1e-6 from 1: an exponential decay in the steps, reached at step 600
    for done in (60, 300, 540):
        est = EtaEstimator(1e-6, "<")
        feed(est, done, lambda s: 0.1, lambda s: math.exp(-s * math.log(1e6) / 600))
        assert est.steps_left() == pytest.approx(600 - done, rel=0.01)


def test_a_stiffening_quantity_like_p_over_e_is_followed():
    # the local exponent d log Q / d log s growing from 1.5 to 2.7 over the
    # run, as P/E of the measured pentagons (N = 100, 1346 steps): within 20 %
    total = 1346

    def q(s):
        x = s / total
        return 0.3 * x ** (1.5 + 1.2 * x)

    for fraction in (0.1, 0.25, 0.5, 0.75, 0.9):
        done = int(fraction * total)
        est = EtaEstimator(0.3, ">=")
        feed(est, done, lambda s: 0.1, q)
        ratio = est.steps_left() / (total - done)
        assert 0.8 <= ratio <= 1.2, (done, ratio)


def test_a_quantity_that_crosses_zero_is_followed_linearly():
    # from -1 to 1 over 400 steps
    est = EtaEstimator(1.0, ">=")
    feed(est, 200, lambda s: 0.1, lambda s: -1 + s / 200)
    assert est.steps_left() == pytest.approx(200, rel=0.01)


# ---------------------------------------------------------------- the cost of a step
def test_a_cost_per_step_that_changes_is_taken_from_the_recent_steps():
    # run N = 1000: the steps cost 0.1 s, then 0.4 s from step 500 on
    est = EtaEstimator(max_steps=1000)
    feed(est, 700, lambda s: 0.1 if s < 500 else 0.4)
    assert est.seconds_per_step() == pytest.approx(0.4)
    assert est.time_left() == pytest.approx(300 * 0.4)
    # a cost growing linearly: the recent window is closer than the mean since the start
    est = EtaEstimator(max_steps=1000)
    work = feed(est, 500, lambda s: 0.1 * (1 + s / 500))
    truth = sum(0.1 * (1 + s / 500) for s in range(501, 1001))
    mean_since_start = work / 500 * 500
    assert abs(est.time_left() - truth) < abs(mean_since_start - truth)
    assert 0.7 * truth <= est.time_left() <= truth


def test_the_time_left_of_a_run_until_combines_both():
    est = EtaEstimator(0.3, ">=")
    feed(est, 750, lambda s: 0.1 if s < 600 else 0.2, lambda s: power_law(s, k=2.0))
    assert est.time_left() == pytest.approx(250 * 0.2, rel=0.1)


# ---------------------------------------------------------------- robustness
def test_unknown_until_enough_history_and_never_negative_or_nan():
    est = EtaEstimator(0.3, ">=")
    assert math.isnan(est.time_left())                       # nothing yet
    feed(est, eta.MIN_SAMPLES, lambda s: 0.1, lambda s: power_law(s))
    assert math.isnan(est.time_left())                       # too few samples
    flat = EtaEstimator(0.3, ">=")
    feed(flat, 100, lambda s: 0.1, lambda s: 0.01)
    assert math.isnan(flat.time_left())                      # does not move
    away = EtaEstimator(0.3, ">=")
    feed(away, 100, lambda s: 0.1, lambda s: 0.1 / s)
    assert math.isnan(away.time_left())                      # moves away from the target
    there = EtaEstimator(0.3, ">=")
    feed(there, 100, lambda s: 0.1, lambda s: 0.2 + s / 100)
    assert there.time_left() == 0.0                          # past the target
    rng = np.random.default_rng(1)
    noisy = EtaEstimator(0.3, ">=")
    for s in range(1, 400):
        noisy.add(s, 0.1 * s, power_law(s) * (1 + 0.3 * rng.standard_normal()) if s % 7 else
                  float("nan"))
        left = noisy.time_left()
        assert math.isnan(left) or left >= 0.0
    assert math.isfinite(noisy.time_left())
    capped = EtaEstimator(0.3, ">=", max_steps=520)
    feed(capped, 500, lambda s: 0.1, lambda s: power_law(s))
    assert capped.steps_left() == 20                         # the step cap comes first


def test_a_long_run_keeps_a_bounded_history():
    est = EtaEstimator(0.3, ">=")
    feed(est, 20000, lambda s: 0.01, lambda s: power_law(s, total=40000))
    assert est.samples <= eta.HISTORY_POINTS and est.latest_step == 20000
    assert est.steps_left() == pytest.approx(20000, rel=0.2)
    assert est.seconds_per_step() == pytest.approx(0.01)


# ---------------------------------------------------------------- the progress bar
class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def drive(progress, clock, steps, cost, quantity, first=1):
    for s in range(first, steps + 1):
        clock.now += cost(s)
        progress.update(s, {"PE": quantity(s)})


def test_the_fraction_of_a_run_until_is_the_share_of_the_time():
    clock = FakeClock()
    p = Progress("PE >= 0.3", 10 ** 7, stream=io.StringIO(), clock=clock)
    clock.now += 40.0                                        # numba compiling: not progress
    drive(p, clock, 500, lambda s: 0.1, power_law)
    # half the steps at a constant cost: half the time; the model predicts
    # 0.85x of the steps left, the fraction is within 0.05 of it
    assert p.fraction == pytest.approx(0.5, abs=0.05)
    assert p.eta() == pytest.approx(500 * 0.1, rel=0.2)
    assert "ETA 0:4" in p.text() or "ETA 0:5" in p.text()
    assert p.work_s == pytest.approx(49.9)                   # from the first step on


def test_a_run_n_counts_steps_and_its_eta_the_recent_cost():
    clock = FakeClock()
    p = Progress("", 1000, stream=io.StringIO(), clock=clock)
    for s in range(1, 601):
        clock.now += 0.1 if s <= 400 else 0.3
        p.update(s, {})
    assert p.fraction == pytest.approx(0.6)
    assert p.eta() == pytest.approx(400 * 0.3)


def test_the_progress_goes_on_after_a_resume():
    clock = FakeClock()
    first = Progress("PE >= 0.3", 10 ** 7, stream=io.StringIO(), clock=clock)
    drive(first, clock, 400, lambda s: 0.1, power_law)
    saved = first.history()
    assert isinstance(saved, ProgressHistory) and saved.steps[-1] == 400
    before, eta_before = first.fraction, first.eta()
    # the process dies; a new one resumes from the checkpoint at step 400
    clock = FakeClock()
    clock.now += 1000.0
    again = Progress("PE >= 0.3", 10 ** 7 - 400, stream=io.StringIO(), clock=clock,
                     resumed=saved, steps_before=400)
    clock.now += 30.5                                        # reading the checkpoint, compiling
    again.update(1, {"PE": power_law(401)})
    assert again.fraction >= before > 0.3                    # not 0 %
    assert again.eta() == pytest.approx(eta_before, rel=0.05)   # the pre-resume history
    assert again.steps_done == 401 and again.start_value == first.start_value
    assert again.work_s == pytest.approx(first.work_s + 0.1)
    assert "(step 401)" in again.plain_text() and "1:10 elapsed" in again.plain_text()
    drive(again, clock, 600, lambda s: 0.1, lambda s: power_law(s + 400), first=2)
    assert again.fraction == pytest.approx(1.0, abs=0.02)


def test_a_resumed_run_n_counts_from_the_run_s_start():
    clock = FakeClock()
    first = Progress("", 100, stream=io.StringIO(), clock=clock)
    for s in range(1, 41):
        clock.now += 0.5
        first.update(s, {})
    again = Progress("", 60, stream=io.StringIO(), clock=clock, resumed=first.history(),
                     steps_before=40)
    clock.now += 0.5
    assert again.update(1, {}) == pytest.approx(0.41)
    assert again.eta() == pytest.approx(59 * 0.5)
    assert "(step 41 of 100)" in again.plain_text()
