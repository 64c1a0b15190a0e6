"""The interpreter of ``deckrun DECK``: checkpoints and ``--resume``.

:class:`CheckpointInterpreter` is an :class:`~deckrun.interpreter.Interpreter`
whose command hooks (``echo_line``, ``before_command``, ``after_command``)

* record where the deck stands (``current_line``, the executed-line count)
  and the thermo values its control flow reads (``quantity_log``: entries
  ``[ordinal, name, value]``), which each checkpoint stores;
* call the Simulation's :class:`~deckrun.io.checkpoint.Checkpointer` after
  each engine command (checkpoints that a command's steps crossed, signals);
* with ``resume`` (a :class:`~deckrun.io.checkpoint.Resume`), replay the
  deck up to the checkpoint and continue from it: the lines before it run
  their control flow only (no echo, no engine command; thermo reads given
  back from the checkpoint), at its command the state is read back, and a
  ``run`` stopped inside goes on for the steps it had left
  (``Simulation.resume_run``), a ``prepare jam`` stopped inside from the
  step it had reached (its loop state is restored with the scene).

The checkpoint files themselves (writing, the index, signals, finding the
checkpoint to resume from) are :mod:`deckrun.io.checkpoint`'s.
"""

from __future__ import annotations

import os
import sys

from deckrun.errors import DeckError
from deckrun.interpreter import CommandCall, Interpreter
from deckrun.io.checkpoint import Checkpointer, Resume

#: checkpoint phases written inside a command -> that command (it runs
#: again on resume and goes on from the checkpoint's step)
INSIDE_PHASES = {"run": "run", "prepare": "prepare"}


class CheckpointInterpreter(Interpreter):
    """An :class:`Interpreter` that checkpoints and resumes (see the module doc).

    ``resume``: the checkpoint to continue from (None: run the deck from
    its start). The other arguments are the Interpreter's.
    """

    def __init__(self, *args, resume: Resume | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.quantity_log: list[list] = []
        self._engine_depth = 0          # engine commands running (their thermo reads are not recorded)
        self._resume = resume
        self._replaying = resume is not None
        self._cursor = 0
        self._recorded = None
        if resume is not None:
            recorded = resume.info.get("quantities")
            self._recorded = None if recorded is None else [list(q) for q in recorded]
        if self.sim.checkpoint is None and not self.check_mode:
            self.sim.checkpoint = Checkpointer(self.sim, self)
        elif self.sim.checkpoint is not None:
            self.sim.checkpoint.interpreter = self

    # ------------------------------------------------------------ entry points
    def run_file(self, path) -> int:
        status = super().run_file(path)
        if self._replaying and self.quit_status is None:
            r = self._resume
            raise DeckError(f"--resume: the deck ended before reaching the command of "
                            f"checkpoint {r.describe()}; it is not the deck that wrote it")
        return status

    # ------------------------------------------------------------ thermo values
    def _quantity(self, name: str) -> float:
        if self.check_mode:
            return 0.0
        if self._replaying:
            if self._recorded is None:
                raise DeckError(f"--resume: the deck reads thermo keyword '{name}' before the "
                                f"checkpoint, and checkpoint {self._resume.path} did not record "
                                f"it (written outside 'deckrun DECK'); continue with "
                                f"'read_restart {self._resume.path}' in a new deck")
            ordinal = self.lines_run
            if self._cursor >= len(self._recorded) or \
                    self._recorded[self._cursor][:2] != [ordinal, name]:
                raise DeckError(f"--resume: the deck's control flow differs from the "
                                f"checkpointed run's (it reads '{name}' at executed line "
                                f"{ordinal}); it is not the deck that wrote "
                                f"{self._resume.path}")
            value = self._recorded[self._cursor][2]
            self._cursor += 1
            self.quantity_log.append([ordinal, name, value])
            return value
        value = super()._quantity(name)
        if self._engine_depth == 0:
            self.quantity_log.append([self.lines_run, name, value])
        return value

    # ------------------------------------------------------------ command hooks
    def _replayed(self, ordinal: int) -> bool:
        """Line ``ordinal`` lies at or before the checkpoint being resumed."""
        return self._replaying and ordinal <= self._resume.info["ordinal"]

    def echo_line(self, line, ordinal: int) -> bool:
        # the replayed lines were echoed (and logged) by the run that wrote the checkpoint
        return not self._replayed(ordinal)

    def before_command(self, call: CommandCall) -> bool:
        if self._replayed(call.ordinal):
            if call.ordinal < self._resume.info["ordinal"]:
                return self._replay(call)
            self._restore(call.line, call.name)
            if self._resume.info.get("phase") not in INSIDE_PHASES:
                return False        # the checkpoint's command was done: go on after it
        if not call.command.control:
            self._engine_depth += 1
        return True

    def _replay(self, call: CommandCall) -> bool:
        """A line before the checkpoint's command: control flow runs again
        (but ``print``); ``log`` reopens its file for appending; an engine
        command's effect comes from the checkpoint."""
        if not call.command.control or call.name == "print":
            return False
        if call.name == "log":
            if call.args.file != "none":
                self._open_log(self.resolve_output(call.args.file), append=True)
            else:
                self.close()
            return False
        return True

    def after_command(self, call: CommandCall, failed: bool) -> None:
        if call.command.control:
            return
        self._engine_depth -= 1
        ck = self.sim.checkpoint
        if ck is None:
            return
        if ck.offset is not None and ck.offset[0] == call.ordinal:
            ck.offset = None            # the resumed run is over
        if not failed:
            ck.at_boundary(call.ordinal, call.line)

    # ------------------------------------------------------------ the checkpoint
    def _restore(self, line, name) -> None:
        """At the checkpoint's command: check it is the same, read the state
        back; a checkpoint inside a ``run`` makes that run go on for the
        steps it had left; one inside a ``prepare jam`` holds the jam loop's
        state in the restored scene (``Scene.jam_loop``), from which the
        command goes on."""
        from deckrun.io.restart import read_restart

        r = self._resume
        info = r.info
        pos = info.get("position")
        here = {"file": line.pos.file, "line": line.pos.line, "col": line.pos.col}
        # the deck may be named another way on the command line (relative / absolute)
        if pos is not None and (os.path.basename(pos["file"]), pos["line"], pos["col"]) != (
                os.path.basename(here["file"]), here["line"], here["col"]):
            raise DeckError(f"--resume: the deck reached '{name}' at {line.pos} where the "
                            f"checkpointed run was at {pos['file']}:{pos['line']}:{pos['col']}; "
                            f"it is not the deck that wrote {r.path}")
        inside = INSIDE_PHASES.get(info.get("phase"))
        if inside is not None and name != inside:
            raise DeckError(f"--resume: checkpoint {r.path} was written inside a '{inside}', "
                            f"but the deck has '{name}' at {line.pos}")
        if self._recorded is not None and self._cursor != len(self._recorded):
            raise DeckError(f"--resume: the deck's control flow differs from the checkpointed "
                            f"run's (fewer thermo reads before line {line.pos}); it is not the "
                            f"deck that wrote {r.path}")
        read_restart(self.sim, r.path, resume=info)
        self._replaying = False
        ck = self.sim.checkpoint
        if ck is not None:
            ck.restore(info, r.step)
        print(f"deckrun: resumed from {r.describe()}", file=sys.stderr)
        if info.get("phase") != "run":
            return                  # after the command, or inside prepare jam: nothing more
        done = int(info["steps_done"])
        if ck is not None:
            ck.offset = (self.lines_run, done)
        scene = self.sim.current_scene
        if scene is not None and scene.output is not None:
            # the run's opening output (its state at its first step) was
            # written by the first part of the run; the rest continues as if
            # never stopped
            scene.output.mark_written(scene.engine.step_count)
        # the progress bar goes on from the checkpoint's (None: a checkpoint
        # of an earlier version, whose resumed run counts from here)
        self.sim.resume_run(done, progress=info.get("progress"))
