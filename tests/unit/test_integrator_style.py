"""An integrator style is one file: the style below is defined in this test
alone and reaches the deck (``solver integrator substepping substeps 4``),
the generated docs, the run (its step, its run.json entry) and the restart
(its state) through the seam of :mod:`deckrun.solver.integrator`, with no
other file changed.

The style: backward Euler (theta = 1) over ``substeps`` equal sub-steps of
the step asked for. A rigid disk in free fall then has the closed form of
backward Euler: after k sub-steps of length s, v_k = -g k s and
y_k = y_0 - g s^2 k (k + 1) / 2.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass

import pytest

from deckrun.commands.docgen import generate
from deckrun.interpreter import Interpreter
from deckrun.settings import setting
from deckrun.solver import integrator as seam
from deckrun.solver.integrator import IntegratorStyle
from deckrun.solver.moreau_jean import try_step, attempt_step
from deckrun.solver.step_policies import StepPolicy


@dataclass
class SubsteppingSettings:
    substeps: int = setting(1, "substepping integrator: sub-steps per step asked for", min=1)


class Substepping(IntegratorStyle):
    """Backward Euler over ``substeps`` equal sub-steps of each step."""

    Settings = SubsteppingSettings

    def __init__(self, settings=None):
        super().__init__(settings)
        self.substeps_taken = 0

    def state(self):
        return {"substeps_taken": self.substeps_taken}

    def load_state(self, state):
        self.substeps_taken = int(state["substeps_taken"])

    def run_info(self, scene):
        return {"substeps": self.settings.substeps}

    def advance(self, engine, h):
        n = self.settings.substeps
        for _ in range(n):
            stats = try_step(engine, h / n, 0, StepPolicy(theta=1.0), attempt_step)
            self.substeps_taken += 1
        stats.h = h
        return stats


@pytest.fixture
def substepping():
    """The style registered for one test (and removed after it, so the
    other tests see the built-in styles only)."""
    seam.register("substepping")(Substepping)
    yield Substepping
    del seam.INTEGRATORS["substepping"]
    seam.REGISTRY_VERSION[0] += 1


G = 9.81
DECK = """units si
material m rigid E 1e6 nu 0.3 density 1000
particle add shape disk x 0 y 0.5 diameter 0.1 material m rigid
gravity 0 -{g}
timestep 0.01
solver nlgs integrator substepping substeps 4
thermo 1 step time
run 3
"""


def run_deck(tmp_path, text=DECK.format(g=G)):
    it = Interpreter(stdout=io.StringIO())
    it.sim.output_dir = tmp_path
    it.run_text(text, folder=tmp_path)
    return it.sim


def test_the_style_is_a_deck_choice_with_its_keywords_documented(substepping):
    from deckrun.commands.registry import load_all, lookup

    load_all()
    schema = lookup("solver").schema
    keywords = {k.name: k for k in schema.keywords}
    assert "substepping" in keywords["integrator"].value.options
    assert keywords["substeps"].default == 1
    page = generate()
    assert "substepping integrator: sub-steps per step asked for" in page


def test_the_style_steps_the_run_by_its_own_rule(substepping, tmp_path):
    sim = run_deck(tmp_path)
    engine = sim.current_scene.engine
    assert engine.integrator.name == "substepping"
    assert engine.integrator.settings.substeps == 4
    s, k = 0.01 / 4, 12                          # 3 steps of 4 sub-steps
    x, y, _ = engine.rigid_pose(0)
    assert y == pytest.approx(0.5 - G * s * s * k * (k + 1) / 2, rel=1e-12)
    assert engine.rigid_velocity(0)[1] == pytest.approx(-G * s * k, rel=1e-12)
    assert engine.time == pytest.approx(0.03, rel=1e-12)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["integrator"] == "substepping" and info["substeps"] == 4


def test_the_style_state_goes_through_the_restart(substepping, tmp_path):
    from deckrun.io.restart import read_restart, write_restart
    from deckrun.simulation import Simulation

    sim = run_deck(tmp_path)
    assert sim.current_scene.engine.solver_state()["integrators"]["substepping"] == \
        {"substeps_taken": 12}
    path = write_restart(sim, tmp_path / "r.restart")
    again = Simulation(output_dir=tmp_path, stdout=io.StringIO())
    read_restart(again, path)
    assert again.scene.engine.integrators["substepping"].substeps_taken == 12


def test_a_style_setting_out_of_its_bounds_is_refused(substepping, tmp_path):
    from deckrun.errors import DeckError

    with pytest.raises(DeckError, match="substeps"):
        run_deck(tmp_path, DECK.format(g=G).replace("substeps 4", "substeps 0"))
