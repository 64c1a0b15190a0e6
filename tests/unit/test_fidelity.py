"""The ``fidelity`` presets: what each sets, that a deck's own keyword wins
wherever the lines stand, the quasi-static strain step it scales, and a
clear error for a misspelt preset."""

import io

import pytest

from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.settings import FIDELITY_PRESETS, MeshSettings, SolverSettings
from deckrun.solver.integrators.quasistatic import QuasiStaticSettings


def settings_after(text):
    interp = Interpreter(stdout=io.StringIO())
    interp.run_text(text, "t.deck")
    return interp.sim


def test_each_preset_sets_mesh_element_and_tolerance():
    for name, preset in FIDELITY_PRESETS.items():
        sim = settings_after(f"fidelity {name}\n")
        assert sim.mesh_settings.triangles == preset.triangles
        assert sim.mesh_settings.formulation == preset.formulation
        assert sim.solver_settings.tol == preset.tol
        # the knobs a preset does not set keep their defaults
        assert sim.mesh_settings.min_angle == MeshSettings().min_angle
        assert sim.solver_settings.theta == SolverSettings().theta


def test_paper_preset_is_the_defaults():
    paper = settings_after("fidelity paper\n")
    plain = settings_after("units si\n")
    assert paper.mesh_settings == plain.mesh_settings
    assert paper.solver_settings == plain.solver_settings


@pytest.mark.parametrize("order", ["preset first", "preset last"])
def test_an_explicit_keyword_wins_wherever_the_preset_stands(order):
    lines = ["mesh triangles 200", "solver nlgs theta 0.6"]
    text = "\n".join(["fidelity fast", *lines] if order == "preset first"
                     else [*lines, "fidelity fast"]) + "\n"
    sim = settings_after(text)
    fast = FIDELITY_PRESETS["fast"]
    assert sim.mesh_settings.triangles == 200               # the deck's
    assert sim.mesh_settings.formulation == fast.formulation   # the preset's
    assert sim.solver_settings.theta == 0.6                 # the deck's
    assert sim.solver_settings.tol == fast.tol              # the preset's


def test_a_later_solver_line_resets_only_to_the_preset():
    sim = settings_after("fidelity fast\nsolver nlgs tol 1e-6\nsolver nlgs theta 0.7\n")
    # the second solver line does not name tol: it takes the preset's, not 1e-6
    assert sim.solver_settings.tol == FIDELITY_PRESETS["fast"].tol
    assert sim.solver_settings.theta == 0.7


def quasistatic_strain_step(sim):
    """The quasi-static style's load increment for the scene, as its next run takes it."""
    sim.scene.configure()
    return sim.scene.engine.configure_integrator("quasistatic").strain_step(sim.scene)


def test_strain_step_is_the_default_times_the_preset_scale():
    deck = ("material m neohookean E 1e6 nu 0.495 density 1000\n"
            "particles create 4 shape disk diameter 1e-3 material m\n"
            "friction particle-particle {mu}\n{extra}\n")
    qs = QuasiStaticSettings()
    for mu, base in ((0.0, qs.default_strain_step), (0.8, qs.frictional_strain_step)):
        for name, preset in FIDELITY_PRESETS.items():
            sim = settings_after(deck.format(mu=mu, extra=f"fidelity {name}"))
            assert quasistatic_strain_step(sim) == pytest.approx(base * preset.strain_scale)
        sim = settings_after(deck.format(mu=mu, extra="fidelity fast\nsolver nlgs strain_step 2e-4"))
        assert quasistatic_strain_step(sim) == 2e-4                     # explicit wins


def test_misspelt_preset_is_a_deck_error_with_the_closest_name():
    interp = Interpreter(stdout=io.StringIO())
    with pytest.raises(DeckError) as err:
        interp.run_text("units si\nfidelity accurat\n", "t.deck")
    e = err.value
    assert (e.file, e.line, e.col) == ("t.deck", 2, 10)
    assert "expected one of fast, paper, accurate" in e.message
    assert "accurate" in (e.hint or "")


def test_python_api_rejects_an_unknown_preset():
    sim = settings_after("units si\n")
    with pytest.raises(DeckError, match="unknown preset 'best'"):
        sim.set_fidelity("best")


def test_every_preset_uses_the_anderson_nlgs_and_a_solver_line_can_turn_it_off():
    # Anderson NLGS is the default (issue 9); a preset does not undo it
    assert settings_after("units si\n").solver_settings.anderson == 5
    for name in FIDELITY_PRESETS:
        assert settings_after(f"fidelity {name}\n").solver_settings.anderson == 5
    assert settings_after("fidelity fast\nsolver nlgs anderson 0\n").solver_settings.anderson == 0
    assert settings_after("solver nlgs anderson 0\nfidelity paper\n").solver_settings.anderson == 0
