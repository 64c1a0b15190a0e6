"""Substitution: a parsed ``Line`` -> ``Expanded`` command with plain-text
arguments, at the moment the line executes.

``${name}`` is replaced by the variable's text, ``$(expr)`` by the value of
the expression (``format_number``); both also inside "double quotes", never
inside 'single quotes'.  An unquoted word whose substitution contains blanks
becomes several arguments (``variable s string "1 2"`` then ``gravity ${s}``).
Every argument remembers where it was written and where it sits in the line
after substitution, for the caret of an error message.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable, Iterable

from deckrun.errors import DeckError
from .expression import ExpressionError, compile_expression, format_number
from .source import Line, Word
from .variables import NAME_RE, VariableError, VariableStore

# ${name} and $(expr) inside double quotes (same nesting limit as the grammar)
_INNER = re.compile(r"\$\{([^}\n]*)\}|\$\(((?:[^()\n]|\((?:[^()\n]|\((?:[^()\n]|\([^()\n]*\))*\))*\))*)\)")


@dataclass(slots=True)
class Arg:
    """One argument after substitution.

    text: its value (quotes removed); quoted: it was written in quotes (so it
    is never taken as a keyword name); key: the ``key`` of ``key=value``;
    line/col: where its word was written; ecol: its column in the line after
    substitution; word: the source word.
    """

    text: str
    quoted: bool
    key: str | None
    line: int
    col: int
    ecol: int
    word: Word

    def __str__(self) -> str:
        return self.text


@dataclass
class Expanded:
    """A command line after substitution: its arguments (the first is the
    command name) and what is needed to point at any of them."""

    line: Line
    args: list[Arg]
    physical: Callable[[int], str]
    expanded_lines: dict[int, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.args[0].text if self.args else ""

    def error(self, message: str, arg: Arg | None = None, hint: str | None = None,
              offset: int = 0) -> DeckError:
        """A DeckError pointing at ``arg`` (+ ``offset`` characters), or just
        past the end of the line when ``arg`` is None (a missing argument)."""
        if arg is None:
            last = self.line.words[-1]
            line, col = last.line, last.end_col + 1
            exp = self.expanded_lines.get(line)
            ecol = len(exp) + 2 if exp is not None else None
        else:
            line, col = arg.line, arg.col + offset
            exp = self.expanded_lines.get(line)
            ecol = arg.ecol + offset
        return DeckError(message, file=self.line.file, line=line, col=col,
                         source_line=self.physical(line), expanded_line=exp,
                         expanded_col=ecol, hint=hint)


def _position_error(line: Line, physical, message, lineno, col, hint=None) -> DeckError:
    return DeckError(message, file=line.file, line=lineno, col=col,
                     source_line=physical(lineno), hint=hint)


def expand(line: Line, variables: VariableStore, physical: Callable[[int], str],
           quantity: Callable[[str], float] | None = None,
           quantity_names: Iterable[str] | None = None, raw_from: int | None = None) -> Expanded:
    """Substitute variables and immediate expressions in ``line``.

    physical(lineno) returns the physical source line for messages;
    quantity/quantity_names resolve and validate bare names inside ``$(...)``;
    raw_from: words from this index on are left unsubstituted (the commands
    quoted in ``if``, substituted only when they run, as in LAMMPS).
    Raises DeckError at the offending ``${...}`` or ``$(...)``.
    """
    names = None if quantity_names is None else tuple(quantity_names)

    def var_text(name: str, lineno: int, col: int) -> str:
        if not NAME_RE.match(name):
            raise _position_error(line, physical, f"invalid variable name '{name}' in '${{...}}'",
                                  lineno, col)
        try:
            return variables.text(name)
        except VariableError as exc:
            raise _position_error(line, physical, exc.message, lineno, col, exc.hint) from None

    def immediate(expr: str, lineno: int, col: int) -> str:
        # col: column of the "$" of "$(": the expression text starts 2 further
        try:
            value = compile_expression(expr, names).evaluate(quantity, variables.number)
        except ExpressionError as exc:
            raise _position_error(line, physical, f"in $({expr}): {exc.message}", lineno,
                                  col + 2 + exc.offset, exc.hint) from None
        except VariableError as exc:
            raise _position_error(line, physical, f"in $({expr}): {exc.message}", lineno, col,
                                  exc.hint) from None
        return format_number(value)

    args: list[Arg] = []
    # physical line -> list of (start col, end col, replacement text) for the expanded view
    edits: dict[int, list[tuple[int, int, str]]] = {}
    changed_lines: set[int] = set()
    for index, word in enumerate(line.words):
        if raw_from is not None and index >= raw_from:
            value = "".join(p.text[1:-1] if p.kind in ("sq", "dq") else p.text for p in word.pieces)
            quoted = any(p.kind in ("sq", "dq") for p in word.pieces)
            edits.setdefault(word.line, []).append((word.col, word.end_col, word.raw))
            args.append(Arg(value, quoted, word.key, word.line, word.col, 0, word))
            continue
        parts: list[str] = []      # the value
        shown: list[str] = []      # the value as displayed in the expanded line
        quoted = False
        splittable = False
        for piece in word.pieces:
            pcol = word.value_col + piece.offset
            kind = piece.kind
            if kind in ("bare", "number"):
                parts.append(piece.text)
                shown.append(piece.text)
            elif kind == "sq":
                quoted = True
                parts.append(piece.text[1:-1])
                shown.append(piece.text)
            elif kind == "dq":
                quoted = True
                body = piece.text[1:-1]

                def sub(m, pcol=pcol):
                    col = pcol + 1 + m.start()
                    if m.group(1) is not None:
                        return var_text(m.group(1), word.line, col)
                    return immediate(m.group(2), word.line, col)
                text = _INNER.sub(sub, body) if "$" in body else body
                if text != body:
                    changed_lines.add(word.line)
                parts.append(text)
                shown.append('"' + text + '"')
            elif kind == "var":
                text = var_text(piece.text[2:-1], word.line, pcol)
                parts.append(text)
                shown.append(text)
                splittable = True
                changed_lines.add(word.line)
            else:  # imm
                text = immediate(piece.text[2:-1], word.line, pcol)
                parts.append(text)
                shown.append(text)
                changed_lines.add(word.line)
        value = "".join(parts)
        display = "".join(shown)
        if word.key is not None:
            display = f"{word.key}={display}"
        edits.setdefault(word.line, []).append((word.col, word.end_col, display))
        lead = len(word.key) + 1 if word.key is not None else 0
        if splittable and not quoted and word.key is None and (not value or any(c.isspace() for c in value)):
            # a substitution made several words (or none): one argument each
            for m in re.finditer(r"\S+", value):
                args.append(Arg(m.group(), False, None, word.line, word.col, m.start(), word))
        else:
            args.append(Arg(value, quoted, word.key, word.line, word.col, -lead, word))

    # rebuild each changed physical line with its words replaced, and place
    # every argument's caret column in it (ecol stored relative until now)
    expanded_lines: dict[int, str] = {}
    ecol_of: dict[tuple[int, int], int] = {}
    for lineno, spans in edits.items():
        src = physical(lineno)
        out, pos, shift = [], 1, 0
        for start, end, text in spans:
            if lineno in changed_lines:
                out.append(src[pos - 1:start - 1])
                out.append(text)
            ecol_of[(lineno, start)] = start + shift
            shift += len(text) - (end - start)
            pos = end
        if lineno in changed_lines:
            out.append(src[pos - 1:])
            expanded_lines[lineno] = "".join(out)
    for arg in args:
        base = ecol_of.get((arg.line, arg.col), arg.col)
        arg.ecol = base + max(arg.ecol, 0)
    return Expanded(line, args, physical, expanded_lines)
