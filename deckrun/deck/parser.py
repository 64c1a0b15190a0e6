"""Deck text -> ``SourceFile`` of ``Line`` objects, with the lark grammar
``grammar/deck.lark`` (LALR, contextual lexer, tree-less transformer: no parse
tree is built, which keeps a 10,000-line deck well under a second).

Lexer and parser failures become ``DeckError`` with file, line and column and
a message that says what was expected.
"""

from __future__ import annotations

import os
from functools import lru_cache

import lark
from lark import Lark, Transformer, v_args

from deckrun.errors import DeckError
from .grammar_path import cache_file, grammar_file
from .source import Line, Piece, SourceFile, Word

_PIECE_KIND = {"BARE": "bare", "NUMBER": "number", "SQSTRING": "sq", "DQSTRING": "dq",
               "VARREF": "var", "IMMEDIATE": "imm"}


class _ToLines(Transformer):
    """Builds Word/Line objects directly from tokens (used as LALR callbacks)."""

    def __init__(self, file: str, line0: int, col0: int):
        super().__init__()
        self.file, self.line0, self.col0 = file, line0, col0

    def _where(self, tok) -> tuple[int, int]:
        # strings nested in an ``if`` are parsed on their own: shift to the outer position
        if tok.line == 1:
            return self.line0, tok.column + self.col0 - 1
        return tok.line + self.line0 - 1, tok.column

    def _word(self, pieces, key_tok=None) -> Word:
        first = pieces[0]
        line, col = self._where(first)
        out = tuple(Piece(_PIECE_KIND[p.type], str(p), p.column - first.column) for p in pieces)
        end = col + (pieces[-1].end_column - first.column)
        if key_tok is None:
            return Word(out, line, col, end, col)
        kline, kcol = self._where(key_tok)
        return Word(out, kline, kcol, end, col, key=str(key_tok))

    @v_args(inline=True)
    def keyword(self, key, *pieces):
        return self._word(pieces, key)

    def positional(self, pieces):
        return self._word(pieces)

    def line(self, words):
        return Line(self.file, tuple(words), words[0].line, words[0].col)

    def start(self, lines):
        return lines


@lru_cache(maxsize=None)
def _text_of(name: str) -> str:
    return grammar_file(name).read_text(encoding="utf-8")


@lru_cache(maxsize=None)
def _deck_parser() -> Lark:
    text = _text_of("deck.lark")
    # Tree-less LALR: the transformer's callbacks run during the parse.  Its
    # file name and offsets are set by ``parse_text`` before each call (a deck
    # is parsed by one thread at a time; parsing is not re-entrant anyway).
    return Lark(text, parser="lalr", lexer="contextual", cache=cache_file("deck", text),
                maybe_placeholders=False, transformer=_TRANSFORMER)


_TRANSFORMER = _ToLines("<deck>", 1, 1)


def _syntax_error(exc: lark.exceptions.UnexpectedInput, text: str, file: str,
                  line0: int, col0: int, physical) -> DeckError:
    line = exc.line if exc.line and exc.line > 0 else text.count("\n")
    col = exc.column if exc.column and exc.column > 0 else 1
    lines = text.split("\n")
    src = lines[line - 1] if 0 < line <= len(lines) else ""
    ch = src[col - 1] if 0 < col <= len(src) else ""
    nxt = src[col] if col < len(src) else ""
    if isinstance(exc, lark.exceptions.UnexpectedCharacters):
        if ch in "\"'":
            msg = f"unterminated string: the quote {ch} must close on the same line"
        elif ch == "$" and nxt == "{":
            msg = "unterminated variable reference: '${' needs a closing '}'"
        elif ch == "$" and nxt == "(":
            msg = "unbalanced parentheses in '$(...)' (at most three nested levels)"
        elif ch == "$":
            msg = "'$' must start ${name} or $(expression)"
        elif ch == "&":
            msg = "'&' may only end a line, to continue it on the next one"
        elif ch == "=":
            msg = "missing value after '='"
        else:
            msg = f"unexpected character {ch!r}"
    else:
        tok = getattr(exc, "token", None)
        if tok is not None and tok.type in ("_WS", "_NL", "$END"):
            msg = "missing value after '='"
        else:
            msg = f"unexpected {str(tok)!r}" if tok is not None else "unexpected end of text"
    if line == 1:
        line, col = line0, col + col0 - 1
    else:
        line = line + line0 - 1
    return DeckError(msg, file=file, line=line, col=col, source_line=physical(line, src))


def parse_text(text: str, file: str = "<deck>", *, line0: int = 1, col0: int = 1,
               path: str = "") -> SourceFile:
    """Parse deck ``text`` into a ``SourceFile``.

    file: the name used in messages; line0/col0: where the text starts in
    that file (used for the commands quoted inside ``if``); path: the resolved
    file path (for ``include``/``jump`` relative to it).
    """
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.endswith("\n"):
        text += "\n"
    text_lines = text.split("\n")[:-1]

    def physical(line: int, fallback: str) -> str:
        return text_lines[line - 1] if line0 == 1 and 0 < line <= len(text_lines) else fallback

    parser = _deck_parser()
    _TRANSFORMER.file, _TRANSFORMER.line0, _TRANSFORMER.col0 = file, line0, col0
    try:
        commands = parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise _syntax_error(exc, text, file, line0, col0, physical) from None
    labels: dict[str, int] = {}
    for i, cmd in enumerate(commands):
        w = cmd.words
        if len(w) >= 2 and w[0].raw == "label" and w[1].literal and w[1].key is None:
            labels.setdefault(_unquote_literal(w[1]), i)
    return SourceFile(path=path, name=file, text_lines=text_lines, commands=commands, labels=labels)


def _unquote_literal(word: Word) -> str:
    return "".join(p.text[1:-1] if p.kind in ("sq", "dq") else p.text for p in word.pieces)


def parse_file(path: str, name: str | None = None) -> SourceFile:
    """Read and parse the deck file at ``path``; ``name`` is shown in messages
    (default: ``path`` as given).  Raises FileNotFoundError/OSError for I/O."""
    shown = name if name is not None else os.fspath(path)
    with open(path, "rb") as fh:
        data = fh.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _not_text(data, exc.start, shown) from None
    return parse_text(text, shown, path=os.path.abspath(path))


def _not_text(data: bytes, start: int, file: str) -> DeckError:
    """The DeckError of a deck file whose bytes at ``start`` are not UTF-8
    text (a binary file, or text in another encoding): line and column of
    the first bad byte, the line shown with the bad bytes replaced."""
    line = data.count(b"\n", 0, start) + 1
    begin = data.rfind(b"\n", 0, start) + 1
    end = data.find(b"\n", start)
    shown = data[begin:end if end >= 0 else len(data)].decode("utf-8", "replace")
    col = len(data[begin:start].decode("utf-8", "replace")) + 1
    return DeckError(f"not UTF-8 text: byte 0x{data[start]:02x} (a binary file, or text saved "
                     f"in another encoding; save the deck as UTF-8)",
                     file=file, line=line, col=col, source_line=shown)
