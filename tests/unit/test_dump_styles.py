"""The dump-style registry: each style's name, file suffix and doc, the dump command's choices."""

import pytest

from deckrun.commands.output import Dump
from deckrun.errors import DeckError
from deckrun.driver.dumps import DUMP_STYLES, DumpStyle, dump_style, dump_style_names, register
from deckrun.simulation import Simulation


def test_builtin_styles_in_order_with_their_suffixes():
    assert dump_style_names() == ("particles", "contacts", "walls")
    assert {n: s.suffix for n, s in DUMP_STYLES.items()} == {
        "particles": ".vtu", "contacts": ".vtp", "walls": ".vtp"}
    assert all(s.doc for s in DUMP_STYLES.values())


def test_dump_command_takes_its_kinds_and_doc_from_the_registry():
    kind = Dump.schema.positional[0]
    assert kind.type.options == dump_style_names()
    assert all(f"`{name}`" in Dump.__doc__ for name in dump_style_names())


def test_file_and_series_names(tmp_path):
    style = dump_style("contacts")
    assert style.file_path(tmp_path / "net", 12).name == "net_000012.vtp"
    assert style.series_path(tmp_path / "net").name == "net.pvd"
    assert style.resume_series(tmp_path / "net", 0.0) is None          # no series yet
    (tmp_path / "net.pvd").write_text("not xml")
    assert style.resume_series(tmp_path / "net", 0.0) is None          # not a series


def test_unknown_and_duplicate_styles_are_refused():
    with pytest.raises(KeyError, match="particles, contacts, walls"):
        dump_style("pressure")
    with pytest.raises(ValueError, match="twice"):
        @register
        class Again(DumpStyle):
            name, suffix = "walls", ".vtp"
    with pytest.raises(DeckError, match="unknown dump kind"):
        Simulation().add_dump("pressure", 10, "p")
