"""Checkpoint command: restart (periodic restart files, like LAMMPS's ``restart N file``)."""

from __future__ import annotations

from .registry import Command, command
from .schema import Int, Keyword, PathArg, Schema


@command("restart")
class Restart(Command):
    """Write a checkpoint (a restart file) every N steps, keeping the newest few.

    Files are ``STEM_000012345.restart`` (the step, nine digits), relative
    to the output folder, written atomically; the newest ``keep`` stay and
    ``checkpoint.json`` in the output folder lists them.  A checkpoint is
    written every N steps of a ``run`` or a ``prepare jam`` and after any
    other command whose steps crossed a multiple of N.  ``deckrun DECK
    --resume`` continues a killed run from the newest one (inside the
    ``run`` or ``prepare jam`` it was written in), and ``read_restart``
    reads any of them.  Ctrl-C (SIGINT) or SIGTERM writes one at the end
    of the current step (``every 0``: only then).  The format is in
    docs/restart.md.
    """

    schema = Schema(keywords=[
        Keyword("every", Int(min=0), required=True,
                doc="interval in steps (0: only when stopped by Ctrl-C or SIGTERM)"),
        Keyword("file", PathArg("output"), default="checkpoint",
                doc="file stem: STEM_000012345.restart"),
        Keyword("keep", Int(min=1), default=2, doc="how many of the newest checkpoints are kept"),
    ])
    example = "restart every 10000 file out/checkpoint"
    lammps = "restart N file"
    lmgc90 = "WriteLastDof / WriteLastVlocRloc every N steps"
    category = "output"

    def check(self, args, ctx):
        # read_restart of a file this deck writes later is not a --check error
        ctx.defined.setdefault("restart_written", set()).add(args.file)

    def run(self, args, ctx):
        ctx.sim.set_checkpoints(every=args.every, path=ctx.resolve_output(args.file),
                                keep=args.keep, interpreter=ctx)
