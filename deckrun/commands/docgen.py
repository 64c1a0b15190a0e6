"""Generate ``docs/commands.md`` from the command schemas.

    python -m deckrun.commands.docgen > docs/commands.md

Each command gets LAMMPS-doc-like sections: Syntax, Arguments, Keywords
(with defaults and units), Examples, Description, Analogues.  A test fails
when the committed file differs from this output.
"""

from __future__ import annotations

import sys

from .registry import Command, load_all
from .schema import Choice, Schema

_CATEGORIES = [("control", "Control flow (carried out by the interpreter)"),
               ("setup", "Settings"), ("bodies", "Particles and walls"),
               ("protocol", "Protocol and running"), ("output", "Output")]


def _default(value, required: bool) -> str:
    if required:
        return "required"
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, tuple):
        return " ".join(_default(v, False) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _param_rows(params, rows, prefix: str = "") -> None:
    for p in params:
        rows.append(f"| `{prefix}{p.metavar}` | {_cell(p.type.describe())} | "
                    f"{_default(p.default, p.required)} | {p.units} | {_cell(p.doc)} |")
        if isinstance(p.type, Choice):
            for option, followers in p.type.followers.items():
                if followers:
                    _param_rows(followers, rows, prefix=f"{option} ")


def _schema_section(schema: Schema, out: list[str]) -> None:
    if schema.positional:
        out += ["", "| argument | type | default | units | meaning |", "|---|---|---|---|---|"]
        _param_rows(schema.positional, out)
    if schema.keywords:
        out += ["", "| keyword | values | default | units | meaning |", "|---|---|---|---|---|"]
        for k in schema.keywords:
            if k.is_flag:
                values = "flag"
            else:
                values = "; ".join(f"{p.metavar}: {p.type.describe()}" for p in k.params)
            default = "required" if k.required else ("absent" if k.is_flag else _default(k.default, False))
            group = f" (excludes the other keywords of group '{k.group}')" if k.group else ""
            units = k.units or (k.params[0].units if len(k.params) == 1 else "")
            out.append(f"| `{k.name}` | {_cell(values)} | {default} | {units} | {_cell(k.doc)}{group} |")


def _common_keywords(schemas) -> list:
    """The leading keywords every schema declares identically."""
    common = []
    for k in schemas[0].keywords:
        n = len(common)
        if all(len(s.keywords) > n and s.keywords[n] == k for s in schemas):
            common.append(k)
        else:
            break
    return common


def command_page(cls: type[Command]) -> str:
    """Markdown page of one command."""
    out = [f"## {cls.name}", "", cls.summary(), "", "**Syntax**", "", "```"]
    out += cls.syntax()
    out += ["```"]
    if cls.subcommands and cls.subcommand_after:
        # STYLE after the leading arguments (compute ID STYLE): what every
        # sub-command shares once, then each one's own keywords
        schemas = list(cls.subcommands.values())
        common = _common_keywords(schemas)
        out += ["", f"*Every {cls.subcommand_word}*"]
        _schema_section(Schema(schemas[0].positional, common), out)
        for sub, schema in cls.subcommands.items():
            lead = " ".join(p.metavar for p in schema.positional[:cls.subcommand_after])
            doc = (cls.subcommand_docs or {}).get(sub)
            out += ["", f"*`{cls.name} {lead} {sub}`*" + (f": {doc}" if doc else "")]
            _schema_section(Schema((), schema.keywords[len(common):]), out)
    elif cls.subcommands:
        for sub, schema in cls.subcommands.items():
            if sub != cls.default_subcommand:
                title = f"`{cls.name} {sub}`"
            else:
                title = f"`{cls.name}` (no sub-command word)"
            doc = (cls.subcommand_docs or {}).get(sub)
            out += ["", f"*{title}*" + (f": {doc}" if doc else "")]
            _schema_section(schema, out)
    elif cls.schema is not None:
        _schema_section(cls.schema, out)
    if cls.example:
        out += ["", "**Examples**", "", "```", cls.example, "```"]
    if cls.long_doc():
        out += ["", "**Description**", "", cls.long_doc()]
    out += ["", "**Analogues**", "", f"- LAMMPS: {cls.lammps or 'none'}", f"- LMGC90: {cls.lmgc90 or 'none'}"]
    return "\n".join(out) + "\n"


def generate() -> str:
    """The whole ``docs/commands.md``."""
    registry = load_all()
    out = ["# deckrun commands", "",
           "Generated from the command schemas by `python -m deckrun.commands.docgen > docs/commands.md`;",
           "do not edit by hand (a test checks that this file is current).",
           "The deck language itself (variables, expressions, include, loops) is in `deck.md`.",
           "Units are SI. A keyword is written `key value` or `key=value`, in any order.", ""]
    for cat, title in _CATEGORIES:
        names = sorted(n for n, c in registry.items() if c.category == cat)
        out.append(f"- {title}: " + ", ".join(f"[{n}](#{n.replace('_', '_')})" for n in names))
    out.append("")
    for cat, title in _CATEGORIES:
        names = sorted(n for n, c in registry.items() if c.category == cat)
        if not names:
            continue
        out += [f"# {title}", ""]
        for n in names:
            out.append(command_page(registry[n]))
    others = sorted(n for n, c in registry.items() if c.category not in dict(_CATEGORIES))
    for n in others:
        out.append(command_page(registry[n]))
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    sys.stdout.write(generate())
