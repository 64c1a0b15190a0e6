"""The cases of a sweep: the cartesian product of ``-var`` values and/or the
rows of a table file, each with a folder name made of its variables.

Table files: a header line of variable names, then one row of values per
case; columns separated by commas (CSV, quotes allowed), tabs (TSV) or
blanks, whichever the header uses; blank lines and lines starting with
``#`` are skipped. Rows and ``-var`` products combine: every row with every
combination of the ``-var`` values.

Folder names: ``NAME=VALUE`` joined by ``_``, for the table's columns and
the ``-var`` variables given more than one value (all variables when none
varies), e.g. ``mu=0.1_shape=disk``; characters other than letters,
digits and ``.+-=`` become ``_``.
"""

from __future__ import annotations

import csv
import io
import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

from deckrun.errors import DeckError

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_UNSAFE = re.compile(r"[^A-Za-z0-9.+\-=]")


@dataclass(frozen=True)
class Case:
    """One run of the sweep: its folder name and its variables (name ->
    value, in the order they are passed as ``-var NAME VALUE``)."""

    name: str
    variables: dict = field(hash=False, compare=True)

    def var_args(self) -> list[str]:
        """``-var NAME VALUE`` arguments of the deckrun command line."""
        args: list[str] = []
        for k, v in self.variables.items():
            args += ["-var", k, v]
        return args


def read_table(path) -> tuple[list[str], list[list[str]]]:
    """Header (variable names) and rows (values, as text) of table ``path``;
    DeckError naming the file and line for a missing file, a ragged row or
    a bad variable name."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DeckError(f"sweep: table file not found: '{path}'") from None
    except OSError as err:
        raise DeckError(f"sweep: cannot read table '{path}': {err.strerror}") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise DeckError(f"sweep: table '{path}' is empty (it needs a header of variable names)")
    head = lines[0][1]
    if "," in head:
        def split(line):
            return [c.strip() for c in next(csv.reader(io.StringIO(line)))]
    elif "\t" in head:
        def split(line):
            return [c.strip() for c in line.split("\t")]
    else:
        def split(line):
            return line.split()
    header = split(head)
    for name in header:
        if not _NAME.match(name):
            raise DeckError(f"sweep: {path}:{lines[0][0]}: '{name}' is not a variable name "
                            f"(letters, digits, _; the first line is the header)")
    if len(set(header)) != len(header):
        raise DeckError(f"sweep: {path}:{lines[0][0]}: a variable appears twice in the header")
    rows = []
    for n, line in lines[1:]:
        row = split(line)
        if len(row) != len(header):
            raise DeckError(f"sweep: {path}:{n}: {len(row)} values for {len(header)} "
                            f"variables ({' '.join(header)})")
        rows.append(row)
    if not rows:
        raise DeckError(f"sweep: table '{path}' has a header but no rows")
    return header, rows


def _safe(text: str) -> str:
    return _UNSAFE.sub("_", text) or "_"


def build_cases(variables: dict[str, list[str]], table: tuple[list[str], list[list[str]]] | None = None
                ) -> list[Case]:
    """The cases: every table row (if any) times the cartesian product of
    the ``variables`` values (the first variable varies slowest)."""
    for name, values in variables.items():
        if not _NAME.match(name):
            raise DeckError(f"sweep: -var {name}: not a variable name")
        if not values:
            raise DeckError(f"sweep: -var {name} needs at least one value")
    header, rows = table if table is not None else ([], [[]])
    both = set(header) & set(variables)
    if both:
        raise DeckError(f"sweep: variable(s) {', '.join(sorted(both))} given both in the table "
                        f"and with -var")
    names = list(variables)
    named = list(header) + [n for n in names if len(variables[n]) > 1]
    if not named:
        named = names
    cases, seen = [], {}
    for row in rows:
        for combo in itertools.product(*(variables[n] for n in names)):
            values = dict(zip(header, row))
            values.update(zip(names, combo))
            base = "_".join(f"{_safe(k)}={_safe(values[k])}" for k in named) or "case"
            n = seen.get(base, 0) + 1
            seen[base] = n
            cases.append(Case(base if n == 1 else f"{base}_{n}", values))
    return cases


def parse_var_options(items: list[list[str]]) -> dict[str, list[str]]:
    """``-var NAME V1 V2 ...`` options (argparse lists) -> name -> values."""
    out: dict[str, list[str]] = {}
    for item in items:
        if len(item) < 2:
            raise DeckError(f"sweep: -var {item[0]} needs at least one value: -var NAME V1 V2 ...")
        if item[0] in out:
            raise DeckError(f"sweep: -var {item[0]} is given twice")
        out[item[0]] = list(item[1:])
    return out
