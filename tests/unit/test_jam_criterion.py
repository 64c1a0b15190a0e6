"""The jamming criterion of ``prepare jam`` (deckrun.driver.protocol.JamState,
deckrun.settings.JamCriterion): the quiet test (settle_steps quiet steps
in a row), the stationary test (the mean packing fraction standing still
over a window), the bound (max_steps: NotJammed, the last state on disk)
and the keywords' validation."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from deckrun.driver import protocol
from deckrun.errors import DeckError, NotJammed, NumericalFailure
from deckrun.interpreter import Interpreter
from deckrun.io.restart import read_restart
from deckrun.settings import JamCriterion
from deckrun.simulation import Simulation

#: 16 frictionless disks (rigid polygons of their 92-triangle meshes): the
#: walls oscillate about a fixed box (I_w 1e-5 to 2e-4, period ~21 steps),
#: so the quiet test never holds for 20 steps in a row
CREEPING_DISKS = ("units si\nseed 2026\n"
                  "material rubber neohookean E 1.0e6 nu 0.495 density 1000\n"
                  "particles create 16 shape disk diameter 1.0e-3 spread 0.8 1.2 material rubber\n"
                  "friction particle-particle 0.0 particle-wall 0.0\nwalls box\n")


def loop_state(**given):
    values = dict(stress=100.0, h=1e-4, max_steps=10 ** 6, ke_tol=1e-6, inertial_tol=1e-4,
                  settle_steps=20, anderson=5, window=1000, phi_tol=3e-6)
    values.update(given)
    return protocol.JamState(**values)


def feed(state, phi, kinetic=1e-7, inertial=5e-5):
    """Run the loop's bookkeeping over the packing fractions ``phi``; the
    first step (1-based) a test ends it at and which, or (None, None)."""
    for k, value in enumerate(phi, start=1):
        state.steps, state.kinetic, state.inertial = k, kinetic, inertial[k - 1] \
            if np.ndim(inertial) else inertial
        state.quiet = state.quiet + 1 if state.quiet_step() else 0
        state.longest_quiet = max(state.longest_quiet, state.quiet)
        state.record_phi(value)
        if state.quiet >= state.settle_steps:
            return k, "quiet"
        if state.stationary():
            return k, "stationary"
    return None, None


def test_the_defaults_are_the_declared_ones():
    c = JamCriterion()
    assert (protocol.JAM_MAX_STEPS, protocol.JAM_KE_TOL, protocol.JAM_INERTIAL_TOL,
            protocol.JAM_SETTLE_STEPS, protocol.JAM_WINDOW, protocol.JAM_PHI_TOL) == \
        (c.max_steps, c.ke_tol, c.inertial_tol, c.settle_steps, c.window, c.phi_tol)
    assert math.isfinite(c.max_steps) and c.max_steps > 0


def test_an_oscillating_wall_is_stationary_after_one_window():
    # the wall speed crosses inertial_tol every ~10 steps; the box area
    # oscillates by 2e-5 about a fixed mean (as measured on 16 disks)
    k = np.arange(5000)
    phi = 0.72 * (1.0 + 2e-5 * np.sin(2 * np.pi * k / 21.0))
    inertial = 1e-4 * (1.0 + 0.9 * np.sin(2 * np.pi * k / 21.0 + 0.3))
    step, how = feed(loop_state(), phi, inertial=inertial)
    assert (step, how) == (1000, "stationary")


def test_a_creep_at_the_quasi_static_bound_is_not_jammed():
    # phi rising as the box shrinks with two walls at I_w = 1e-5, a tenth of
    # inertial_tol (steps of 0.02 confinement times), the walls too fast
    # for the quiet test half of the time
    k = np.arange(5000)
    phi = 0.72 * (1.0 + 2 * 1e-5 * 0.02 * k)
    inertial = np.where(k % 20 < 10, 5e-5, 2e-4)
    assert feed(loop_state(), phi, inertial=inertial) == (None, None)


def test_the_quiet_test_ends_it_first():
    phi = np.full(3000, 0.75)           # stationary too, but after a window only
    assert feed(loop_state(), phi) == (20, "quiet")


def test_the_creeping_disks_jam_by_the_stationary_test(tmp_path, monkeypatch):
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    interp.run_text(CREEPING_DISKS, "t.deck")
    seen = []
    real = protocol.jam

    def watched(*args, **kwargs):
        on_step = kwargs["on_step"]

        def watch(k, stats, kinetic, inertial, state):
            seen.append(state.longest_quiet)
            on_step(k, stats, kinetic, inertial, state)
        kwargs["on_step"] = watch
        return real(*args, **kwargs)

    monkeypatch.setattr(protocol, "jam", watched)
    jam = interp.sim.scene.prepare_jam(100.0, 4000, 1e-6)
    assert jam.criterion == "stationary"
    assert protocol.JAM_WINDOW <= jam.steps < 2500
    assert max(seen) < protocol.JAM_SETTLE_STEPS     # the quiet test never held
    assert 0.70 < jam.phi0 < 0.75


def test_max_steps_stops_with_not_jammed_and_the_last_state_on_disk(tmp_path):
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    with pytest.raises(NotJammed) as info:
        interp.run_text(CREEPING_DISKS + "prepare jam stress 100 max_steps 30\n", "t.deck")
    err = info.value
    assert isinstance(err, NumericalFailure)
    text = str(err)
    assert text.startswith("prepare jam: not jammed after 30 steps (max_steps 30)")
    for name in ("ke_tol 1e-06", "inertial_tol 0.0001", "settle_steps 20", "phi_tol 3e-06",
                 "raise max_steps"):
        assert name in text
    assert "last good state written to" in text and "last_good.restart" in text
    assert sorted(p.name for p in tmp_path.glob("last_good_*.vtu")) == ["last_good_000030.vtu"]
    back = Simulation(output_dir=tmp_path / "back", stdout=io.StringIO())
    read_restart(back, tmp_path / "last_good.restart")
    assert back.scene.engine.step_count == 30 and back.scene.jam is None
    assert back.scene.jam_loop is None
    # a preparation goes on from it (afresh: its own steps, its own window)
    with pytest.raises(NotJammed, match="not jammed after 10 steps"):
        back.prepare_jam(stress=100.0, max_steps=10, ke_tol=1e-6)
    assert back.scene.engine.step_count == 40


@pytest.mark.parametrize("words, message", [
    ("window 5", "value out of range for 'window' of 'prepare'"),
    ("phi_tol 0", "value out of range for 'phi_tol' of 'prepare'"),
    ("phi_tol -1e-6", "value out of range for 'phi_tol' of 'prepare'"),
    ("max_steps 0", "value out of range for 'max_steps' of 'prepare'"),
    ("window 1.5", "'window'"),
    ("settle_steps 0", "value out of range for 'settle_steps' of 'prepare'"),
])
def test_the_criterion_keywords_are_validated(words, message):
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_text(CREEPING_DISKS + f"prepare jam stress 100 {words}\n",
                                         "t.deck")
    assert message in info.value.message


def test_the_keywords_reach_the_preparation(monkeypatch):
    got = {}

    def prepare(self, **kwargs):
        got.update(kwargs)

    monkeypatch.setattr(Simulation, "prepare_jam", prepare)
    interp = Interpreter(stdout=io.StringIO())
    interp.run_text(CREEPING_DISKS + "prepare jam stress 100 window 400 phi_tol 1e-5\n", "t.deck")
    assert got["window"] == 400 and got["phi_tol"] == 1e-5
    assert got["max_steps"] == JamCriterion().max_steps
