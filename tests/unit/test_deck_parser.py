"""The deck grammar: lines, words, pieces, positions, syntax errors."""

import pytest

from deckrun.deck.parser import parse_text
from deckrun.errors import DeckError


def words(text):
    return [[w.raw for w in line.words] for line in parse_text(text).commands]


def test_comments_blank_lines_and_trailing_blanks():
    text = "# header\n\n   \nunits si   # trailing\n\t seed 1\t\n# end"
    assert words(text) == [["units", "si"], ["seed", "1"]]


def test_continuation_joins_lines_and_keeps_physical_positions():
    src = parse_text("a b &\n   c d & # comment\n e\nf\n", "x.deck")
    first, second = src.commands
    assert [w.raw for w in first.words] == ["a", "b", "c", "d", "e"]
    assert [(w.line, w.col) for w in first.words] == [(1, 1), (1, 3), (2, 4), (2, 6), (3, 2)]
    assert second.line == 4


def test_quoted_strings_keep_blanks_and_other_quotes():
    (line,) = parse_text("""if "${a} > 1" then "print 'x y'" 'it''s'\n""").commands
    kinds = [[p.kind for p in w.pieces] for w in line.words]
    assert [w.raw for w in line.words] == ['if', '"${a} > 1"', 'then', '"print \'x y\'"', "'it''s'"]
    assert kinds[1] == ["dq"] and kinds[4] == ["sq", "sq"]


def test_numbers_with_exponents_are_number_pieces():
    (line,) = parse_text("x 1.0e-3 -2E+5 .5 7 5abc\n").commands
    kinds = [w.pieces[0].kind for w in line.words[1:]]
    assert kinds == ["number", "number", "number", "number", "bare"]


def test_key_value_and_comparisons():
    (line,) = parse_text("cmd spread=0.8 1.2 x==1 PE >= 0.3 a=${b}\n").commands
    w = line.words
    assert (w[1].key, w[1].raw) == ("spread", "spread=0.8")
    assert w[1].value_col == w[1].col + len("spread=")
    assert w[3].key is None and w[3].raw == "x==1"
    assert w[5].raw == ">="
    assert w[7].key == "a" and w[7].pieces[0].kind == "var"


def test_substitution_pieces_and_adjacency():
    (line,) = parse_text("dump particles file out/run_${i}_$(2*v_j) x ${a}${b}\n").commands
    w = line.words
    assert [p.kind for p in w[3].pieces] == ["bare", "var", "bare", "imm"]
    assert [p.kind for p in w[5].pieces] == ["var", "var"]


def test_immediate_with_blanks_and_nested_parentheses():
    (line,) = parse_text("prepare jam stress $(1.0e-4 * (v_E + (2*(3))))\n").commands
    assert line.words[3].raw == "$(1.0e-4 * (v_E + (2*(3))))"


def test_ampersand_inside_a_line_is_text():
    assert words("run until PE >= 0.3 && phi > 0.5 &\n max_steps 9\n") == [
        ["run", "until", "PE", ">=", "0.3", "&&", "phi", ">", "0.5", "max_steps", "9"]]


def test_labels_are_indexed():
    src = parse_text("label a\nprint x\nlabel b\n")
    assert src.labels == {"a": 0, "b": 2}


def test_crlf_and_missing_final_newline():
    assert words("units si\r\nseed 1") == [["units", "si"], ["seed", "1"]]


@pytest.mark.parametrize("text, col, fragment", [
    ('print "abc\n', 7, "unterminated string"),
    ("print 'abc\n", 7, "unterminated string"),
    ("a ${x\n", 3, "'${' needs a closing '}'"),
    ("a $(1+(2)\n", 3, "unbalanced parentheses"),
    ("a $x\n", 3, "'$' must start"),
    ("a key=\n", 7, "missing value after '='"),
])
def test_syntax_errors_have_position_and_meaning(text, col, fragment):
    with pytest.raises(DeckError) as info:
        parse_text(text, "f.deck")
    err = info.value
    assert (err.file, err.line, err.col) == ("f.deck", 1, col)
    assert fragment in err.message
    assert err.source_line == text.rstrip("\n")


def test_nested_parse_offsets_positions():
    src = parse_text("print hi\n", "x.deck", line0=7, col0=20)
    (line,) = src.commands
    assert (line.words[1].line, line.words[1].col) == (7, 26)
