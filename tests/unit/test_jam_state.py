"""The jam loop's state (deckrun.driver.protocol.JamState) in a restart
written inside ``prepare jam``: the same preparation goes on from it bit
for bit; another one (other parameters) starts afresh with the engine
settings the interrupted one would have put back."""

from __future__ import annotations

import io

import numpy as np
import pytest

from deckrun.interpreter import Interpreter
from deckrun.io.restart import read_restart, write_restart
from deckrun.driver import protocol
from deckrun.simulation import Simulation

DECK = ("seed 3\nmaterial m neohookean E 1e6 nu 0.45 density 1000\n"
        "particles create 12 shape polygon 5 diameter 1e-3 material m\n"
        "walls box\nsolver nlgs theta 0.6\n")


class Stop(BaseException):
    """Ends the preparation in the test, after the restart was written."""


def scene_with_walls(tmp_path):
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    interp.run_text(DECK, "t.deck")
    return interp.sim


def jam_stopped_at(tmp_path, step: int):
    """A restart written inside prepare jam after ``step`` rigid steps."""
    sim = scene_with_walls(tmp_path)
    path = tmp_path / "inside.restart"

    def after_step(scene, done, total):
        if done == step:
            write_restart(sim, path)
            raise Stop

    sim.scene.after_step = after_step
    with pytest.raises(Stop):
        sim.prepare_jam(stress=100.0, max_steps=5000, ke_tol=1e-6)
    assert sim.scene.jam_loop is None                       # cleared on the way out
    return path


def restored(tmp_path, path):
    sim = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(sim, path)
    return sim


def test_the_same_preparation_goes_on_bit_for_bit(tmp_path):
    full = scene_with_walls(tmp_path)
    whole = full.scene.prepare_jam(100.0, 5000, 1e-6)
    assert whole.steps > 40
    path = jam_stopped_at(tmp_path, 40)
    sim = restored(tmp_path, path)
    loop = sim.scene.jam_loop
    assert isinstance(loop, protocol.JamState) and loop.steps == 40
    assert loop.restore["theta"] == 0.6 and sim.scene.engine.settings.theta == 1.0
    rest = sim.scene.prepare_jam(100.0, 5000, 1e-6)
    assert (rest.steps, rest.time, rest.phi0, rest.L0, rest.kinetic) == \
        (whole.steps, whole.time, whole.phi0, whole.L0, whole.kinetic)
    np.testing.assert_array_equal(rest.box, whole.box)
    a, b = sim.scene.engine.store, full.scene.engine.store
    for name in ("position", "angle", "velocity"):
        np.testing.assert_array_equal(getattr(a.rigid, name), getattr(b.rigid, name))
    for ga, gb in zip(a.groups, b.groups, strict=True):
        np.testing.assert_array_equal(ga.u, gb.u)
    assert sim.scene.engine.settings.theta == 0.6           # the soft stage's, put back
    assert sim.scene.jam_loop is None


def test_another_preparation_starts_afresh_with_the_settings_put_back(tmp_path, monkeypatch):
    path = jam_stopped_at(tmp_path, 10)
    sim = restored(tmp_path, path)
    seen = []

    def first_step(engine, walls, state, *args):
        seen.append((state.steps, state.stress, engine.settings.theta))
        raise Stop

    monkeypatch.setattr(protocol, "_jam", first_step)
    with pytest.raises(Stop):
        sim.scene.prepare_jam(200.0, 5000, 1e-6)
    assert seen == [(0, 200.0, 1.0)]                        # from step 0, under the new stress
    assert sim.scene.engine.settings.theta == 0.6           # its restore is the soft stage's
    with pytest.raises(ValueError, match="another preparation"):
        protocol.jam(sim.scene.engine, sim.scene.box_walls, 300.0, 1e-4, 1e-3, 1000.0,
                     resume=protocol.JamState(100.0, 1e-4, 10, 1e-6, 1e-4, 20, 5))
