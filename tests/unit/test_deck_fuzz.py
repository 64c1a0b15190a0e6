"""Fuzzing: random token soup and mutations of the valid decks give either
success or a clean DeckError (never another exception), in check mode."""

from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

from deckrun.deck.diagnostics import first_line, format_error
from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter

DECKS = Path(__file__).resolve().parents[2] / "decks"
VALID = [(DECKS / n).read_text() for n in ("in.pentagons", "in.disks")]

TOKENS = ["variable", "N", "index", "loop", "equal", "string", "next", "jump", "SELF", "label", "if",
          "then", "else", "elif", "print", "include", "quit", "particles", "create", "shape", "polygon",
          "disk", "material", "rubber", "E", "nu", "run", "until", "PE", ">=", "thermo", "step", "solver",
          "nlgs", "tol", "theta", "mesh", "triangles", "0", "1", "-1", "0.5", "1e6", "500", "${N}", "${",
          "$(1/0)", "$(v_N*2)", "$(", ")", '"', "'", '"a b"', "#", "&", "&\n", "=", "tol=1", "\n", " ",
          "\t", "v_N", "&&", "||", "!", "sqrt(", "log(0)", "é", "\x00", "$", "}"]

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check(text: str) -> None:
    try:
        Interpreter(check=True).run_text(text, "fuzz.deck")
    except DeckError as err:
        # a clean message that formats without failing
        assert err.message
        assert format_error(err).startswith(first_line(err))


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map(" ".join))
def test_token_soup(text):
    check(text)


@FUZZ
@given(st.sampled_from(VALID), st.data())
def test_mutations_of_valid_decks(deck, data):
    lines = deck.split("\n")
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        words = lines[i].split(" ")
        op = data.draw(st.sampled_from(["drop", "dup", "swap", "replace", "insert", "truncate"]))
        j = data.draw(st.integers(0, max(len(words) - 1, 0)))
        if op == "drop" and words:
            words.pop(j)
        elif op == "dup" and words:
            words.insert(j, words[j])
        elif op == "swap" and len(words) > 1:
            k = data.draw(st.integers(0, len(words) - 1))
            words[j], words[k] = words[k], words[j]
        elif op == "replace" and words:
            words[j] = data.draw(st.sampled_from(TOKENS))
        elif op == "insert":
            words.insert(j, data.draw(st.sampled_from(TOKENS)))
        elif op == "truncate":
            words = words[:j]
        lines[i] = " ".join(words)
    check("\n".join(lines))


@FUZZ
@given(st.text(max_size=60))
def test_arbitrary_text(text):
    check(text)
