"""The Python API: run a deck and get its outputs as pandas tables, or give
a Simulation deck commands one by one (as LAMMPS's Python module does).

    import deckrun

    result = deckrun.run("decks/in.disks", vars={"N": 16}, output="runs/n16")
    result.thermo.plot(x="phi", y="PE")        # thermo.csv as a DataFrame
    result.info["phi_jam"]                     # run.json
    mesh = result.dumps["out/disks"].read()    # the last dump, a meshio.Mesh

    sim = deckrun.Simulation(output="runs/try")
    sim.commands(open("setup.deck").read())
    sim.command("compress isotropic inertial 1e-4")
    sim.command("run 100")
    sim.state().centre                         # (N, 2) numpy array

Both go through the command line's interpreter
(:class:`deckrun.checkpointing.CheckpointInterpreter`), so a deck does
exactly what ``deckrun DECK`` does with it: the same outputs in the output
folder (``thermo.csv``, ``run.json``, dumps, computes, the log), the same
checkpoints (``restart every N``), the same errors. A mistake raises the
command line's :class:`~deckrun.errors.DeckError` with its ``file``,
``line``, ``col`` and ``hint`` (the closest valid name), its message the
command line's (``file:line:col: error: ...``, the line, a caret); a
command given to :meth:`Simulation.command` is named ``<command N>`` (the
N-th call). A run-time failure raises
:class:`~deckrun.errors.NumericalFailure` with the position of the command
that failed.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Iterable, Mapping

from deckrun.checkpointing import CheckpointInterpreter
from deckrun.deck.diagnostics import format_error
from deckrun.errors import DeckError, DeckrunError
from deckrun.results import DumpSeries, RunResult
from deckrun.driver.state import State
from deckrun.simulation import Simulation as _Simulation

__all__ = ["DumpSeries", "RunResult", "Simulation", "State", "run"]


def _variables(values: Mapping | None) -> dict[str, list[str]]:
    """``vars`` as the command line's ``-var`` values: name -> list of strings
    (a scalar is a one-value list, a list or tuple several values)."""
    out = {}
    for name, value in (values or {}).items():
        items = value if isinstance(value, (list, tuple)) else [value]
        out[str(name)] = [str(v) for v in items]
    return out


def _positioned(exc: DeckrunError) -> DeckrunError:
    """``exc`` with the command line's message as its text: a DeckError's
    ``file:line:col: error: ...`` with the line and a caret; a run-time
    failure prefixed with the position of its command (also set as its
    ``file``, ``line``, ``col``)."""
    if isinstance(exc, DeckError):
        exc.args = (format_error(exc),)
        return exc
    pos = getattr(exc, "deck_pos", None)
    if pos is not None and getattr(exc, "file", None) is None:
        exc.file, exc.line, exc.col = pos.file, pos.line, pos.col
        exc.args = (f"{pos}: error: {exc}",)
    return exc


class Simulation(_Simulation):
    """A :class:`deckrun.simulation.Simulation` that also takes deck commands.

    Every ``set_*``/``add_*`` operation and ``state()`` of the base class
    are here; :meth:`command`, :meth:`commands` and :meth:`file` run deck
    text against this same object, one call after another, keeping the
    variables, settings and scene between calls.

    output: the output folder (relative output paths of the commands,
    ``thermo.csv``, ``run.json``; default the current folder, as the
    command line's ``-o``); vars: ``-var`` values, name -> value or list of
    values (they win over the deck's ``variable NAME index``); echo: print
    each command; log: a log file relative to the output folder (None:
    none); stdout: where the thermo table and ``print`` go (default
    ``sys.stdout``).
    """

    def __init__(self, output: str | os.PathLike = ".", *, vars: Mapping | None = None,
                 echo: bool = False, log: str | os.PathLike | None = None, stdout=None):
        super().__init__(output_dir=Path(output))
        self._interpreter = CheckpointInterpreter(
            self, variables=_variables(vars), echo=echo, log=log, output_dir=Path(output),
            stdout=stdout)
        self._calls = 0

    # ------------------------------------------------------------ deck commands
    def command(self, line: str) -> None:
        """Execute one deck command, e.g. ``"compress isotropic inertial
        1e-4"``; its messages name it ``<command N>``. A mistake raises
        DeckError, a run-time failure NumericalFailure, as the command line
        reports them; a ``quit N`` ends the call (:attr:`quit_status`)."""
        self._calls += 1
        self._run_text(line, f"<command {self._calls}>")

    def commands(self, text: str | Iterable[str]) -> None:
        """Execute several commands: deck text (lines, ``&`` continuations,
        loops, ``if``, ``include``) or a list of lines. Its messages name
        it ``<command N>`` with the line inside it; otherwise as
        :meth:`command`."""
        if not isinstance(text, str):
            text = "\n".join(text)
        self._calls += 1
        self._run_text(text, f"<command {self._calls}>")

    def file(self, path: str | os.PathLike) -> None:
        """Execute the deck file at ``path`` (messages name the file;
        ``include`` and ``jump`` paths are relative to it); otherwise as
        :meth:`command`."""
        interp = self._interpreter
        interp.quit_status = None
        try:
            interp.run_file(os.fspath(path))
        except DeckrunError as exc:
            raise _positioned(exc).with_traceback(None) from None
        finally:
            interp.abandon()

    @property
    def quit_status(self) -> int | None:
        """The status of the ``quit N`` that ended the last call (None: it
        ran to its end)."""
        return self._interpreter.quit_status

    def _run_text(self, text: str, name: str) -> None:
        try:
            self._interpreter.run_commands(text, name, folder=".")
        except DeckrunError as exc:
            raise _positioned(exc).with_traceback(None) from None

    # ------------------------------------------------------------ outputs
    @property
    def thermo(self):
        """The thermo rows written so far (``thermo.csv``) as a pandas
        DataFrame, one column per ``thermo`` keyword."""
        return self.result().thermo

    def result(self, status: int = 0) -> RunResult:
        """The outputs in the output folder so far (:class:`RunResult`)."""
        return RunResult(self.output_dir, simulation=self, status=status)

    def close(self) -> None:
        """Close the log and the output files kept open (thermo.csv,
        scalar computes); a later command opens them again, appending."""
        self._interpreter.close()
        scene = self.current_scene
        if scene is not None and scene.output is not None:
            scene.output.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _deck_source(deck) -> tuple[str | None, bytes]:
    """(path, bytes) of ``deck``: a file (a path, or a string naming one) or
    deck text (a string holding a newline; path None)."""
    if isinstance(deck, os.PathLike) or (isinstance(deck, str) and "\n" not in deck):
        path = os.fspath(deck)
        if not os.path.isfile(path):
            raise DeckError(f"deck file not found: '{path}' (deck text needs at least one "
                            f"newline)")
        with open(path, "rb") as handle:
            return path, handle.read()
    if isinstance(deck, str):
        return None, deck.encode("utf-8")
    raise TypeError(f"deck must be a file path or deck text, not {type(deck).__name__}")


def run(deck, vars: Mapping | None = None, output: str | os.PathLike | None = None, *,
        log: str | None = "log.deckrun", echo: bool = False, stdout=None) -> RunResult:
    """Run a deck as ``deckrun DECK [-var ...] [-o OUTPUT]`` does and return
    its outputs.

    deck: a deck file (path) or deck text (a string with a newline; its
    messages name it ``<deck>``, relative paths start at the current
    folder); vars: ``-var`` values, name -> value or list of values;
    output: the output folder (None: the current folder, as the command
    line); log: the log file in it (None or ``"none"``: no log); echo:
    print each command; stdout: where the thermo table and ``print`` go.

    Returns a :class:`RunResult`: ``thermo`` (DataFrame), ``info``
    (run.json), ``dumps`` (dump id -> :class:`DumpSeries`), ``computes``
    (compute ID -> DataFrame), ``simulation`` (its ``state()`` is the end
    state), ``status`` (0 or the deck's ``quit N``). Raises DeckError or
    NumericalFailure with the command line's message.
    """
    path, data = _deck_source(deck)
    folder = Path(output) if output is not None else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    sim = Simulation(folder, vars=vars, echo=echo, log=None if log in (None, "none") else log,
                     stdout=stdout)
    sim.run_info.update(deck=os.path.abspath(path) if path is not None else "<deck>",
                        sha256=hashlib.sha256(data).hexdigest(),
                        variables=_variables(vars))
    try:
        if path is not None:
            sim.file(path)
        else:
            sim._run_text(deck, "<deck>")
    finally:
        sim.close()
    return sim.result(sim.quit_status or 0)
