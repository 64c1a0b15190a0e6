"""Deck variables with LAMMPS semantics (styles index, loop, string, equal).

* ``index`` and ``loop`` variables hold a list of values; ``next`` advances
  them.  Defining one that already exists is silently ignored — this is how
  ``-var NAME VALUE`` on the command line wins over the deck's default.
* ``string`` holds one text; redefining replaces it.
* ``equal`` holds an expression, evaluated each time it is referenced.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable

from .expression import Expression, ExpressionError, format_number

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
STYLES = ("index", "loop", "string", "equal")


class VariableError(Exception):
    """A variable misuse (undefined, not numeric, redefined with another style, ...)."""

    def __init__(self, message: str, hint: str | None = None):
        super().__init__(message)
        self.message, self.hint = message, hint


class LoopValues:
    """The values of a ``loop`` variable, ``first .. last`` as text (zero-padded
    to ``width``), made one at a time: a loop of 10^9 values takes no memory."""

    def __init__(self, first: int, last: int, width: int = 0):
        self.first, self.last, self.width = first, last, width

    def __len__(self) -> int:
        return self.last - self.first + 1

    def __getitem__(self, index: int) -> str:
        if not 0 <= index < len(self):
            raise IndexError(index)
        return str(self.first + index).zfill(self.width)

    def __iter__(self):
        return (self[i] for i in range(len(self)))


@dataclass
class Variable:
    """One deck variable: its style, values (index/loop/string) or expression (equal)."""

    name: str
    style: str
    values: list[str] | LoopValues = field(default_factory=list)
    index: int = 0
    expression: Expression | None = None
    from_command_line: bool = False


class VariableStore:
    """All variables of a running deck.

    quantity: resolves bare names in equal-style expressions (thermo keywords);
    set by the interpreter to ask the Simulation.
    """

    def __init__(self, quantity: Callable[[str], float] | None = None):
        self._vars: dict[str, Variable] = {}
        self.quantity = quantity
        self._evaluating: list[str] = []

    def __contains__(self, name: str) -> bool:
        return name in self._vars

    def names(self) -> list[str]:
        """Names of the defined variables, in definition order."""
        return list(self._vars)

    def get(self, name: str) -> Variable | None:
        return self._vars.get(name)

    def set_command_line(self, name: str, values: list[str]) -> None:
        """Define index variable ``name`` from ``-var NAME VALUE...``."""
        if not NAME_RE.match(name):
            raise VariableError(f"invalid variable name '{name}' on the command line")
        self._vars[name] = Variable(name, "index", list(values), from_command_line=True)

    def define(self, name: str, style: str, values: list[str] | None = None,
               expression: Expression | None = None) -> bool:
        """Define or redefine a variable; returns False when the definition is
        ignored (index/loop that already exists, LAMMPS semantics)."""
        old = self._vars.get(name)
        if old is not None:
            if style in ("index", "loop") and old.style in ("index", "loop"):
                return False
            if old.style != style:
                where = " on the command line" if old.from_command_line else ""
                raise VariableError(f"cannot redefine variable '{name}' (style {old.style}{where}) "
                                    f"as style {style}")
        kept = values if isinstance(values, LoopValues) else list(values or [])
        self._vars[name] = Variable(name, style, kept, expression=expression)
        return True

    def delete(self, name: str) -> None:
        self._vars.pop(name, None)

    def _lookup(self, name: str) -> Variable:
        var = self._vars.get(name)
        if var is None:
            from .expression import closest
            raise VariableError(f"undefined variable '{name}'", closest(name, self._vars))
        return var

    def text(self, name: str) -> str:
        """The text substituted for ``${name}``."""
        var = self._lookup(name)
        if var.style == "equal":
            return format_number(self._evaluate(var))
        return var.values[var.index]

    def number(self, name: str) -> float:
        """The numeric value of ``v_name`` in an expression."""
        var = self._lookup(name)
        if var.style == "equal":
            return self._evaluate(var)
        text = var.values[var.index]
        try:
            return float(text)
        except ValueError:
            raise VariableError(f"variable '{name}' is not a number: its value is '{text}'") from None

    def _evaluate(self, var: Variable) -> float:
        if var.name in self._evaluating:
            chain = " -> ".join(self._evaluating + [var.name])
            raise VariableError(f"variable '{var.name}' refers to itself ({chain})")
        self._evaluating.append(var.name)
        try:
            return var.expression.evaluate(self.quantity, self.number)
        except ExpressionError as exc:
            raise VariableError(f"in variable '{var.name}' = {var.expression.text}: {exc.message}") from None
        finally:
            self._evaluating.pop()

    def next(self, names: list[str]) -> bool:
        """Advance index/loop variables ``names``; returns True when one is
        exhausted (it is then deleted, as in LAMMPS, so it can be redefined)."""
        exhausted = []
        for name in names:
            var = self._lookup(name)
            if var.style not in ("index", "loop"):
                raise VariableError(f"'next' needs an index or loop variable; '{name}' is {var.style}")
            var.index += 1
            if var.index >= len(var.values):
                exhausted.append(name)
        for name in exhausted:
            del self._vars[name]
        return bool(exhausted)
