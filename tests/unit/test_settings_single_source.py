"""One source of truth for the solver settings.

``deckrun.settings.SolverSettings`` and each integrator style's
``Settings`` hold every default, bound and doc; the ``solver`` command's
keywords are generated from them, ``EngineSettings`` is generated from
SolverSettings' engine fields, its validation reads the same bounds, and a
deck's ``solver`` line reaches the engine and the styles field by field.
"""

import dataclasses

import pytest

from deckrun.commands.docgen import generate
from deckrun.commands.registry import load_all, lookup
from deckrun.commands.settings import _keyword
from deckrun.interpreter import Interpreter
from deckrun.settings import EngineOnlySettings, EngineSettings, MeshSettings, SolverSettings
from deckrun.solver.integrator_styles import settings_fields


def solver_keywords():
    load_all()
    return {k.name: k for k in lookup("solver").schema.keywords}


def declared_fields():
    """Every field a solver keyword comes from: SolverSettings' and the styles'."""
    return [f for f in dataclasses.fields(SolverSettings) if f.name != "name"] + \
        [f for _, f in settings_fields()]


def test_every_field_is_a_keyword_with_its_default_and_doc():
    kws = solver_keywords()
    for f in declared_fields():
        assert f.name in kws, f.name
        assert kws[f.name].default == f.default, f.name
        assert kws[f.name].doc == f.metadata["doc"]
    assert set(kws) == {f.name for f in declared_fields()}


def test_every_style_setting_has_a_doc_and_bounds_or_a_type_that_needs_none():
    for cls, f in settings_fields():
        assert len(f.metadata["doc"]) > 20, (cls.name, f.name)
        bounded = any(k in f.metadata for k in ("gt", "ge", "lt", "le", "min", "max", "choices"))
        assert bounded or f.type in (bool, "bool"), (cls.name, f.name)


def test_the_schema_is_generated_from_the_fields(monkeypatch):
    kws = solver_keywords()
    for f in declared_fields():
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


def test_the_engine_settings_are_generated_from_the_deck_settings():
    """EngineSettings is SolverSettings' engine fields (same default, bounds
    and doc; lengths None: a fraction of the smallest diameter) plus the
    engine-only ones; a bare Engine runs with the deck's defaults."""
    from deckrun.solver.engine import DEFAULT_ALERT_FRACTION, Engine

    engine_fields = {f.name: f for f in dataclasses.fields(EngineSettings)}
    deck, bare = SolverSettings(), Engine().settings
    for f in dataclasses.fields(SolverSettings):
        how = f.metadata.get("engine")
        if how is None:
            assert f.name not in engine_fields or f.name == "integrator", f.name
            continue
        g = engine_fields[f.name]
        assert g.default == (f.default if how == "value" else None), f.name
        assert {k: v for k, v in g.metadata.items() if k != "doc"} == \
            {k: v for k, v in f.metadata.items() if k != "doc"}, f.name
        if how == "value":
            assert getattr(bare, f.name) == getattr(deck, f.name), f.name
    only = {f.name for f in dataclasses.fields(EngineOnlySettings)}
    assert set(engine_fields) == {f.name for f in dataclasses.fields(SolverSettings)
                                  if f.metadata.get("engine")} | only
    assert DEFAULT_ALERT_FRACTION == deck.alert
    # the deck's bounds are the engine's: relax 1.9 passes, just above fails
    Engine(relax=SolverSettings.__dataclass_fields__["relax"].metadata["le"])
    with pytest.raises(ValueError, match="relax must be in"):
        Engine(relax=1.95)
    with pytest.raises(ValueError, match="norm"):
        Engine(norm="Quad")
    with pytest.raises(ValueError, match="integrator"):
        Engine(integrator="leapfrog")


def test_the_derived_settings_are_read_only():
    from deckrun.simulation import Simulation

    sim = Simulation()
    sim.set_fidelity("accurate")
    assert sim.mesh_settings.formulation == "T6-ANP"
    sim.set_mesh(formulation="T3")
    assert sim.mesh_settings.formulation == "T3"          # the keyword wins over the preset
    with pytest.raises(AttributeError):
        sim.mesh_settings = MeshSettings()
    with pytest.raises(AttributeError):
        sim.solver_settings = SolverSettings()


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
solver nlgs tol 3e-5 newton_max 7 integrator quasistatic strain_step 2e-4 easy_newton 4 grow_after 3
run 0
"""
    it = Interpreter()
    it.sim.output_dir = tmp_path
    it.run_text(deck, folder=tmp_path)
    sim = it.sim
    eng = sim.current_scene.engine
    assert eng.settings.tol == 3e-5 and eng.settings.newton_max == 7
    assert eng.integrator.name == "quasistatic"
    assert eng.integrator.settings.strain_step == 2e-4
    assert eng.integrator.settings.easy_newton == 4
    # another style's keyword reaches that style, for when the run uses it
    assert eng.integrators["moreau_jean"].settings.grow_after == 3
    # what the deck left out is the declared default, in the engine too
    assert eng.settings.newton_tol == SolverSettings().newton_tol
    assert eng.settings.check_every == SolverSettings().check_every
    assert eng.integrator.settings.cut_hold_steps == \
        type(eng.integrator.settings)().cut_hold_steps


def test_a_style_setting_out_of_its_bounds_is_a_deck_error(tmp_path):
    from deckrun.errors import DeckError

    it = Interpreter()
    it.sim.output_dir = tmp_path
    with pytest.raises(DeckError, match="easy_newton"):
        it.run_text("solver nlgs easy_newton 0\n", folder=tmp_path)


class _FakeSettings:
    def __init__(self, **given):
        self.solver_settings = SolverSettings()
        self.solver_given = given


@pytest.mark.parametrize("I0, given, expected", [
    (1e-4, {}, "quasistatic"), (1e-3, {}, "quasistatic"), (1e-2, {}, "moreau_jean"),
    (1e-2, {"auto_inertial": 1e-2}, "quasistatic"), (1e-4, {"auto_inertial": 1e-5}, "moreau_jean")])
def test_auto_integrator_follows_the_loading_rate(I0, given, expected):
    from deckrun.driver.scene import Scene

    scene = Scene.__new__(Scene)
    scene.settings = _FakeSettings(**given)
    scene.compression_inertial = I0
    assert scene.integrator_name() == expected
    scene.compression_inertial = None              # no compression: dynamics
    assert scene.integrator_name() == "moreau_jean"
