"""Typed argument schemas: what a command accepts, declared once.

A command's ``Schema`` lists its positional ``Param``s (in order) and its
``Keyword``s (any order, ``key value`` or ``key=value``).  From the schema
come the parsing of a deck line into typed ``Args``, every "wrong type",
"out of range", "unknown keyword", "missing argument" message, ``--check``,
and the command's page in ``docs/commands.md``.

Example (a keyword taking two numbers, one taking a choice whose value
``polygon`` is followed by an integer)::

    Schema(
        positional=[Param("count", Int(min=1), doc="number of particles")],
        keywords=[
            Keyword("shape", Choice({"disk": [], "polygon": [Param("sides", Int(min=3))]}),
                    required=True, doc="particle shape"),
            Keyword("spread", [Param("min", Float(gt=0)), Param("max", Float(gt=0))],
                    default=(1.0, 1.0), doc="diameter range, relative to D"),
            Keyword("rigid", None, group="body", doc="a flag: no value"),
        ])
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from deckrun.deck.expand import Arg, Expanded
from deckrun.deck.expression import ExpressionError, closest, compile_expression

REQUIRED = object()  # sentinel default: the argument must be given


class ConversionError(Exception):
    """A value that does not fit its type.

    kind: ``type`` (not parseable: ``expected`` says what was), ``range``
    (parsed but outside the allowed range: ``expected`` is the constraint),
    ``choice`` (not one of the options); hint: a suggestion; offset: column
    offset of the bad part inside the value (expressions).
    """

    def __init__(self, kind: str, expected: str, hint: str | None = None, offset: int = 0,
                 message: str | None = None):
        super().__init__(expected)
        self.kind, self.expected, self.hint, self.offset, self.message = kind, expected, hint, offset, message


# ---------------------------------------------------------------- types

class ArgType:
    """Base of argument types: ``convert`` text -> value, ``describe`` for docs."""

    label = "value"

    def convert(self, text: str) -> Any:
        return text

    def describe(self) -> str:
        return self.label


def _fmt(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Int(ArgType):
    """An integer, optionally bounded: ``min <= value <= max``."""

    min: int | None = None
    max: int | None = None
    label = "int"

    def constraint(self) -> str:
        if self.max is None:
            if self.min == 1:
                return "a positive integer"
            if self.min == 0:
                return "a non-negative integer"
            if self.min is not None:
                return f">= {self.min}"
            return "an integer"
        if self.min is None:
            return f"<= {self.max}"
        return f"in [{self.min}, {self.max}]"

    def convert(self, text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:
                f = float(text)
            except ValueError:
                c = self.constraint()
                raise ConversionError("type", c if c.startswith("a") else "an integer") from None
            if not (math.isfinite(f) and f.is_integer()):
                c = self.constraint()
                raise ConversionError("type", c if c.startswith("a") else "an integer")
            value = int(f)
        if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
            raise ConversionError("range", self.constraint())
        return value

    def describe(self) -> str:
        c = self.constraint()
        return "int" if c == "an integer" else f"int, {c}"


#: the magnitudes a deck number may have (or 0): a length, modulus, density,
#: time or tolerance outside them is a typo, and its square or fourth power
#: (areas, inertias, stiffness) would overflow or underflow float64 in the engine
FLOAT_MAGNITUDE = (1e-30, 1e30)


@dataclass(frozen=True)
class Float(ArgType):
    """A finite real number with optional bounds: gt/ge (lower), lt/le
    (upper); its magnitude, unless 0, within :data:`FLOAT_MAGNITUDE`."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    label = "float"

    def constraint(self) -> str:
        lo = (f"({_fmt(self.gt)}" if self.gt is not None else
              f"[{_fmt(self.ge)}" if self.ge is not None else None)
        hi = (f"{_fmt(self.lt)})" if self.lt is not None else
              f"{_fmt(self.le)}]" if self.le is not None else None)
        if lo and hi:
            return f"in {lo}, {hi}"
        if lo:
            return (f"> {_fmt(self.gt)}" if self.gt is not None else f">= {_fmt(self.ge)}")
        if hi:
            return (f"< {_fmt(self.lt)}" if self.lt is not None else f"<= {_fmt(self.le)}")
        return ""

    def convert(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise ConversionError("type", "a number") from None
        if not math.isfinite(value):
            raise ConversionError("type", "a finite number")
        small, large = FLOAT_MAGNITUDE
        if value != 0 and not small <= abs(value) <= large:
            raise ConversionError("range", f"0 or of magnitude in [{small:g}, {large:g}]")
        if ((self.gt is not None and not value > self.gt) or (self.ge is not None and not value >= self.ge)
                or (self.lt is not None and not value < self.lt) or (self.le is not None and not value <= self.le)):
            raise ConversionError("range", self.constraint())
        return value

    def describe(self) -> str:
        c = self.constraint()
        return f"float {c}".strip() if c.startswith(("<", ">")) else (f"float in {c[3:]}" if c else "float")


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")


@dataclass(frozen=True)
class Str(ArgType):
    """Text; with ``identifier=True`` a name of letters, digits, ``_`` and ``-``."""

    identifier: bool = False
    label = "string"

    def convert(self, text: str) -> str:
        if self.identifier and not _NAME.match(text):
            raise ConversionError("type", "a name (a letter, then letters, digits, '_' or '-')")
        return text

    def describe(self) -> str:
        return "name" if self.identifier else "string"


@dataclass(frozen=True)
class Bool(ArgType):
    """yes/no (also true/false, on/off, 1/0)."""

    label = "yes|no"
    _TRUE = ("yes", "true", "on", "1")
    _FALSE = ("no", "false", "off", "0")

    def convert(self, text: str) -> bool:
        low = text.lower()
        if low in self._TRUE:
            return True
        if low in self._FALSE:
            return False
        raise ConversionError("choice", "yes or no", closest(low, ("yes", "no")))


@dataclass(frozen=True)
class PathArg(ArgType):
    """A file path.  kind ``input``: resolved against the deck's folder;
    ``output``: against the output folder (``-o``).  The handler resolves it."""

    kind: str = "input"
    label = "path"

    def convert(self, text: str) -> str:
        if not text:
            raise ConversionError("type", "a file path")
        return text

    def describe(self) -> str:
        return f"path ({self.kind}: relative to the {'deck' if self.kind == 'input' else 'output folder'})"


class Choice(ArgType):
    """One of fixed words; a word may be followed by its own parameters
    (``Choice({"disk": [], "polygon": [Param("sides", Int(min=3))]})``)."""

    label = "choice"

    def __init__(self, options: Iterable[str] | dict[str, Sequence["Param"]]):
        if isinstance(options, dict):
            self.followers = {k: tuple(v) for k, v in options.items()}
        else:
            self.followers = {k: () for k in options}
        self.options = tuple(self.followers)

    def convert(self, text: str) -> str:
        if text not in self.followers:
            raise ConversionError("choice", "one of " + ", ".join(self.options), closest(text, self.options))
        return text

    def describe(self) -> str:
        parts = []
        for opt, params in self.followers.items():
            parts.append(" ".join([opt] + [p.metavar for p in params]))
        return " | ".join(parts)


class Expr(ArgType):
    """An expression (``grammar/expr.lark``) whose bare names must be in
    ``names`` (None: any); the value is a compiled ``Expression``."""

    label = "expression"

    def __init__(self, names: Iterable[str] | None = None, what: str = "expression"):
        self.names = None if names is None else tuple(names)
        self.what = what

    def convert(self, text: str):
        try:
            return compile_expression(text, self.names)
        except ExpressionError as exc:
            raise ConversionError("expr", self.what, exc.hint, exc.offset, exc.message) from None

    def describe(self) -> str:
        return self.what


# ---------------------------------------------------------------- declarations

@dataclass(frozen=True)
class Param:
    """One value slot.

    name: attribute name in ``Args`` (and in messages); type: an ArgType;
    default: REQUIRED or a value (None allowed: "not given"); nargs: None (one
    word), "+" (one or more), "*" (zero or more), "rest" (all remaining words
    up to a keyword, joined by blanks, e.g. a condition); units: SI units for
    the docs; doc: one line for the docs; metavar: how the docs name it.
    """

    name: str
    type: ArgType = field(default_factory=Str)
    default: Any = REQUIRED
    nargs: str | None = None
    units: str = ""
    doc: str = ""
    metavar: str = ""

    def __post_init__(self):
        if not self.metavar:
            object.__setattr__(self, "metavar", self.name.upper() if self.name.islower() else self.name)

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Keyword:
    """A ``key value...`` option.

    value: an ArgType (one value, named like the keyword), a list of Params
    (several values: ``Args`` holds a tuple), or None (a flag: True when
    given); default: the value when absent (flags: False); required: the
    keyword must be given; group: keywords sharing a group exclude each other.
    """

    name: str
    value: ArgType | Sequence[Param] | None = None
    default: Any = None
    required: bool = False
    units: str = ""
    doc: str = ""
    group: str | None = None
    params: tuple[Param, ...] = field(init=False)

    def __post_init__(self):
        if self.value is None:
            params: tuple[Param, ...] = ()
        elif isinstance(self.value, ArgType):
            params = (Param(attr_name(self.name), self.value, units=self.units,
                            metavar=_metavar(self.name)),)
        else:
            params = tuple(self.value)
        object.__setattr__(self, "params", params)

    @property
    def is_flag(self) -> bool:
        return not self.params


def _metavar(name: str) -> str:
    return attr_name(name).upper()


def attr_name(name: str) -> str:
    """Python attribute name of a parameter or keyword (``particle-wall`` -> ``particle_wall``)."""
    return name.replace("-", "_")


class Args:
    """Validated, typed arguments of one command line.

    Attribute access gives values (``args.diameter``); ``given`` holds the
    names the deck wrote explicitly; ``token(name)`` the source argument (for
    an error at that position: ``args.error(name, message)``).
    """

    def __init__(self, command: str, subcommand: str | None, expanded: Expanded | None):
        self._values: dict[str, Any] = {}
        self._tokens: dict[str, Arg] = {}
        self.command = command
        self.subcommand = subcommand
        self.expanded = expanded
        self.given: set[str] = set()

    def __getattr__(self, name: str) -> Any:
        values = self.__dict__.get("_values")
        if values is not None and name in values:
            return values[name]
        raise AttributeError(name)

    def __getitem__(self, name: str) -> Any:
        return self._values[attr_name(name)]

    def set(self, name: str, value: Any, token: Arg | None = None) -> None:
        name = attr_name(name)
        self._values[name] = value
        if token is not None:
            self._tokens[name] = token
            self.given.add(name)

    def token(self, name: str) -> Arg | None:
        return self._tokens.get(attr_name(name))

    def as_dict(self) -> dict[str, Any]:
        return dict(self._values)

    def error(self, name: str | None, message: str, hint: str | None = None):
        """A DeckError pointing at argument ``name`` (or the command name)."""
        token = self.token(name) if name else None
        if token is None and self.expanded is not None and self.expanded.args:
            token = self.expanded.args[0]
        from deckrun.errors import DeckError
        if self.expanded is None:
            return DeckError(message, hint=hint)
        return self.expanded.error(message, token, hint)

    def __repr__(self) -> str:
        return f"Args({self.command!r}, {self._values!r})"


@dataclass
class Schema:
    """Positional parameters then keywords of one command (or sub-command)."""

    positional: Sequence[Param] = ()
    keywords: Sequence[Keyword] = ()
    #: old keyword -> its new name: an old deck gets an error naming the new one
    renamed: Mapping[str, str] = field(default_factory=dict)

    def keyword(self, name: str) -> Keyword | None:
        for k in self.keywords:
            if k.name == name:
                return k
        return None

    def syntax(self, prefix: str, word: str | None = None, at: int = 0) -> str:
        """One-line synopsis, e.g. ``particles create N shape S diameter D [spread MIN MAX]``;
        ``word`` (a sub-command) is written after the first ``at`` positionals."""
        parts = [prefix]
        for k, p in enumerate(self.positional):
            if word is not None and k == at:
                parts.append(word)
            parts.append(_param_syntax(p))
        if word is not None and at >= len(self.positional):
            parts.append(word)
        for k in self.keywords:
            text = " ".join([k.name] + [_param_syntax(p, keyword=True) for p in k.params])
            parts.append(text if k.required else f"[{text}]")
        return " ".join(parts)

    # ------------------------------------------------------------ parsing

    def parse(self, tokens: list[Arg], expanded: Expanded, label: str,
              args: Args | None = None) -> Args:
        """Validate ``tokens`` (the words after the command/sub-command name)
        against this schema; raise DeckError with the position of the culprit."""
        args = args if args is not None else Args(label, None, expanded)
        kwmap = {k.name: k for k in self.keywords}
        for p in self.positional:
            _init_defaults(p, args)
        for k in self.keywords:
            args.set(k.name, False if k.is_flag else k.default)
            for p in k.params:
                if len(k.params) == 1:
                    _init_followers(p, args)
                else:
                    _init_defaults(p, args, store=False)

        def is_keyword(tok: Arg) -> bool:
            return not tok.quoted and (tok.key is not None or tok.text in kwmap)

        state = _Cursor(tokens, expanded, label, is_keyword)
        for p in self.positional:
            state.take(p, args, positional=True)

        seen: dict[str, Arg] = {}
        groups: dict[str, tuple[str, Arg]] = {}
        while state.i < len(tokens):
            tok = tokens[state.i]
            name = tok.key if tok.key is not None else tok.text
            kw = kwmap.get(name) if not tok.quoted else None
            if kw is None:
                if not self.keywords:
                    raise expanded.error(f"too many arguments for '{label}': unexpected '{tok.text}'", tok)
                if tok.key is None and (tok.quoted or _looks_numeric(tok.text)):
                    raise expanded.error(f"unexpected argument '{tok.text}' for '{label}': expected a keyword "
                                         f"({', '.join(kwmap)})", tok)
                if name in self.renamed:
                    raise expanded.error(f"keyword '{name}' of '{label}' is now called "
                                         f"'{self.renamed[name]}'", tok)
                raise expanded.error(f"unknown keyword '{name}' for '{label}'", tok,
                                     closest(name, kwmap))
            if name in seen:
                raise expanded.error(f"keyword '{name}' given twice for '{label}'", tok)
            if kw.group is not None:
                if kw.group in groups:
                    other = groups[kw.group][0]
                    raise expanded.error(f"keywords '{other}' and '{name}' of '{label}' exclude each other", tok)
                groups[kw.group] = (name, tok)
            seen[name] = tok
            if kw.is_flag:
                if tok.key is not None:
                    raise expanded.error(f"keyword '{name}' of '{label}' is a flag and takes no value", tok)
                args.set(kw.name, True, tok)
                state.i += 1
                continue
            if tok.key is not None:
                # key=value: the value is the rest of this word
                value_tok = Arg(tok.text, tok.quoted, None, tok.line, tok.word.value_col,
                                tok.ecol + len(tok.key) + 1, tok.word)
                tokens[state.i] = value_tok
            else:
                state.i += 1
            values = []
            for p in kw.params:
                values.append(state.take(p, args, keyword=kw))
            if len(kw.params) == 1:
                args.set(kw.name, values[0], tok)
            else:
                args.set(kw.name, tuple(values), tok)
        for k in self.keywords:
            if k.required and k.name not in seen:
                raise expanded.error(f"missing required keyword '{k.name}' for '{label}'", None)
        return args


def _param_syntax(p: Param, keyword: bool = False) -> str:
    if isinstance(p.type, Choice) and len(p.type.options) <= 4:
        core = "|".join(p.type.options)
        if any(p.type.followers.values()):
            core = " | ".join(" ".join([o] + [f.metavar for f in fs]) for o, fs in p.type.followers.items())
    else:
        core = p.metavar
    if p.nargs in ("+", "rest"):
        core += " ..."
    elif p.nargs == "*":
        core = f"[{core} ...]"
    if not p.required and not keyword and p.nargs != "*":
        core = f"[{core}]"
    return core


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _init_defaults(p: Param, args: Args, store: bool = True) -> None:
    if store:
        args.set(p.name, None if p.required else p.default)
    _init_followers(p, args)


def _init_followers(p: Param, args: Args) -> None:
    if isinstance(p.type, Choice):
        for params in p.type.followers.values():
            for f in params:
                if attr_name(f.name) not in args._values:
                    args.set(f.name, None if f.required else f.default)
                _init_followers(f, args)


class _Cursor:
    """Walks the argument list, converting values into ``Args``."""

    def __init__(self, tokens, expanded, label, is_keyword):
        self.tokens, self.expanded, self.label, self.is_keyword = tokens, expanded, label, is_keyword
        self.i = 0

    def _what(self, p: Param, keyword: Keyword | None) -> str:
        if keyword is not None and len(keyword.params) > 1:
            return f"'{p.name}' of keyword '{keyword.name}'"
        if keyword is not None:
            return f"'{keyword.name}'"
        return f"'{p.name}'"

    def _convert(self, p: Param, tok: Arg, keyword: Keyword | None):
        try:
            return p.type.convert(tok.text)
        except ConversionError as exc:
            if keyword is not None and self.is_keyword(tok):
                raise self.expanded.error(f"missing value for {self._what(p, keyword)} of '{self.label}'",
                                          tok) from None
            raise self._conversion_error(exc, p, tok, keyword) from None

    def _conversion_error(self, exc: ConversionError, p: Param, tok: Arg, keyword, offset_map=None):
        what = self._what(p, keyword)
        if exc.kind == "range":
            msg = f"value out of range for {what} of '{self.label}': {tok.text} is not {exc.expected}"
        elif exc.kind == "choice":
            msg = f"invalid value '{tok.text}' for {what} of '{self.label}': expected {exc.expected}"
        elif exc.kind == "expr":
            msg = f"invalid {exc.expected} for '{self.label}': {exc.message}"
        else:
            msg = f"wrong type for {what} of '{self.label}': expected {exc.expected}, got '{tok.text}'"
        if offset_map is not None:
            tok, off = offset_map(exc.offset)
        else:
            off = exc.offset + (1 if tok.quoted and exc.offset else 0)
        return self.expanded.error(msg, tok, exc.hint, offset=off)

    def take(self, p: Param, args: Args, positional: bool = False, keyword: Keyword | None = None):
        tokens = self.tokens
        if p.nargs is None:
            at_end = self.i >= len(tokens)
            tok = None if at_end else tokens[self.i]
            stop = tok is not None and tok.key is not None and positional
            if not p.required and tok is not None and self.is_keyword(tok):
                stop = True
            if at_end or stop:
                if p.required:
                    if keyword is not None:
                        raise self.expanded.error(f"missing value for {self._what(p, keyword)} of "
                                                  f"'{self.label}'", tok)
                    raise self.expanded.error(f"missing required argument '{p.name}' for '{self.label}'", tok)
                return p.default
            value = self._convert(p, tok, keyword)
            self.i += 1
            if positional or (keyword is not None and len(keyword.params) > 1):
                args.set(p.name, value, tok)
            if isinstance(p.type, Choice):
                for f in p.type.followers[value]:
                    args.set(f.name, self.take(f, args, positional=positional), self.tokens[self.i - 1]
                             if self.i - 1 < len(self.tokens) else None)
            return value
        # several words
        start = self.i
        while self.i < len(tokens) and not self.is_keyword(tokens[self.i]):
            self.i += 1
        group = tokens[start:self.i]
        if not group and p.nargs in ("+", "rest") and p.required:
            tok = tokens[self.i] if self.i < len(tokens) else None
            raise self.expanded.error(f"missing required argument '{p.name}' for '{self.label}'", tok)
        if p.nargs == "rest":
            if not group:
                value = p.default if not p.required else None
            else:
                text = " ".join(t.text for t in group)
                starts, pos = [], 0
                for t in group:
                    starts.append(pos)
                    pos += len(t.text) + 1

                def offset_map(off, group=group, starts=starts):
                    k = max(j for j, s in enumerate(starts) if s <= off) if group else 0
                    t = group[k]
                    return t, off - starts[k] + (1 if t.quoted else 0)
                try:
                    value = p.type.convert(text)
                except ConversionError as exc:
                    fake = Arg(text, False, None, group[0].line, group[0].col, group[0].ecol, group[0].word)
                    raise self._conversion_error(exc, p, fake, keyword, offset_map) from None
        else:
            value = tuple(self._convert(p, t, keyword) for t in group)
        if positional:
            args.set(p.name, value, group[0] if group else None)
        return value
