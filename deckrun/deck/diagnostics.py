"""Error messages the way a compiler prints them::

    in.pentagons:7:56: error: unknown keyword 'sprad' for 'particles'; did you mean 'spread'?
      particles  create ${N} shape polygon 5 diameter 1.0e-3 sprad 0.8 1.2 material rubber
                                                             ^
      particles  create 500 shape polygon 5 diameter 1.0e-3 sprad 0.8 1.2 material rubber
                                                            ^

The first line is ``file:line:col: error: message``; then the line as
written and, when substitution changed it, the line after substitution, each
with a caret under the offending token.
"""

from __future__ import annotations

from deckrun.errors import DeckError


def first_line(err: DeckError) -> str:
    """``file:line:col: error: message[; did you mean 'hint'?]``."""
    where = ""
    if err.file is not None:
        where = f"{err.file}:"
        if err.line is not None:
            where += f"{err.line}:"
            if err.col is not None:
                where += f"{err.col}:"
        where += " "
    hint = f"; did you mean '{err.hint}'?" if err.hint else ""
    return f"{where}error: {err.message}{hint}"


def _caret(line: str, col: int) -> str:
    # keep tabs so the caret lines up with the text above it
    prefix = "".join("\t" if ch == "\t" else " " for ch in line[: max(col - 1, 0)])
    return "  " + prefix + "^"


def format_error(err: DeckError) -> str:
    """The full multi-line message for ``err`` (no trailing newline)."""
    out = [first_line(err)]
    if err.source_line is not None and err.col is not None:
        out += ["  " + err.source_line, _caret(err.source_line, err.col)]
    if (err.expanded_line is not None and err.expanded_col is not None
            and err.expanded_line != err.source_line):
        out += ["  " + err.expanded_line, _caret(err.expanded_line, err.expanded_col)]
    return "\n".join(out)
