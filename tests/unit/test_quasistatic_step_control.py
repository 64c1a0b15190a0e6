"""The node speed that bounds the quasi-static step (motion_window.MotionWindow:
each node's net displacement over the last accepted steps over their time),
and the hold on the step's growth after a cut (``solver cut_hold_steps``,
``cut_hold_max``).

A node that goes back and forth (a contact node in period-2 chatter, a
boundary node of a deformed particle swinging with a fixed amplitude) must
not hold the step; a node that travels must.
"""

import numpy as np

from deckrun.solver.motion_window import MotionWindow


class _Group:
    def __init__(self, v):
        self.v = np.asarray(v, float)
        # nodes on a unit circle at rest: no particle turns (QuasiStatic.note_turns)
        B, n = self.v.shape[0], self.v.shape[1]
        angle = 2.0 * np.pi * np.arange(n) / n
        self.n = n
        self.X = np.tile(np.stack([np.cos(angle), np.sin(angle)], -1).reshape(-1), (B, 1))
        self.u = np.zeros((B, 2 * n))
        self.mass = np.ones((B, n))

    def __len__(self):
        return self.v.shape[0]


class _Rigid:
    def __init__(self, velocity, radius):
        self.velocity = np.asarray(velocity, float)
        self.radius = np.asarray(radius, float)

    def __len__(self):
        return self.velocity.shape[0]


class _Store:
    def __init__(self, groups, rigid):
        self.groups = groups
        self.rigid = rigid


def _store(v_soft, v_rigid=((0.0, 0.0, 0.0),), radius=(1e-3,)):
    return _Store([_Group(v_soft)], _Rigid(v_rigid, radius))


def _window(size, *steps):
    """A MotionWindow fed (h, store) steps in order."""
    w = MotionWindow(size)
    for h, store in steps:
        w.add(h, store)
    return w


def test_the_current_velocity_before_any_step_is_noted():
    store = _store([[[3.0, 4.0], [0.0, 1.0]]])
    assert MotionWindow(8).speed(store) == 5.0


def test_flipping_node_velocity_cancels_and_a_drift_stays():
    # node 0 chatters (+-0.3 m/s across the step) on a drift of 0.01 m/s;
    # node 1 travels at 0.02 m/s throughout
    start = _store([[[0.31, 0.0], [0.0, 0.02]]])
    store = _store([[[-0.29, 0.0], [0.0, 0.02]]])
    assert np.isclose(_window(2, (1e-3, start), (1e-3, store)).speed(store), 0.02)


def test_a_fixed_amplitude_swing_counts_by_its_net_displacement():
    # node 0 swings +a, +a, -2a (period 3, amplitude 2a of displacement) at
    # h = 1 ms: its one-step speed is 2a / h, its net displacement over the
    # 6-step window 0; node 1 travels 1 mm/s throughout and sets the speed
    h, a = 1e-3, 2e-5
    swing = [a / h, a / h, -2.0 * a / h] * 2
    steps = [(h, _store([[[v, 0.0], [0.0, 1e-3]]])) for v in swing]
    w = _window(6, *steps)
    assert np.isclose(w.speed(steps[-1][1]), 1e-3)
    # a window of one step sees the swing's last leg at full speed
    assert np.isclose(_window(1, *steps).speed(steps[-1][1]), 2.0 * a / h)


def test_the_mean_is_weighted_by_the_step_sizes():
    # 1 m/s for 1 ms, then -1 m/s for 3 ms: net -2 mm over 4 ms
    w = _window(8, (1e-3, _store([[[1.0, 0.0]]])), (3e-3, _store([[[-1.0, 0.0]]])))
    assert np.isclose(w.speed(_store([[[-1.0, 0.0]]])), 0.5)


def test_only_the_last_size_steps_count():
    steps = [(1e-3, _store([[[10.0, 0.0]]]))] + [(1e-3, _store([[[1.0, 0.0]]]))] * 3
    assert np.isclose(_window(3, *steps).speed(steps[-1][1]), 1.0)
    assert np.isclose(_window(4, *steps).speed(steps[-1][1]), 13.0 / 4.0)


def test_rigid_rim_speed_is_averaged_too():
    start = _store([[[0.0, 0.0]]], v_rigid=[[0.0, 0.0, 2.0]], radius=[0.5e-3])
    store = _store([[[0.0, 0.0]]], v_rigid=[[0.0, 0.0, 4.0]], radius=[0.5e-3])
    w = _window(2, (1e-3, start), (1e-3, store))
    assert np.isclose(w.speed(store), 3.0 * 0.5e-3)


def test_a_group_that_changed_size_starts_its_window_again():
    # a body softened between the two steps: only the new step counts
    before = _store([[[0.0, 0.0]]])
    after = _store([[[0.0, 0.7], [0.0, 0.0]]])
    assert _window(8, (1e-3, before), (1e-3, after)).speed(after) == 0.7


def test_a_group_added_since_the_last_step_counts_with_its_velocity():
    store = _store([[[0.0, 0.1]]])
    w = _window(8, (1e-3, store))
    store.groups.append(_Group([[[0.0, 0.9]]]))
    assert w.speed(store) == 0.9


def test_the_window_survives_a_restart_state_round_trip():
    steps = [(1e-3 * (k + 1), _store([[[(-1.0) ** k, 0.0]]], v_rigid=[[0.0, 1e-3 * k, 0.0]]))
             for k in range(5)]
    w = _window(4, *steps)
    again = MotionWindow(4)
    again.load_state(w.state())
    assert again.speed(steps[-1][1]) == w.speed(steps[-1][1])
    empty = MotionWindow(4)
    empty.load_state(None)
    assert empty.speed(steps[-1][1]) == 1.0


# ------------------------------------------------- the hold after a cut (cut_hold_steps)
from types import SimpleNamespace

import pytest

from deckrun.errors import NumericalFailure
from deckrun.solver.integrators import quasistatic as QS


def _engine():
    return SimpleNamespace(
        settings=SimpleNamespace(h_min=None, max_sweeps=10000, newton_max=20,
                                 contact_solve="auto"),
        frictionless=lambda: False,
        store=_store([[[0.0, 0.0]]], v_rigid=np.zeros((0, 3)), radius=np.zeros(0)),
        h_current=None, alert=lambda: 1.0)


def _easy(h):
    return SimpleNamespace(newton_iterations=2, sweeps_last=10, sweeps=20, redetections=0, h=h)


def test_a_cut_step_does_not_grow_back_into_the_size_that_failed(monkeypatch):
    # the step that failed at 1.0 passes at 0.5; for CUT_HOLD_STEPS accepted
    # steps (cut_hold_steps) it may grow to 1/sqrt 2 but not to 1 again, then it may
    engine = _engine()
    calls = []

    def try_step(engine, h, retries, params, attempt):
        calls.append(h)
        if len(calls) == 1:
            raise NumericalFailure("NLGS hit max_sweeps")
        return _easy(h)

    monkeypatch.setattr(QS, "try_step", try_step)
    integ = QS.QuasiStatic(QS.QuasiStaticSettings(tangent_reuse=0.0))
    hold = integ.settings.cut_hold_steps
    integ.advance(engine, 1.0)
    assert calls == [1.0, 0.5] and integ.h_failed == 1.0 and integ.steps_since_cut == 1
    sizes = []
    for _ in range(hold + 2):
        integ.advance(engine, 1.0)
        sizes.append(calls[-1])
    held = sizes[:hold]
    assert held[0] == pytest.approx(0.5 * np.sqrt(2.0))
    assert max(held) == pytest.approx(1.0 / np.sqrt(2.0))
    assert sizes[-1] == 1.0 and integ.h_failed is None


def _rearrangement(monkeypatch, steps):
    """try_step failing every attempt at the full step 1.0 for the first
    ``steps`` accepted steps (a rearrangement), passing every other one;
    returns the list of (size, failed) attempts."""
    attempts, accepted = [], [0]

    def try_step(engine, h, retries, params, attempt):
        failed = h >= 1.0 and accepted[0] < steps
        attempts.append((h, failed))
        if failed:
            raise NumericalFailure("NLGS hit max_sweeps")
        accepted[0] += 1
        return _easy(h)

    monkeypatch.setattr(QS, "try_step", try_step)
    return attempts


def test_cuts_in_one_rearrangement_double_the_hold_up_to_cut_hold_max(monkeypatch):
    # a fixed hold of 10 fails the grown-back step every 11 steps of a
    # 200-step rearrangement (next test); doubling the hold (10, 20, 40, 80,
    # 80) retries the failing size after 0, 11, 32, 73 and 154 accepted steps
    engine = _engine()
    attempts = _rearrangement(monkeypatch, 200)
    integ = QS.QuasiStatic(QS.QuasiStaticSettings(tangent_reuse=0.0, cut_hold_steps=10,
                                                  cut_hold_max=80))
    holds = []
    for _ in range(200):
        cuts = sum(f for _, f in attempts)
        integ.advance(engine, 1.0)
        if sum(f for _, f in attempts) > cuts:
            holds.append(integ.hold)
    assert holds == [10, 20, 40, 80, 80]
    # accepted steps between failures: each hold plus the step that grows back
    fail_at = [i for i, (_, f) in enumerate(attempts) if f]
    accepted_before = [sum(1 for _, f in attempts[:i] if not f) for i in fail_at]
    assert accepted_before[0] == 0 and np.diff(accepted_before).tolist() == [11, 21, 41, 81]


def test_a_fixed_hold_retries_the_failing_size_every_hold(monkeypatch):
    engine = _engine()
    attempts = _rearrangement(monkeypatch, 200)
    integ = QS.QuasiStatic(QS.QuasiStaticSettings(tangent_reuse=0.0, cut_hold_steps=10,
                                                  cut_hold_max=10))
    for _ in range(200):
        integ.advance(engine, 1.0)
    fail_at = [i for i, (_, f) in enumerate(attempts) if f]
    accepted_before = [sum(1 for _, f in attempts[:i] if not f) for i in fail_at]
    assert set(np.diff(accepted_before).tolist()) == {11} and integ.hold == 10
    assert len(fail_at) == 19          # after 0, 11, ..., 198 accepted steps


def test_a_cut_long_after_the_last_starts_the_hold_again(monkeypatch):
    engine = _engine()
    monkeypatch.setattr(QS, "try_step", lambda engine, h, retries, params, attempt: _easy(h))
    integ = QS.QuasiStatic(QS.QuasiStaticSettings(tangent_reuse=0.0, cut_hold_steps=10,
                                                  cut_hold_max=80))
    integ.hold, integ.steps_since_cut = 80, 161
    assert integ.next_hold() == 10
    integ.steps_since_cut = 160
    assert integ.next_hold() == 80
    integ.hold, integ.steps_since_cut = 20, 40
    assert integ.next_hold() == 40
    integ.hold = None
    assert integ.next_hold() == 10


def test_the_hold_survives_a_restart_state_round_trip():
    integ = QS.QuasiStatic(QS.QuasiStaticSettings())
    integ.hold, integ.h_failed, integ.steps_since_cut = 40, 0.25, 7
    again = QS.QuasiStatic(QS.QuasiStaticSettings())
    again.load_state(integ.state())
    assert (again.hold, again.h_failed, again.steps_since_cut) == (40, 0.25, 7)


@pytest.mark.parametrize("frictionless, size", [(True, 8), (False, 2)])
def test_the_window_is_alert_window_without_friction_and_friction_alert_window_with(
        monkeypatch, frictionless, size):
    engine = _engine()
    engine.frictionless = lambda: frictionless
    monkeypatch.setattr(QS, "try_step", lambda engine, h, retries, params, attempt: _easy(h))
    integ = QS.QuasiStatic(QS.QuasiStaticSettings(tangent_reuse=0.0, alert_window=8,
                                                  friction_alert_window=2))
    for _ in range(10):
        integ.advance(engine, 1.0)
    assert integ.motion.size == size and len(integ.motion.groups[0]) == size


class _PolicyEngine:
    """What QuasiStatic.policy reads of an engine; ``frictionless``: whether
    no contact carries friction."""

    def __init__(self, frictionless=True):
        from types import SimpleNamespace
        self.settings = SimpleNamespace(contact_solve="auto", max_sweeps=10000)
        self._frictionless = frictionless

    def frictionless(self):
        return self._frictionless


def test_newton_starts_at_rest_without_friction_and_with_the_velocity_with_it():
    from deckrun.solver.integrators.quasistatic import QuasiStatic, QuasiStaticSettings

    frictionless, frictional = _PolicyEngine(True), _PolicyEngine(False)
    auto = QuasiStatic(QuasiStaticSettings())
    assert auto.policy(frictionless).start_at_rest
    assert not auto.policy(frictional).start_at_rest
    for engine in (frictionless, frictional):      # an explicit start wins over the friction
        assert QuasiStatic(QuasiStaticSettings(newton_start="rest")).policy(engine).start_at_rest
        assert not QuasiStatic(QuasiStaticSettings(newton_start="velocity")).policy(
            engine).start_at_rest
