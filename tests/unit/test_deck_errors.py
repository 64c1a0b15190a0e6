"""The error corpus: every bad deck in tests/decks/bad/ gives exactly the
message and position of its ``.expected`` file (the first line of the
error), and the full message has the caret layout of the docs."""

from pathlib import Path

import pytest

from deckrun.deck.diagnostics import first_line, format_error
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter

BAD = Path(__file__).resolve().parents[1] / "decks" / "bad"
CASES = sorted(p.stem for p in BAD.glob("*.deck"))


def test_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("name", CASES)
def test_bad_deck(name, monkeypatch):
    monkeypatch.chdir(BAD)   # messages name the deck as given: "name.deck:line:col"
    expected = (BAD / f"{name}.expected").read_text().strip()
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_file(f"{name}.deck")
    assert first_line(info.value) == expected


def test_full_message_layout(monkeypatch):
    monkeypatch.chdir(BAD)
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_file("unknown_keyword.deck")
    assert format_error(info.value).split("\n") == [
        "unknown_keyword.deck:3:56: error: unknown keyword 'sprad' for 'particles'; did you mean 'spread'?",
        "  particles  create ${N} shape polygon 5 diameter 1.0e-3 sprad 0.8 1.2 material rubber",
        "                                                         ^",
        "  particles  create 500 shape polygon 5 diameter 1.0e-3 sprad 0.8 1.2 material rubber",
        "                                                        ^",
    ]


def test_unchanged_line_is_shown_once(monkeypatch):
    monkeypatch.chdir(BAD)
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_file("nu_out_of_range.deck")
    assert len(format_error(info.value).split("\n")) == 3


def test_run_mode_reports_the_same_deck_errors(monkeypatch):
    monkeypatch.chdir(BAD)
    for name in ("unknown_command", "nu_out_of_range", "division_by_zero", "include_cycle"):
        with pytest.raises(DeckError) as info:
            Interpreter().run_file(f"{name}.deck")
        assert first_line(info.value) == (BAD / f"{name}.expected").read_text().strip()
