"""The deck interpreter: reads deck files, owns control flow (variable,
include, label, jump, next, if, print, log, echo, quit) and hands every
other command, validated by its schema, to its handler with the Simulation.

Execution model (as LAMMPS): a stack of open files, each with a read
position; ``include`` pushes a file, the end of a file pops it, ``jump``
moves the read position (or replaces the current file).  Substitution of
``${...}``/``$(...)`` happens when a line executes, so loops see the
current values.

Under ``check=True`` every line is parsed, substituted and validated
against its command's schema, control flow is followed (bounded, so loops
terminate), and no engine handler runs.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from deckrun import __version__
from deckrun.commands.registry import command_names, lookup
from deckrun.deck.expand import expand
from deckrun.deck.expression import ExpressionError, closest
from deckrun.deck.parser import parse_file, parse_text
from deckrun.deck.source import Line, SourceFile
from deckrun.deck.variables import LoopValues, VariableError, VariableStore
from deckrun.errors import DeckError, DeckrunError, FileAccessError
from deckrun.simulation import THERMO_KEYWORDS, Simulation

#: under --check, how often one jump is followed before the loop is assumed validated
CHECK_JUMP_LIMIT = 1000
#: under --check, total lines executed before jumps stop being followed
CHECK_LINE_LIMIT = 1_000_000
MAX_INCLUDE_DEPTH = 64
#: the most values of a ``loop`` variable (they are made one at a time)
MAX_LOOP_VALUES = 10 ** 15


@dataclass(frozen=True)
class CommandCall:
    """One command about to run or just run: its class instance, parsed
    arguments, name as written, source line and executed-line ordinal."""

    command: object
    args: object
    name: str
    line: Line
    ordinal: int


@dataclass
class _Frame:
    source: SourceFile
    folder: Path     # folder of the file, for relative include/jump/input paths
    index: int = 0


class Interpreter:
    """Runs decks against a Simulation.

    simulation: the Simulation (default: a new one writing to output_dir);
    variables: command-line ``-var`` values, name -> list of values;
    check: validate only (see module doc); echo: print each command;
    log: path of the log file (relative to output_dir) or None;
    output_dir: folder for relative output paths; stdout: where print/echo go.
    """

    def __init__(self, simulation: Simulation | None = None, *, variables: dict[str, list[str]] | None = None,
                 check: bool = False, echo: bool = False, log: str | os.PathLike | None = None,
                 output_dir: str | os.PathLike = ".", stdout: TextIO | None = None):
        self.output_dir = Path(output_dir)
        self.sim = simulation if simulation is not None else Simulation(output_dir=self.output_dir)
        self.check_mode = check
        self.echo = echo
        self.stdout = stdout if stdout is not None else sys.stdout
        if self.sim.stdout is None:
            self.sim.stdout = self.stdout
        self.variables = VariableStore(quantity=self._quantity)
        for name, values in (variables or {}).items():
            try:
                self.variables.set_command_line(name, list(values))
            except VariableError as exc:
                raise DeckError(exc.message) from None
        self.defined: dict[str, set[str]] = {}
        self._frames: list[_Frame] = []
        self._skip_next_jump = False
        self._epoch = 0              # bumped by jump/quit: stops the rest of an ``if`` branch
        self._jump_counts: dict[tuple[str, int], int] = {}
        self._lines_run = 0
        #: the line executing (or last executed): checkpoints locate themselves by it
        self.current_line: Line | None = None
        self.quit_status: int | None = None
        self._log: TextIO | None = None
        if log is not None and not check:
            self._open_log(self.resolve_output(log), append=False)

    # ------------------------------------------------------------ entry points

    def run_file(self, path: str | os.PathLike) -> int:
        """Execute the deck at ``path``; returns the exit status (0, or quit's)."""
        name = os.fspath(path)
        if not os.path.isfile(name):
            raise DeckError(f"deck file not found: '{name}'")
        self._push(self._load(name, name))
        return self._loop()

    def run_text(self, text: str, name: str = "<deck>", folder: str | os.PathLike = ".") -> int:
        """Execute deck ``text`` (``name`` is shown in messages; relative
        paths resolve against ``folder``); returns the exit status."""
        source = parse_text(text, name, path="")
        if self.check_mode:
            self._static_checks(source, Path(folder))
        self._frames.append(_Frame(source, Path(folder)))
        return self._loop()

    def run_commands(self, text: str, name: str, folder: str | os.PathLike = ".") -> int:
        """Execute deck ``text`` after everything that ran before (the
        variables, settings and scene stay): the Python API's
        ``Simulation.command`` / ``commands``, as LAMMPS's ``lmp.command``.
        ``name`` is the pseudo-file its messages give (``<command 3>``);
        relative input paths resolve against ``folder``. A ``quit`` ends
        this text only; returns its status (0 without one). On an error the
        rest of the text is dropped, so the next call starts with its own
        first line."""
        self.quit_status = None
        try:
            return self.run_text(text, name, folder=folder)
        finally:
            self.abandon()

    def abandon(self) -> None:
        """Drop what is left of every open deck file (after an error, or at
        the end of a text run by :meth:`run_commands`): the next text or
        file starts at its own first line."""
        self._frames.clear()
        self._skip_next_jump = False

    def close(self) -> None:
        """Close the log file."""
        if self._log is not None:
            self._log.close()
            self._log = None

    # ------------------------------------------------------------ the loop

    def _load(self, path: str, name: str) -> SourceFile:
        try:
            source = parse_file(path, name)
        except OSError as exc:
            raise DeckError(f"cannot read deck file '{name}': {exc.strerror}") from None
        if self.check_mode:
            self._static_checks(source, Path(path).parent)
        return source

    def _push(self, source: SourceFile) -> None:
        folder = Path(source.path).parent if source.path else Path(".")
        self._frames.append(_Frame(source, folder))

    def _loop(self) -> int:
        try:
            while self._frames and self.quit_status is None:
                frame = self._frames[-1]
                if frame.index >= len(frame.source.commands):
                    self._frames.pop()
                    continue
                line = frame.source.commands[frame.index]
                frame.index += 1
                self.execute_line(line, frame.source.physical_line)
        finally:
            if self._log is not None:
                self._log.flush()
        return self.quit_status or 0

    def execute_line(self, line: Line, physical) -> None:
        """Substitute, validate and execute one parsed line.

        A subclass changes what happens around each command by overriding
        :meth:`echo_line` (is this line echoed and logged),
        :meth:`before_command` (run it at all) and :meth:`after_command`
        (called once it ran, or failed); ``deckrun.checkpointing`` does.
        """
        self._lines_run += 1
        ordinal = self._lines_run
        self.current_line = line
        parsed = self.parse_line(line, physical, echo=self.echo_line(line, ordinal))
        if parsed is None:
            return
        cmd, args, name = parsed
        if self.check_mode and not cmd.control:
            return
        call = CommandCall(cmd, args, name, line, ordinal)
        if not self.before_command(call):
            return
        try:
            self.run_command(cmd, args, line)
        except BaseException:
            self.after_command(call, failed=True)
            raise
        self.after_command(call, failed=False)

    # ------------------------------------------------------------ hooks for subclasses

    def echo_line(self, line: Line, ordinal: int) -> bool:
        """Whether line ``ordinal`` (executed-line count) is echoed and logged; always."""
        return True

    def before_command(self, call: CommandCall) -> bool:
        """Called before each command runs (parsed and checked; under
        --check only control commands get here); False skips it. Runs it."""
        return True

    def after_command(self, call: CommandCall, failed: bool) -> None:
        """Called after each command that :meth:`before_command` let run;
        ``failed``: it raised (the error goes on up after this). Nothing."""

    @property
    def lines_run(self) -> int:
        """Deck lines executed so far (a line inside an ``if`` counts too):
        the ordinal of the current line while it runs."""
        return self._lines_run

    def parse_line(self, line: Line, physical, echo: bool = True):
        """Expand and validate one line: (command, args, name), or None for
        an empty one; echoes and logs it when ``echo``."""
        # the commands quoted in an ``if`` are substituted when they run, not before
        raw_from = 2 if line.words[0].raw == "if" else None
        exp = expand(line, self.variables, physical, self._quantity, THERMO_KEYWORDS, raw_from)
        if not exp.args:
            return None
        name_tok = exp.args[0]
        name = name_tok.text if name_tok.key is None else f"{name_tok.key}="
        cls = lookup(name) if not name_tok.quoted else None
        if cls is None:
            raise exp.error(f"unknown command '{name}'", name_tok, closest(name, command_names()))
        if echo and (self.echo or self._log is not None):
            text = " ".join(f'"{a.text}"' if a.quoted else a.text for a in exp.args)
            if self.echo:
                print(text, file=self.stdout)
            if self._log is not None:
                self._log.write(text + "\n")
        cmd = cls()
        args = cmd.parse(exp)
        cmd.check(args, self)
        return cmd, args, name

    def run_command(self, cmd, args, line: Line) -> None:
        """Run a parsed command; errors get the position of ``line``."""
        try:
            cmd.run(args, self)
        except DeckError as exc:
            # a mistake only the engine can see (e.g. walls before particles):
            # point at the command that made it
            if exc.line is None:
                exc.file, exc.line, exc.col = line.pos.file, line.pos.line, line.pos.col
            raise
        except DeckrunError as exc:
            # run-time failure: remember which line, for a one-line message
            if getattr(exc, "deck_pos", None) is None:
                exc.deck_pos = line.pos
            raise
        except OSError as exc:
            # an output or input path the environment refuses (a folder, no
            # permission, a full disk): said at the command that used it
            what = exc.strerror or str(exc)
            err = FileAccessError(f"{what}: '{exc.filename}'" if exc.filename else what)
            err.deck_pos = line.pos
            raise err from None

    # ------------------------------------------------------------ services for commands

    def _quantity(self, name: str) -> float:
        # thermo keywords in $(...) / equal variables: unknown under --check
        if self.check_mode:
            return 0.0
        return self.sim.thermo_value(name)

    @property
    def folder(self) -> Path:
        """Folder of the file being executed (relative input paths start here)."""
        return self._frames[-1].folder if self._frames else Path(".")

    def resolve_output(self, path: str | os.PathLike) -> Path:
        """An output path: relative ones resolve against the output folder."""
        p = Path(path)
        return p if p.is_absolute() else self.output_dir / p

    def resolve_input(self, path: str, args=None, name: str = "file") -> Path:
        """An input path: relative to the current deck's folder, else to the
        output folder; DeckError at argument ``name`` when it does not exist."""
        p = Path(path)
        candidates = [p] if p.is_absolute() else [self.folder / p, self.output_dir / p]
        for c in candidates:
            if c.exists():
                return c
        msg = f"file not found: '{path}'"
        raise args.error(name, msg) if args is not None else DeckError(msg)

    # ------------------------------------------------------------ control commands

    def do_variable(self, args) -> None:
        name, style = args.name, args.style
        values, expression = None, None
        if style == "delete":
            self.variables.delete(name)
            return
        if style == "index":
            values = list(args.values)
        elif style == "loop":
            first, last = args.first, args.last
            if last is None:
                if first < 1:
                    raise args.error("first", f"value out of range for 'N1' of 'variable': "
                                     f"{first} is not a positive integer")
                first, last = 1, first
            elif last < first:
                raise args.error("last", f"value out of range for 'N2' of 'variable': "
                                 f"{last} is not >= {first}")
            if last - first >= MAX_LOOP_VALUES:
                raise args.error("last" if args.last is not None else "first",
                                 f"value out of range for 'variable' loop: {last - first + 1} "
                                 f"values, at most {MAX_LOOP_VALUES:.0e}")
            values = LoopValues(first, last, len(str(last)) if args.pad else 0)
        elif style == "string":
            values = [args.text or ""]
        else:
            expression = args.expression
        try:
            self.variables.define(name, style, values, expression)
        except VariableError as exc:
            raise args.error("name", exc.message, exc.hint) from None

    def do_include(self, args) -> None:
        path = self.folder / args.file if not os.path.isabs(args.file) else Path(args.file)
        if not path.is_file():
            raise args.error("file", f"include file not found: '{args.file}'")
        resolved = os.path.realpath(path)
        chain = [f for f in self._frames if f.source.path and os.path.realpath(f.source.path) == resolved]
        if chain:
            names = [f.source.name for f in self._frames[self._frames.index(chain[0]):]]
            raise args.error("file", "include cycle: " + " -> ".join(names + [names[0]]))
        if len(self._frames) >= MAX_INCLUDE_DEPTH:
            raise args.error("file", f"includes nested deeper than {MAX_INCLUDE_DEPTH}")
        current = self._frames[-1].source.name if self._frames else ""
        shown = os.path.normpath(os.path.join(os.path.dirname(current), args.file)) \
            if not os.path.isabs(args.file) else args.file
        self._push(self._load(str(path), shown))

    def do_jump(self, args) -> None:
        self._epoch += 1
        if self._skip_next_jump:
            self._skip_next_jump = False
            return
        frame = self._frames[-1]
        tok = args.token("file")
        if self.check_mode:
            key = (frame.source.name, tok.line if tok else 0)
            self._jump_counts[key] = self._jump_counts.get(key, 0) + 1
            if self._jump_counts[key] > CHECK_JUMP_LIMIT or self._lines_run > CHECK_LINE_LIMIT:
                return  # loop body validated often enough: fall through
        if args.file == "SELF":
            source = frame.source
        else:
            path = frame.folder / args.file if not os.path.isabs(args.file) else Path(args.file)
            if not path.is_file():
                raise args.error("file", f"jump file not found: '{args.file}'")
            shown = os.path.normpath(os.path.join(os.path.dirname(frame.source.name), args.file))
            source = self._load(str(path), shown)
        if args.label is None:
            index = 0
        else:
            index = source.labels.get(args.label)
            if index is None:
                raise args.error("label", f"jump to missing label '{args.label}' in {source.name}",
                                 closest(args.label, source.labels))
            index += 1
        if source is frame.source:
            frame.index = index
        else:
            self._frames[-1] = _Frame(source, Path(source.path).parent, index)

    def do_next(self, args) -> None:
        try:
            if self.variables.next(list(args.names)):
                self._skip_next_jump = True
        except VariableError as exc:
            raise args.error("names", exc.message, exc.hint) from None

    def _truth(self, expr, tok, args) -> bool:
        try:
            return expr.truth(self._quantity, self.variables.number)
        except ExpressionError as exc:
            offset = exc.offset + (1 if tok is not None and tok.quoted else 0)
            raise args.expanded.error(f"in condition '{expr.text}': {exc.message}", tok, exc.hint,
                                      offset=offset) from None
        except VariableError as exc:
            raise args.expanded.error(f"in condition '{expr.text}': {exc.message}", tok, exc.hint) from None

    def do_if(self, args) -> None:
        from deckrun.commands.schema import ConversionError, Expr
        if self.check_mode:
            self._check_quoted([c for _, cmds, _ in args.branches for c in cmds] + list(args.otherwise), args)
        for cond, commands, tok in args.branches:
            if cond is None:   # an elif: substitute and compile now
                exp = expand(Line(args.expanded.line.file, (tok.word,), tok.line, tok.col),
                             self.variables, args.expanded.physical, self._quantity, THERMO_KEYWORDS)
                tok = exp.args[0] if exp.args else tok
                try:
                    cond = Expr(THERMO_KEYWORDS, "condition").convert(tok.text)
                except ConversionError as exc:
                    raise exp.error(f"invalid condition for 'if': {exc.message}", tok, exc.hint,
                                    offset=exc.offset + (1 if tok.quoted else 0)) from None
            if self._truth(cond, tok, args):
                self._run_quoted(commands, args)
                return
        self._run_quoted(args.otherwise, args)

    def _check_quoted(self, commands, args) -> None:
        """--check: the syntax and command names of every branch, taken or not."""
        for tok in commands:
            source = parse_text(tok.text, args.expanded.line.file, line0=tok.line,
                                col0=tok.col + (1 if tok.quoted else 0))
            for line in source.commands:
                head = line.words[0]
                if head.literal and head.key is None and lookup(head.raw) is None:
                    raise DeckError(f"unknown command '{head.raw}'", file=line.file, line=head.line,
                                    col=head.col, source_line=args.expanded.physical(head.line),
                                    hint=closest(head.raw, command_names()))

    def _run_quoted(self, commands, args) -> None:
        epoch = self._epoch
        physical = args.expanded.physical
        for tok in commands:
            source = parse_text(tok.text, args.expanded.line.file, line0=tok.line,
                                col0=tok.col + (1 if tok.quoted else 0))
            for line in source.commands:
                self.execute_line(line, physical)
                if self._epoch != epoch or self.quit_status is not None:
                    return

    def _write(self, text: str) -> None:
        print(text, file=self.stdout)
        if self._log is not None:
            self._log.write(text + "\n")

    def do_print(self, args) -> None:
        if self.check_mode:
            return
        text = args.text or ""
        if args.screen:
            print(text, file=self.stdout)
        if self._log is not None:
            self._log.write(text + "\n")
        target = args.file or args.append
        if target is not None:
            path = self.resolve_output(target)
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "a" if args.append else "w", encoding="utf-8") as fh:
                fh.write(text + "\n")

    def _open_log(self, path: Path, append: bool) -> None:
        self.close()
        path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(path, "a" if append else "w", encoding="utf-8")
        self._log.write(f"# deckrun {__version__}\n")

    def do_log(self, args) -> None:
        if self.check_mode:
            return
        if args.file == "none":
            self.close()
        else:
            self._open_log(self.resolve_output(args.file), args.append)

    def do_echo(self, args) -> None:
        self.echo = args.mode in ("yes", "screen", "both")

    def do_quit(self, args) -> None:
        self._epoch += 1
        self.quit_status = args.status

    # ------------------------------------------------------------ --check extras

    def _static_checks(self, source: SourceFile, folder: Path) -> None:
        """Checks --check makes on a whole file, also on lines control flow
        may not reach: literal ``jump SELF`` labels and literal include files."""
        for line in source.commands:
            w = line.words
            if len(w) < 2 or not all(x.literal and x.key is None for x in w[:3]):
                continue
            head = w[0].raw
            if head == "jump" and w[1].raw == "SELF" and len(w) >= 3:
                label = w[2].raw.strip("'\"")
                if label not in source.labels:
                    raise DeckError(f"jump to missing label '{label}' in {source.name}", file=source.name,
                                    line=w[2].line, col=w[2].col, source_line=source.physical_line(w[2].line),
                                    hint=closest(label, source.labels))
            elif head == "include":
                target = w[1].raw.strip("'\"")
                if not os.path.isabs(target) and not (folder / target).is_file():
                    raise DeckError(f"include file not found: '{target}'", file=source.name,
                                    line=w[1].line, col=w[1].col, source_line=source.physical_line(w[1].line))
