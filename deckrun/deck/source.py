"""Parsed deck text: source positions, words and lines (no semantics yet).

A ``Line`` is one command as written (after joining ``&`` continuations),
a tuple of ``Word``; a ``Word`` is adjacent ``Piece`` objects.  Positions are
1-based (line, column) in the physical file, so that errors point through
includes and continuations to what the user typed.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class SourcePos:
    """Where something was written: file name as shown to the user, 1-based line and column."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


@dataclass(frozen=True, slots=True)
class Piece:
    """One lexical piece of a word.

    kind: ``bare`` (plain text), ``number``, ``sq`` ('...' literal),
    ``dq`` ("..." with substitution), ``var`` (``${name}``), ``imm`` (``$(expr)``).
    text: the raw text including its delimiters; offset: column offset within the word.
    """

    kind: str
    text: str
    offset: int


@dataclass(frozen=True, slots=True)
class Word:
    """A blank-separated word: its pieces, position and optional ``key=`` prefix.

    For ``key=value`` the key is stored in ``key`` and the pieces are the value's;
    ``col`` is the column of the key (or of the first piece), ``value_col`` the
    column of the first value piece, ``end_col`` one past the last character.
    """

    pieces: tuple[Piece, ...]
    line: int
    col: int
    end_col: int
    value_col: int
    key: str | None = None

    @property
    def raw(self) -> str:
        """The word as written."""
        body = "".join(p.text for p in self.pieces)
        return f"{self.key}={body}" if self.key is not None else body

    @property
    def literal(self) -> bool:
        """True when the word needs no substitution."""
        return all(p.kind in ("bare", "number", "sq") or (p.kind == "dq" and "$" not in p.text)
                   for p in self.pieces)


@dataclass(frozen=True, slots=True)
class Line:
    """One command as written: its words and where it starts."""

    file: str
    words: tuple[Word, ...]
    line: int
    col: int

    @property
    def pos(self) -> SourcePos:
        return SourcePos(self.file, self.line, self.col)


@dataclass(slots=True)
class SourceFile:
    """A parsed deck file: its path, its physical lines (for error display),
    its commands in order and the index of every ``label``."""

    path: str            # resolved absolute path ("" for text not from a file)
    name: str            # the name shown in messages
    text_lines: list[str]
    commands: list[Line]
    labels: dict[str, int] = field(default_factory=dict)

    def physical_line(self, line: int) -> str:
        """Text of 1-based physical line ``line`` without its newline ("" if out of range)."""
        if 1 <= line <= len(self.text_lines):
            return self.text_lines[line - 1]
        return ""
