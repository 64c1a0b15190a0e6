"""The compute command's keywords are generated from the compute styles'
option declarations: every option of every style is a keyword of that
style, with its default, checked by --check, and reaches the ComputeSpec."""

from pathlib import Path

import pytest

from deckrun.analysis.registry import COMPUTE_STYLES
from deckrun.commands.registry import lookup
from deckrun.commands.schema import Bool, Choice, Float, Int
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.simulation import Simulation

ROOT = Path(__file__).resolve().parents[2]
COMPUTE = lookup("compute")
TYPES = {bool: Bool, int: Int, float: Float}


@pytest.mark.parametrize("style", sorted(COMPUTE_STYLES))
def test_keywords_are_the_declared_options(style):
    schema = COMPUTE.subcommands[style]
    options = COMPUTE_STYLES[style].options
    assert [k.name for k in schema.keywords] == ["every", "file", *options]
    for name, opt in options.items():
        kw = schema.keyword(name)
        assert kw.default == opt.default and kw.doc == opt.doc
        value = kw.params[0].type
        if opt.choices:
            assert isinstance(value, Choice) and value.options == opt.choices
        else:
            assert isinstance(value, TYPES.get(opt.type, object)) or opt.type is str


def test_every_option_is_documented():
    page = (ROOT / "docs" / "commands.md").read_text().split("## compute", 1)[1].split("\n## ", 1)[0]
    for style, entry in COMPUTE_STYLES.items():
        assert f"`compute ID {style}`" in page
        for name in entry.options:
            assert f"| `{name}` |" in page, (style, name)


def test_deck_values_reach_the_compute_spec():
    sim = Simulation()
    Interpreter(sim).run_text(
        "compute f force_pdf every 10 bins 30 scale log lo 0.1 hi 10 include_walls yes\n"
        "compute s particle_stress output summary\n"
        "compute c connectivity\n")
    assert sim.computes["f"].style == "force_pdf" and sim.computes["f"].every == 10
    assert sim.computes["f"].options == {"bins": 30, "scale": "log", "lo": 0.1, "hi": 10.0,
                                         "include_walls": True}
    assert sim.computes["s"].options == {**COMPUTE_STYLES["particle_stress"].defaults,
                                         "output": "summary"}
    assert sim.computes["c"].options == {"c_max": None}
    assert str(sim.computes["c"].path) == "c.csv"


@pytest.mark.parametrize("line, message", [
    ("compute c connectivity scale log", "unknown keyword 'scale' for 'compute'"),
    ("compute f force_pdf scale lg", "invalid value 'lg' for 'scale' of 'compute'"),
    ("compute f force_pdf bins 0", "value out of range for 'bins' of 'compute'"),
    ("compute f force_pdff", "unknown style 'force_pdff' for 'compute'"),
    ("compute f", "missing style for 'compute'"),
])
def test_check_rejects(line, message):
    with pytest.raises(DeckError, match=message):
        Interpreter(check=True).run_text(line + "\n", "deck")
