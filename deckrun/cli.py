"""The ``deckrun`` command.

    deckrun DECK [-var NAME VALUE ...] [--check] [--echo] [--log FILE] [-o OUTDIR] [--resume]
    deckrun sweep DECK -var NAME V1 V2 ... [--table FILE] [-o OUTROOT] ...  (deckrun.sweep)
    deckrun --list | deckrun help COMMAND | deckrun --version

Exit status: 0 ok; 2 a mistake in the deck or on the command line, or an
output folder in use by another run (its lock, ``deckrun.io.run_lock``);
3 a run-time failure (numerical, or a command not implemented yet);
130 / 143 stopped by SIGINT (Ctrl-C) / SIGTERM, after writing a checkpoint
(``deckrun DECK --resume`` continues). A user mistake never shows a Python
traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from deckrun import __version__
from deckrun.errors import EXIT_DECK_ERROR, EXIT_OK, EXIT_RUNTIME_ERROR, DeckError, DeckrunError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="deckrun",
        description="Run a deckrun input deck (soft-particle assemblies: FEM + contact dynamics).",
        epilog="Also: 'deckrun help COMMAND' shows one command's page; 'deckrun sweep DECK -var "
               "NAME V1 V2 ...' runs a deck over many cases (docs/sweep.md).  Exit status: 0 ok, "
               "2 deck or command-line error or OUTDIR in use by another run, 3 run-time failure or not implemented yet, "
               "130/143 stopped by SIGINT/SIGTERM after writing a checkpoint (--resume continues).")
    p.add_argument("deck", nargs="?", help="the deck file to run")
    p.add_argument("-var", "--var", nargs="+", action="append", default=[], metavar="NAME VALUE",
                   help="set index variable NAME to VALUE (several values: a list); wins over the deck")
    p.add_argument("--check", action="store_true", help="validate the whole deck without running it")
    p.add_argument("--echo", action="store_true", help="print each command before executing it")
    p.add_argument("--log", default="log.deckrun", metavar="FILE",
                   help="log file, relative to OUTDIR (default log.deckrun; 'none' for no log)")
    p.add_argument("-o", "--output", default=".", metavar="OUTDIR",
                   help="folder for relative output paths, thermo.csv and the log (default: .); "
                        "one run at a time: it holds OUTDIR/deckrun.lock while it runs")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in OUTDIR from its newest checkpoint (restart every N; "
                        "Ctrl-C writes one); without a checkpoint, run from the start")
    p.add_argument("--list", action="store_true", help="list every command with its one-line doc")
    p.add_argument("--version", action="version", version=f"deckrun {__version__}")
    return p


def _list_commands(out) -> int:
    from deckrun.commands.registry import load_all
    registry = load_all()
    width = max(len(n) for n in registry)
    for name in sorted(registry):
        print(f"{name:<{width}}  {registry[name].summary()}", file=out)
    return EXIT_OK


def _help(names: list[str], out) -> int:
    from deckrun.commands.docgen import command_page
    from deckrun.commands.registry import command_names, lookup
    from deckrun.deck.expression import closest
    if not names:
        return _list_commands(out)
    status = EXIT_OK
    for name in names:
        cls = lookup(name)
        if cls is None:
            hint = closest(name, command_names())
            extra = f"; did you mean '{hint}'?" if hint else ""
            print(f"deckrun: error: unknown command '{name}'{extra}", file=sys.stderr)
            status = EXIT_DECK_ERROR
            continue
        print(command_page(cls), file=out)
    return status


def _sha256(path) -> str:
    import hashlib
    with open(path, "rb") as handle:
        return hashlib.sha256(handle.read()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        return _main(argv)
    except BrokenPipeError:
        # output piped into e.g. `head`, which closed early: not an error
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_OK


def _main(argv: list[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    out = sys.stdout
    if argv and argv[0] == "help" and not os.path.isfile("help"):
        return _help(argv[1:], out)
    if argv and argv[0] == "sweep" and not os.path.isfile("sweep"):
        from deckrun.sweep.cli import main as sweep_main
        return sweep_main(argv[1:])
    args = _parser().parse_args(argv)
    if args.list:
        return _list_commands(out)
    if args.deck is None:
        _parser().print_usage(sys.stderr)
        print("deckrun: error: a deck file is required (or --list, help COMMAND, --version)", file=sys.stderr)
        return EXIT_DECK_ERROR
    variables: dict[str, list[str]] = {}
    for item in args.var:
        if len(item) < 2:
            print(f"deckrun: error: -var {item[0]} needs a value: -var NAME VALUE", file=sys.stderr)
            return EXIT_DECK_ERROR
        variables[item[0]] = item[1:]

    from deckrun.deck.diagnostics import format_error
    from deckrun.checkpointing import CheckpointInterpreter
    from deckrun.io.checkpoint import Interrupted
    from deckrun.io.run_lock import OutputFolderLocked, acquire
    interp = None
    lock = None
    stops = _StopHandlers()
    if not os.path.isfile(args.deck):
        print(format_error(DeckError(f"deck file not found: '{args.deck}'")), file=sys.stderr)
        return EXIT_DECK_ERROR
    try:
        outdir = Path(args.output)
        sha = _sha256(args.deck)
        if not args.check:
            # before anything is written: a stop from now on gives the lock back
            stops.install()
            outdir.mkdir(parents=True, exist_ok=True)
            lock = acquire(outdir, command=["deckrun", *argv],
                           note=lambda text: print(f"deckrun: note: {text}", file=sys.stderr))
        resume = None
        if args.resume and not args.check:
            resume, variables = _plan_resume(outdir, sha, variables, bool(args.var))
        log = None if args.check or args.log == "none" else args.log
        interp = CheckpointInterpreter(variables=variables, check=args.check, echo=args.echo,
                                       log=None if resume is not None else log,
                                       output_dir=outdir, stdout=out, resume=resume)
        if resume is not None and log is not None:
            interp._open_log(interp.resolve_output(log), append=True)
        interp.sim.run_info.update(deck=os.path.abspath(args.deck), sha256=sha,
                                   variables=variables)
        if not args.check:
            stops.attach(interp.sim.checkpoint)
            if os.environ.get("DECKRUN_WATCH_PARENT") == "1":
                _watch_parent(interp.sim.checkpoint)
            from deckrun.driver.thread_share import ThreadShare

            share = ThreadShare.from_environment()
            if share is not None:          # before any parallel kernel runs
                share.poll(force=True)
                interp.sim.thread_share = share
        status = interp.run_file(args.deck)
        if args.check:
            print(f"{args.deck}: ok", file=out)
            return EXIT_OK
        return status
    except Interrupted as exc:
        name = "SIGINT" if exc.signum == signal.SIGINT else "SIGTERM"
        again = f"deckrun {args.deck} --resume" + ("" if args.output == "." else f" -o {args.output}")
        print(f"deckrun: stopped by {name} at step {exc.step}; checkpoint written to {exc.path}; "
              f"continue with: {again}", file=sys.stderr)
        return 128 + exc.signum
    except DeckError as exc:
        print(format_error(exc), file=sys.stderr)
        return EXIT_DECK_ERROR
    except OutputFolderLocked as exc:
        print(f"deckrun: error: {exc}", file=sys.stderr)
        return EXIT_DECK_ERROR
    except DeckrunError as exc:
        pos = getattr(exc, "deck_pos", None)
        where = f"{pos}: " if pos is not None else ""
        print(f"{where}error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME_ERROR
    except OSError as exc:
        # e.g. an unwritable output folder: the user's environment, not a bug
        print(f"deckrun: error: {exc.strerror}: {exc.filename}", file=sys.stderr)
        return EXIT_RUNTIME_ERROR
    except KeyboardInterrupt:
        print("deckrun: interrupted (no checkpoint written)", file=sys.stderr)
        return 128 + (stops.signum or signal.SIGINT)
    finally:
        try:
            if interp is not None:
                interp.close()
        finally:
            if lock is not None:
                lock.release()
            stops.restore()


def _plan_resume(outdir: Path, sha: str, variables: dict, given: bool):
    """The checkpoint to continue from (None: none, run from the start) and
    the -var values to run with (the checkpoint's when none are given)."""
    from deckrun.io.checkpoint import check_resume, plan_resume

    def warn(text):
        print(f"deckrun: warning: {text}", file=sys.stderr)

    resume = plan_resume(outdir, warn=warn) if outdir.is_dir() else None
    if resume is None:
        print(f"deckrun: --resume: no checkpoint in '{outdir}'; running from the start",
              file=sys.stderr)
        return None, variables
    if not given:
        variables = {k: list(v) for k, v in (resume.info.get("variables") or {}).items()}
    check_resume(resume, sha, variables)
    return resume, variables


def _watch_parent(checkpointer, period: float = 1.0) -> None:
    """Stop at the next safe point, with a checkpoint, once the parent
    process is gone (``DECKRUN_WATCH_PARENT=1``: set by ``deckrun sweep`` for
    its cases, so that a case whose dask worker dies does not run on alone)."""
    import threading
    import time

    if checkpointer is None:
        return
    parent = os.getppid()

    def watch():
        while checkpointer.pending_signal is None:
            time.sleep(period)
            if os.getppid() != parent:
                print("deckrun: the parent process is gone: writing a checkpoint, then stopping",
                      file=sys.stderr)
                checkpointer.request_stop(signal.SIGTERM)
                return

    threading.Thread(target=watch, name="deckrun-watch-parent", daemon=True).start()


class _StopHandlers:
    """SIGINT and SIGTERM ask the run's checkpointer for a checkpoint at
    the next safe point (end of a step, or of a command); a second signal
    stops at once. Installed before the run takes its output folder's lock,
    so that a stop always ends in the ``finally`` that gives it back; a
    signal that comes before the checkpointer exists is passed on to it
    (:meth:`attach`). Main thread only (elsewhere nothing is installed)."""

    def __init__(self):
        self.checkpointer = None
        self.signum: int | None = None      # the first signal received
        self.previous: dict = {}

    def install(self) -> None:
        import threading

        if threading.current_thread() is not threading.main_thread():
            return
        for signum in (signal.SIGINT, signal.SIGTERM):
            self.previous[signum] = signal.signal(signum, self._handle)

    def attach(self, checkpointer) -> None:
        self.checkpointer = checkpointer
        if checkpointer is not None and self.signum is not None:
            checkpointer.request_stop(self.signum)

    def _handle(self, signum, frame):
        ck = self.checkpointer
        if self.signum is not None or (ck is not None and ck.pending_signal is not None):
            raise KeyboardInterrupt
        self.signum = signum
        if ck is not None:
            ck.request_stop(signum)
        name = signal.Signals(signum).name
        print(f"\ndeckrun: {name}: writing a checkpoint at the end of this step "
              f"(or command), then stopping; send it again to stop at once", file=sys.stderr)

    def restore(self) -> None:
        for signum, previous in self.previous.items():
            signal.signal(signum, previous)
        self.previous = {}


if __name__ == "__main__":
    sys.exit(main())
