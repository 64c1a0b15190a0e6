"""Control-flow commands: declared here (schema and docs), carried out by
the interpreter (``deckrun.interpreter``), which owns control flow."""

from __future__ import annotations

from deckrun.simulation import THERMO_KEYWORDS
from deckrun.deck.expression import closest
from .registry import Command, command
from .schema import Args, Bool, Choice, Expr, Int, Keyword, Param, PathArg, Schema, Str


class _Control(Command):
    control = True
    category = "control"


@command("variable")
class Variable(_Control):
    """Define a variable (styles index, loop, string, equal) or delete one.

    ``index`` holds a list of values and ``loop`` the integers 1..N (or N1..N2);
    ``next NAME`` advances them.  A deck's ``index``/``loop`` definition is
    ignored when the variable already exists — so ``-var NAME VALUE`` on the
    command line wins.  ``string`` holds one text (redefining replaces it).
    ``equal`` holds an expression, evaluated anew at each reference (``${NAME}``
    substitutes it with 15 significant digits, ``v_NAME`` inside an expression
    gives its numeric value).  Thermo keywords may appear in an equal
    expression; they are read from the running simulation.  ``delete``
    removes the variable.
    """

    schema = Schema(
        positional=[
            Param("name", Str(identifier=True), doc="variable name"),
            Param("style", Choice({
                "index": [Param("values", Str(), nargs="+", doc="values, used in turn by next")],
                "loop": [Param("first", Int(min=0), metavar="N1"),
                         Param("last", Int(min=0), default=None, metavar="N2")],
                "string": [Param("text", Str(), nargs="rest")],
                "equal": [Param("expression", Expr(THERMO_KEYWORDS), nargs="rest", metavar="EXPR")],
                "delete": [],
            }), doc="variable style"),
        ],
        keywords=[Keyword("pad", None, doc="loop: zero-pad values to the width of the last")],
    )
    example = 'variable mu index 0.0 0.2 0.4\nvariable E equal 1.0e6\nvariable i loop 10'
    lammps = "variable (styles index, loop, string, equal, delete)"
    lmgc90 = "none: LMGC90 scenes are Python scripts"

    def run(self, args, ctx):
        ctx.do_variable(args)


@command("include")
class Include(_Control):
    """Read and execute another deck file, then continue after this line.

    The path is relative to the folder of the including file.  Including a
    file that is already being included (a cycle) is an error.
    """

    schema = Schema(positional=[Param("file", PathArg("input"), doc="deck file to read")])
    example = "include in.settings"
    lammps = "include"
    lmgc90 = "Python import"

    def run(self, args, ctx):
        ctx.do_include(args)


@command("label")
class Label(_Control):
    """Mark a place that ``jump`` can go to; does nothing when executed."""

    schema = Schema(positional=[Param("name", Str(identifier=True), doc="label name")])
    example = "label loop"
    lammps = "label"
    lmgc90 = "none"


@command("jump")
class Jump(_Control):
    """Continue reading at a label of this file (SELF) or another file.

    ``jump SELF NAME`` goes to ``label NAME`` of the current file;
    ``jump FILE [NAME]`` continues with FILE (relative to the current file),
    at the label or at its start.  When a preceding ``next`` exhausted its
    variable, the next ``jump`` is skipped: that is how loops end.
    """

    schema = Schema(positional=[
        Param("file", Str(), doc="SELF or a deck file", metavar="SELF|FILE"),
        Param("label", Str(identifier=True), default=None, doc="label to continue at"),
    ])
    example = 'variable i loop 3\nlabel loop\nprint "i = ${i}"\nnext i\njump SELF loop'
    lammps = "jump"
    lmgc90 = "Python loop"

    def run(self, args, ctx):
        ctx.do_jump(args)


@command("next")
class Next(_Control):
    """Advance index/loop variables to their next value.

    When one has no more values it is deleted and the following ``jump`` is
    skipped, which ends the loop.
    """

    schema = Schema(positional=[Param("names", Str(identifier=True), nargs="+", metavar="NAME")])
    example = "next i"
    lammps = "next"
    lmgc90 = "Python loop"

    def run(self, args, ctx):
        ctx.do_next(args)


@command("if")
class If(_Control):
    """Execute quoted commands when a condition holds (then / elif / else).

    COND is an expression (nonzero = true), e.g. ``"${i} > 2 && v_mu == 0"``.
    Each CMD is a quoted deck line; several may follow ``then``/``elif``/``else``.
    """

    schema = Schema(
        positional=[Param("condition", Expr(THERMO_KEYWORDS, "condition"), metavar='"COND"')],
        keywords=[
            Keyword("then", [Param("commands", Str(), nargs="+", metavar='"CMD"')], required=True,
                    doc="commands run when COND is true"),
            Keyword("elif", [Param("condition", Str(), metavar='"COND"'),
                             Param("commands", Str(), nargs="+", metavar='"CMD"')],
                    doc="further condition (may repeat)"),
            Keyword("else", [Param("commands", Str(), nargs="+", metavar='"CMD"')],
                    doc="commands run when no condition is true"),
        ])
    example = 'if "${mu} == 0" then "print \'frictionless\'" else "print \'mu = ${mu}\'"'
    lammps = "if"
    lmgc90 = "Python if"

    def parse(self, expanded) -> Args:
        """``if`` has repeatable ``elif``: parsed by hand into
        ``args.branches`` = [(condition Expression or None, [command Arg, ...],
        condition Arg), ...] and ``args.otherwise`` = [command Arg, ...].
        Only the first condition is substituted with the line; ``elif``
        conditions (None here) and the commands are substituted when reached."""
        tokens = list(expanded.args[1:])
        args = Args(self.name, None, expanded)
        cond_type = Expr(THERMO_KEYWORDS, "condition")
        from .schema import ConversionError

        def condition(tok):
            if tok is None:
                raise expanded.error("missing required argument 'condition' for 'if'", None)
            try:
                return cond_type.convert(tok.text)
            except ConversionError as exc:
                raise expanded.error(f"invalid condition for 'if': {exc.message}", tok, exc.hint,
                                     offset=exc.offset + (1 if tok.quoted else 0)) from None

        def separator(tok):
            return tok is not None and not tok.quoted and tok.text in ("then", "elif", "else")

        i = 0
        branches, otherwise = [], []
        first = tokens[0] if tokens else None
        cond = condition(first)
        args.set("condition", cond, first)
        i = 1
        if i >= len(tokens) or tokens[i].quoted or tokens[i].text != "then":
            tok = tokens[i] if i < len(tokens) else None
            raise expanded.error("missing required keyword 'then' for 'if'", tok,
                                 closest(tok.text, ["then"]) if tok is not None else None)
        current = []
        branches.append((cond, current, first))
        i += 1
        seen_else = False
        while i < len(tokens):
            tok = tokens[i]
            if separator(tok):
                if not current:
                    raise expanded.error(f"missing command after '{tokens[i - 1].text}' in 'if'", tok)
                if seen_else:
                    raise expanded.error(f"unexpected '{tok.text}' after 'else' in 'if'", tok)
                if tok.text == "then":
                    raise expanded.error("'then' given twice in 'if'", tok)
                if tok.text == "elif":
                    nxt = tokens[i + 1] if i + 1 < len(tokens) else None
                    if nxt is None:
                        raise expanded.error("missing condition after 'elif' in 'if'", None)
                    current = []
                    # substituted and compiled only if reached (interpreter.do_if)
                    branches.append((None, current, nxt))
                    i += 2
                    continue
                seen_else = True
                current = otherwise
                i += 1
                continue
            current.append(tok)
            i += 1
        if not current:
            raise expanded.error(f"missing command after '{tokens[-1].text}' in 'if'", None)
        args.set("branches", branches)
        args.set("otherwise", otherwise)
        return args

    def run(self, args, ctx):
        ctx.do_if(args)


@command("print")
class Print(_Control):
    """Print text (after substitution) to the screen and the log.

    Unquoted words are joined by single blanks; quote the text to keep its
    spacing.  ``file``/``append`` also write it to a file (relative to the
    output folder).
    """

    schema = Schema(
        positional=[Param("text", Str(), nargs="rest", metavar='"TEXT"')],
        keywords=[
            Keyword("file", PathArg("output"), group="file", doc="write the text to this file (overwrite)"),
            Keyword("append", PathArg("output"), group="file", doc="append the text to this file"),
            Keyword("screen", Bool(), default=True, doc="also print to the screen"),
        ])
    example = 'print "step ${i}: mu = ${mu}"'
    lammps = "print"
    lmgc90 = "Python print"

    def run(self, args, ctx):
        ctx.do_print(args)


@command("log")
class Log(_Control):
    """Write the log (commands and printed output) to FILE from here on.

    Relative to the output folder; ``none`` closes the log.  The command line's
    ``--log`` sets the first log file (default ``log.deckrun``).
    """

    schema = Schema(
        positional=[Param("file", PathArg("output"), doc="log file or none")],
        keywords=[Keyword("append", None, doc="append instead of overwriting")])
    example = "log log.mu${mu}"
    lammps = "log"
    lmgc90 = "none"

    def run(self, args, ctx):
        ctx.do_log(args)


@command("echo")
class Echo(_Control):
    """Echo each command to the screen before executing it (yes|no).

    LAMMPS's ``screen``, ``log``, ``both`` and ``none`` are accepted too; the
    log always records the commands.
    """

    schema = Schema(positional=[Param("mode", Choice(("yes", "no", "screen", "both", "log", "none")))])
    example = "echo yes"
    lammps = "echo"
    lmgc90 = "none"

    def run(self, args, ctx):
        ctx.do_echo(args)


@command("quit")
class Quit(_Control):
    """Stop reading the deck now (exit status STATUS, default 0)."""

    schema = Schema(positional=[Param("status", Int(min=0, max=255), default=0)])
    example = 'if "${i} > 3" then quit'
    lammps = "quit"
    lmgc90 = "sys.exit"

    def run(self, args, ctx):
        ctx.do_quit(args)
