"""One source of truth for the solver settings (issue 8 item 2).

``deckrun.settings.SolverSettings`` holds every default, bound and doc;
the ``solver`` command's keywords are generated from it, the engine's
``EngineSettings`` takes its defaults from it, and a deck's ``solver`` line
reaches the engine field by field.
"""

import dataclasses

import pytest

from deckrun.commands.docgen import generate
from deckrun.commands.registry import load_all, lookup
from deckrun.commands.settings import _keyword
from deckrun.interpreter import Interpreter
from deckrun.settings import EngineSettings, MeshSettings, SolverSettings


def solver_keywords():
    load_all()
    return {k.name: k for k in lookup("solver").schema.keywords}


def test_every_field_is_a_keyword_with_its_default_and_doc():
    kws = solver_keywords()
    for f in dataclasses.fields(SolverSettings):
        if f.name == "name":
            continue
        assert f.name in kws, f.name
        assert kws[f.name].default == f.default, f.name
        assert kws[f.name].doc == f.metadata["doc"]
    assert set(kws) == {f.name for f in dataclasses.fields(SolverSettings)} - {"name"}


def test_the_schema_is_generated_from_the_fields(monkeypatch):
    kws = solver_keywords()
    for f in dataclasses.fields(SolverSettings):
        if f.name != "name":
            gen, declared = _keyword(f), kws[f.name]          # nothing declared twice
            assert (gen.name, gen.default, gen.doc) == (declared.name, declared.default,
                                                        declared.doc)
            assert type(gen.value) is type(declared.value)
            assert vars(gen.value) == vars(declared.value), f.name
    # a default changed in the dataclass is the keyword's default
    f = SolverSettings.__dataclass_fields__["newton_tol"]
    monkeypatch.setattr(f, "default", 3e-5)
    assert _keyword(f).default == 3e-5
    # the generated page documents every field
    page = generate()
    section = page[page.index("## solver"):]
    section = section[:section.index("\n## ", 4)]
    for name in kws:
        assert f"`{name}" in section or name in section, name


#: deck settings the engine holds in other units or that are the Scene's
#: policies: alert and penetration_tol in mean diameters -> m; integrator auto|dynamic|
#: quasistatic -> an engine integrator; the quasi-static step and inertia;
#: when particles turn soft
ENGINE_CONVERTS = {"name", "alert", "penetration_tol", "integrator", "strain_step", "qs_inertial", "soften"}


def test_the_engine_defaults_are_the_deck_defaults():
    """Every solver setting the engine shares with the deck has the deck's
    default (the engine's fields are defined from them), in a bare Engine too."""
    from deckrun.solver.engine import DEFAULT_ALERT_FRACTION, Engine

    deck, engine = SolverSettings(), EngineSettings()
    bare = Engine().settings
    shared = {f.name for f in dataclasses.fields(SolverSettings)} - ENGINE_CONVERTS
    assert shared <= {f.name for f in dataclasses.fields(EngineSettings)}
    for name in shared:
        assert getattr(engine, name) == getattr(deck, name), name
        assert getattr(bare, name) == getattr(deck, name), name
    assert DEFAULT_ALERT_FRACTION == deck.alert
    # the deck's bounds are the engine's: relax 1.9 passes, just above fails
    Engine(relax=SolverSettings.__dataclass_fields__["relax"].metadata["le"])
    with pytest.raises(ValueError, match="relax"):
        Engine(relax=1.95)
    with pytest.raises(ValueError, match="norm"):
        Engine(norm="Quad")


def test_the_mesh_keywords_are_the_dataclass_and_the_registries():
    from deckrun.fem.elements import FORMULATIONS
    from deckrun.fem.material import MODELS

    load_all()
    mesh = lookup("mesh").subcommands["settings"]
    defaults = MeshSettings()
    for name in ("triangles", "formulation", "min_angle"):
        assert mesh.keyword(name).default == getattr(defaults, name), name
    assert tuple(mesh.keyword("formulation").value.options) == FORMULATIONS
    material = lookup("material").schema
    assert tuple(material.positional[1].type.options) == MODELS


def test_a_deck_solver_line_reaches_the_engine(tmp_path):
    deck = """units si
material m neohookean E 1e6 nu 0.3 density 1000
particle add shape disk x 0 y 0 diameter 1e-3 material m
solver nlgs tol 3e-5 newton_max 7 integrator quasistatic strain_step 2e-4
run 0
"""
    it = Interpreter()
    it.sim.output_dir = tmp_path
    it.run_text(deck, folder=tmp_path)
    sim = it.sim
    eng = sim.current_scene.engine
    assert eng.settings.tol == 3e-5 and eng.settings.newton_max == 7
    assert eng.integrator.name == "quasistatic"
    assert sim.solver_settings.strain_step == 2e-4
    # what the deck left out is the dataclass's default, in the engine too
    assert eng.settings.newton_tol == SolverSettings().newton_tol
    assert eng.settings.check_every == SolverSettings().check_every


@pytest.mark.parametrize("I0, expected", [(1e-4, "quasistatic"), (1e-3, "quasistatic"),
                                          (1e-2, "moreau_jean")])
def test_auto_integrator_follows_the_loading_rate(I0, expected):
    from deckrun.run.scene import QUASISTATIC_I0, Scene

    class FakeSim:
        solver_settings = SolverSettings()

    scene = Scene.__new__(Scene)
    scene.settings = FakeSim()
    scene.compression_inertial = I0
    assert QUASISTATIC_I0 == 1e-3
    assert scene.integrator_name() == expected
    scene.compression_inertial = None              # no compression: dynamics
    assert scene.integrator_name() == "moreau_jean"
