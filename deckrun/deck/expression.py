"""Arithmetic and logic expressions: ``$(...)``, equal-style variables, ``if``
conditions and ``run until`` conditions.

An expression is parsed once (grammar ``grammar/expr.lark``) into a small
tuple tree and evaluated many times (a ``run until`` condition is evaluated
every step).  Names are resolved at evaluation time by a ``Resolver``:
``v_NAME`` is the numeric value of deck variable NAME, ``pi`` is pi, any other
bare name is a *quantity* (a thermo keyword such as ``PE`` or ``phi``).
Comparisons and logic give 1.0 (true) or 0.0 (false).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Iterable

import lark
from lark import Lark

from .grammar_path import cache_file, grammar_file

#: functions callable in expressions -> (python function, number of arguments; -1 = two or more)
FUNCTIONS: dict[str, tuple[Callable, int]] = {
    "sqrt": (math.sqrt, 1), "exp": (math.exp, 1), "log": (math.log, 1),
    "sin": (math.sin, 1), "cos": (math.cos, 1), "tan": (math.tan, 1),
    "abs": (abs, 1), "min": (min, -1), "max": (max, -1),
}
CONSTANTS = {"pi": math.pi}


class ExpressionError(Exception):
    """A mistake in an expression; ``offset`` is the 0-based character offset
    of the offending part within the expression text, ``hint`` a suggestion."""

    def __init__(self, message: str, offset: int = 0, hint: str | None = None):
        super().__init__(message)
        self.message, self.offset, self.hint = message, offset, hint


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The closest match of ``name`` among ``candidates`` (difflib), or None."""
    found = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return found[0] if found else None


@lru_cache(maxsize=None)
def _expr_parser() -> Lark:
    text = grammar_file("expr.lark").read_text(encoding="utf-8")
    return Lark(text, parser="lalr", cache=cache_file("expr", text), propagate_positions=True,
                maybe_placeholders=False)


def _offset(node) -> int:
    meta = getattr(node, "meta", None)
    if meta is not None and not meta.empty:
        return meta.start_pos
    return getattr(node, "start_pos", 0) or 0


_BINARY = {"or_", "and_", "eq", "ne", "lt", "le", "gt", "ge", "add", "sub", "mul", "div", "pow"}


def _build(node):
    """lark tree -> nested tuples ``(op, offset, *children)``; names are checked later."""
    if isinstance(node, lark.Token):  # "+" unary collapses to its operand token? never a bare token
        return ("number", node.start_pos, float(node))
    op = node.data
    if op == "number":
        return ("number", _offset(node), float(node.children[0]))
    if op == "name":
        return ("name", _offset(node), str(node.children[0]))
    if op == "call":
        fname = node.children[0]
        args = tuple(_build(c) for c in node.children[1:] if c is not None)
        return ("call", fname.start_pos, str(fname), args)
    if op in ("neg", "not_"):
        return (op, _offset(node), _build(node.children[0]))
    if op == "unary":  # the "+x" alternative keeps the rule name
        return _build(node.children[0])
    if op in _BINARY:
        a, b = node.children
        return (op, _offset(b) if op in ("div", "pow") else _offset(node), _build(a), _build(b))
    raise AssertionError(f"unexpected expression node {op}")


@dataclass(frozen=True)
class Expression:
    """A parsed expression.

    text: the source text; names: bare quantity names used (e.g. ``{"PE"}``);
    variables: deck variables used through ``v_NAME``.
    """

    text: str
    tree: tuple
    names: frozenset[str]
    variables: frozenset[str]

    def evaluate(self, quantity: Callable[[str], float] | None = None,
                 variable: Callable[[str], float] | None = None) -> float:
        """Value of the expression (float; comparisons give 1.0 or 0.0).

        quantity(name) returns a thermo quantity, variable(name) a deck
        variable's numeric value.  Raises ExpressionError on division by zero,
        a domain error (sqrt/log of a negative, ...) or overflow.
        """
        return _eval(self.tree, quantity, variable)

    def truth(self, quantity=None, variable=None) -> bool:
        """True when the expression evaluates to a nonzero value."""
        return self.evaluate(quantity, variable) != 0.0


def compile_expression(text: str, allowed_names: Iterable[str] | None = None) -> Expression:
    """Parse ``text`` into an ``Expression``.

    allowed_names: the quantity names that may appear bare (None: any name is
    accepted here and must be resolvable at evaluation).  Raises
    ExpressionError (with the offset of the bad part) on a syntax error, an
    unknown function, a wrong argument count or an unknown name.
    """
    tree = _parse_cached(text)
    names: set[str] = set()
    variables: set[str] = set()
    allowed = None if allowed_names is None else frozenset(allowed_names)
    _check(tree, allowed, names, variables)
    return Expression(text, tree, frozenset(names), frozenset(variables))


@lru_cache(maxsize=4096)
def _parse_cached(text: str) -> tuple:
    if not text.strip():
        raise ExpressionError("empty expression", 0)
    try:
        return _build(_expr_parser().parse(text))
    except lark.exceptions.UnexpectedCharacters as exc:
        raise ExpressionError(f"unexpected character {text[exc.pos_in_stream]!r} in expression",
                              exc.pos_in_stream) from None
    except lark.exceptions.UnexpectedEOF:
        raise ExpressionError("incomplete expression: it ends where an operand was expected",
                              len(text.rstrip())) from None
    except lark.exceptions.UnexpectedToken as exc:
        tok = exc.token
        if tok.type == "$END":
            raise ExpressionError("incomplete expression: it ends where an operand was expected",
                                  len(text.rstrip())) from None
        raise ExpressionError(f"unexpected {str(tok)!r} in expression",
                              tok.start_pos or 0) from None


def _check(node, allowed, names, variables) -> None:
    op = node[0]
    if op == "name":
        name = node[2]
        if name in CONSTANTS:
            return
        if name.startswith("v_") and len(name) > 2:
            variables.add(name[2:])
            return
        if name in FUNCTIONS:
            raise ExpressionError(f"function '{name}' needs parentheses: {name}(...)", node[1])
        if allowed is not None and name not in allowed:
            raise ExpressionError(f"unknown name '{name}' in expression", node[1],
                                  closest(name, list(allowed) + list(CONSTANTS)))
        names.add(name)
        return
    if op == "call":
        fname, args = node[2], node[3]
        if fname not in FUNCTIONS:
            raise ExpressionError(f"unknown function '{fname}'", node[1], closest(fname, FUNCTIONS))
        nargs = FUNCTIONS[fname][1]
        if (nargs == -1 and len(args) < 2) or (nargs >= 0 and len(args) != nargs):
            want = "two or more arguments" if nargs == -1 else f"{nargs} argument"
            raise ExpressionError(f"function '{fname}' takes {want}, got {len(args)}", node[1])
        for a in args:
            _check(a, allowed, names, variables)
        return
    for child in node[2:]:
        if isinstance(child, tuple):
            _check(child, allowed, names, variables)


def _eval(node, quantity, variable) -> float:
    op = node[0]
    if op == "number":
        return node[2]
    if op == "name":
        name = node[2]
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name.startswith("v_"):
            if variable is None:
                raise ExpressionError(f"variable reference '{name}' is not allowed here", node[1])
            return variable(name[2:])
        if quantity is None:
            raise ExpressionError(f"unknown name '{name}' in expression", node[1])
        return quantity(name)
    if op == "call":
        fn = FUNCTIONS[node[2]][0]
        args = [_eval(a, quantity, variable) for a in node[3]]
        try:
            value = fn(*args)
        except ValueError:
            shown = ", ".join(format_number(a) for a in args)
            raise ExpressionError(f"domain error: {node[2]}({shown}) is not defined", node[1]) from None
        except OverflowError:
            shown = ", ".join(format_number(a) for a in args)
            raise ExpressionError(f"numerical overflow in {node[2]}({shown})", node[1]) from None
        return _finite(float(value), node)
    if op == "neg":
        return -_eval(node[2], quantity, variable)
    if op == "not_":
        return 0.0 if _eval(node[2], quantity, variable) != 0.0 else 1.0
    # short-circuit logic, so "v_n > 0 && 1/v_n < 2" is safe
    if op == "and_":
        return 1.0 if (_eval(node[2], quantity, variable) != 0.0
                       and _eval(node[3], quantity, variable) != 0.0) else 0.0
    if op == "or_":
        return 1.0 if (_eval(node[2], quantity, variable) != 0.0
                       or _eval(node[3], quantity, variable) != 0.0) else 0.0
    a = _eval(node[2], quantity, variable)
    b = _eval(node[3], quantity, variable)
    if op == "add":
        return _finite(a + b, node)
    if op == "sub":
        return _finite(a - b, node)
    if op == "mul":
        return _finite(a * b, node)
    if op == "div":
        if b == 0.0:
            raise ExpressionError("division by zero", node[1])
        return _finite(a / b, node)
    if op == "pow":
        if a == 0.0 and b < 0.0:
            raise ExpressionError("division by zero: 0 raised to a negative power", node[1])
        if a < 0.0 and not float(b).is_integer():
            raise ExpressionError(f"domain error: negative base {format_number(a)} raised to "
                                  f"the non-integer power {format_number(b)}", node[1])
        try:
            return _finite(a ** b, node)
        except OverflowError:
            raise ExpressionError("numerical overflow", node[1]) from None
    return {"eq": a == b, "ne": a != b, "lt": a < b, "le": a <= b,
            "gt": a > b, "ge": a >= b}[op] and 1.0 or 0.0


def _finite(value: float, node) -> float:
    if math.isinf(value) or math.isnan(value):
        raise ExpressionError("numerical overflow", node[1])
    return value


def format_number(value: float) -> str:
    """Text of a number as substituted into a deck: integers without a
    decimal point, others with 15 significant digits (LAMMPS's %.15g)."""
    if float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return "%.15g" % value
