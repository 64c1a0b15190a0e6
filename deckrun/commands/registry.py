"""The command registry: every deck command is a class registered by name.

Declaring a command (a new file under ``deckrun/commands/`` is picked up
automatically; no other file changes)::

    from deckrun.commands.registry import Command, command
    from deckrun.commands.schema import Float, Keyword, Param, Schema

    @command("gravity")
    class Gravity(Command):
        \"\"\"Set the body force per unit mass.

        Long description: paragraphs for docs/commands.md.
        \"\"\"
        schema = Schema(positional=[Param("gx", Float(), units="m/s^2"),
                                    Param("gy", Float(), units="m/s^2")])
        example = "gravity 0 -9.81"
        lammps = "fix gravity"
        lmgc90 = "bulk_behav.gravity"

        def run(self, args, ctx):
            ctx.sim.set_gravity(gx=args.gx, gy=args.gy)

Sub-commands: set ``subcommands = {"create": Schema(...), "read": Schema(...)}``
instead of ``schema``; ``args.subcommand`` says which was used.
``default_subcommand`` names the one used when the first word is not a
sub-command name (``run N`` vs ``run until ...``). ``subcommand_after = k``
puts the sub-command word after the first k positional arguments (``compute
ID STYLE ...``: k = 1, every sub-command schema starting with those k);
``subcommand_word`` names it in messages, ``subcommand_docs`` gives each a
line for the docs.

``check(args, ctx)`` runs for every command, also under ``--check``
(semantic checks, e.g. "undefined material"); ``run(args, ctx)`` runs only
in a real run (``control = True`` commands run under ``--check`` too: they
steer the deck).  ``ctx`` is the interpreter: ``ctx.sim`` the Simulation,
``ctx.resolve_input(path)``/``ctx.resolve_output(path)`` resolve paths,
``ctx.defined`` holds names declared so far (``ctx.defined["material"]``).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from typing import TYPE_CHECKING, Any, ClassVar

from deckrun.deck.expression import closest
from .schema import Args, Schema

if TYPE_CHECKING:
    from deckrun.deck.expand import Expanded

REGISTRY: dict[str, type["Command"]] = {}
_NOT_COMMAND_MODULES = {"registry", "schema", "docgen"}


class Command:
    """Base of every deck command.  Subclasses set the class attributes and
    override ``run`` (and ``check`` for semantic checks)."""

    name: ClassVar[str] = ""
    schema: ClassVar[Schema | None] = None
    subcommands: ClassVar[dict[str, Schema] | None] = None
    default_subcommand: ClassVar[str | None] = None
    #: positional arguments before the sub-command word (0: it comes first)
    subcommand_after: ClassVar[int] = 0
    #: what the sub-command word is called in messages ("style" for compute)
    subcommand_word: ClassVar[str] = "sub-command"
    #: one line of docs per sub-command (docs/commands.md)
    subcommand_docs: ClassVar[dict[str, str] | None] = None
    #: steers the deck (variable, include, jump, ...): runs under --check too
    control: ClassVar[bool] = False
    example: ClassVar[str] = ""
    lammps: ClassVar[str] = ""
    lmgc90: ClassVar[str] = ""
    #: docs order
    category: ClassVar[str] = "setup"

    @classmethod
    def summary(cls) -> str:
        """The one-line doc (first line of the docstring)."""
        return inspect.cleandoc(cls.__doc__ or "").split("\n", 1)[0].strip()

    @classmethod
    def long_doc(cls) -> str:
        """The long doc (the docstring after its first paragraph break)."""
        parts = inspect.cleandoc(cls.__doc__ or "").split("\n", 1)
        return parts[1].strip() if len(parts) > 1 else ""

    @classmethod
    def syntax(cls) -> list[str]:
        """Synopsis lines, one per sub-command."""
        if cls.subcommands:
            if cls.subcommand_after:
                return [s.syntax(cls.name, word=sub, at=cls.subcommand_after)
                        for sub, s in cls.subcommands.items()]
            return [s.syntax(cls.name if sub == cls.default_subcommand else f"{cls.name} {sub}")
                    for sub, s in cls.subcommands.items()]
        return [(cls.schema or Schema()).syntax(cls.name)]

    def parse(self, expanded: "Expanded") -> Args:
        """Validate the expanded line (``expanded.args[0]`` is the command
        name) into typed Args; raise DeckError on any mistake."""
        tokens = list(expanded.args[1:])
        if self.subcommands:
            names = list(self.subcommands)
            k = self.subcommand_after
            word = self.subcommand_word
            first = tokens[k] if len(tokens) > k else None
            if first is not None and not first.quoted and first.key is None and first.text in self.subcommands:
                sub = first.text
                tokens = tokens[:k] + tokens[k + 1:]
            elif self.default_subcommand is not None:
                sub = self.default_subcommand
            elif first is None:
                raise expanded.error(f"missing {word} for '{self.name}': expected "
                                     f"{' or '.join(names)}", None)
            else:
                raise expanded.error(f"unknown {word} '{first.text}' for '{self.name}'", first,
                                     closest(first.text, names))
            args = Args(self.name, sub, expanded)
            return self.subcommands[sub].parse(tokens, expanded, self.name, args)
        args = Args(self.name, None, expanded)
        return (self.schema or Schema()).parse(tokens, expanded, self.name, args)

    def check(self, args: Args, ctx: Any) -> None:
        """Semantic checks that need the deck's state; also run by --check."""

    def run(self, args: Args, ctx: Any) -> None:
        """Do the command (call the Simulation)."""


def command(name: str):
    """Class decorator: register ``cls`` as deck command ``name``."""

    def register(cls: type[Command]) -> type[Command]:
        if name in REGISTRY and REGISTRY[name] is not cls:
            raise RuntimeError(f"deck command {name!r} is registered twice "
                               f"({REGISTRY[name].__module__} and {cls.__module__})")
        if not (cls.__doc__ or "").strip():
            raise RuntimeError(f"deck command {name!r} needs a docstring (its one-line doc)")
        cls.name = name
        REGISTRY[name] = cls
        return cls

    return register


_loaded = False


def load_all() -> dict[str, type[Command]]:
    """Import every module of ``deckrun.commands`` (each registers its
    commands) and return the registry."""
    global _loaded
    if not _loaded:
        import deckrun.commands as pkg
        for info in pkgutil.iter_modules(pkg.__path__):
            if info.name not in _NOT_COMMAND_MODULES and not info.name.startswith("_"):
                importlib.import_module(f"deckrun.commands.{info.name}")
        _loaded = True
    return REGISTRY


def lookup(name: str) -> type[Command] | None:
    """The command class registered as ``name``, or None."""
    return load_all().get(name)


def command_names() -> list[str]:
    """All registered command names, sorted."""
    return sorted(load_all())
