"""Periodic checkpoints and continuing a killed run (``deckrun DECK --resume``).

A *checkpoint* is a restart file (``deckrun.io.restart``, same format, so
``read_restart`` reads it) whose header also says where in the deck the run
stood (``checkpoint``: see :meth:`Checkpointer.position`). They are written

* every N steps of a command that steps the engine, ``run`` and
  ``prepare jam`` (deck command ``restart every N file STEM keep K``;
  files ``STEM_000012345.restart``, the step zero-padded to nine digits),
  and after any other command that crossed a multiple of N;
* when the run is asked to stop (SIGINT / Ctrl-C, SIGTERM, as sent by a
  batch system before it kills a job): at the end of the current step of
  ``run`` or ``prepare jam``, or at the end of any other command; then the
  run exits (status 130 / 143).

Each write is atomic (``deckrun.io.atomic``) and the newest K (default 2)
are kept. ``OUTDIR/checkpoint.json`` (the *index*) lists them, newest last;
it is rewritten atomically after each checkpoint, before older files are
removed, so it always names complete files.

Resuming replays the deck: ``deckrun.checkpointing.CheckpointInterpreter``
(the interpreter of ``deckrun DECK``) runs the deck
again from its first line with the same ``-var`` values, carrying out the
control flow (variables, loops, ``if``, ``include``, ``jump``) but none of
the other commands, up to the checkpoint's command (counted in executed
lines). Values of thermo keywords that the control flow read on the way
(``if "${PE} < 0.3"``, ``$(phi)``) are recorded in each checkpoint and
replayed, so a deck whose loops depend on the state resumes too. There the
whole state is read back (settings, bodies, solver state, outputs cut back
to the checkpoint) and the run goes on: inside a ``run`` with the steps it
had left, inside a ``prepare jam`` from the step it had reached (its loop
state is in the checkpoint: ``deckrun.driver.protocol.JamState``), or with
the next command. The deck file must be unchanged (its
sha256 is checked) and the command at the checkpoint must be the same
(file, line, column).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import signal
from dataclasses import dataclass
from pathlib import Path

from deckrun.errors import DeckError
from deckrun.io.atomic import atomic_open
from deckrun.io.run_layout import CHECKPOINT_INDEX_FILE, THERMO_FILE

#: the index of a run's checkpoints, in its output folder
INDEX_NAME = CHECKPOINT_INDEX_FILE
INDEX_FORMAT = "deckrun-checkpoints"
#: default file stem (relative to the output folder)
DEFAULT_STEM = "checkpoint"
DEFAULT_KEEP = 2


class Interrupted(KeyboardInterrupt):
    """The run stopped on a signal after writing a checkpoint.

    signum: the signal (SIGINT, SIGTERM); path: the checkpoint written (or
    None when none could be); step: the engine step it holds.
    """

    def __init__(self, signum: int, path: Path | None, step: int | None):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.path = path
        self.step = step


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _rel(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` when inside it (POSIX), else absolute."""
    p = Path(os.path.abspath(path))
    try:
        return p.relative_to(Path(os.path.abspath(base))).as_posix()
    except ValueError:
        return str(p)


def read_index(outdir) -> list[dict]:
    """The checkpoints listed in ``OUTDIR/checkpoint.json``, newest last
    (``[]`` when there is no index); each a dict with ``file`` (a Path),
    ``step``, ``time``, ``phase``, ``reason``, ``written``."""
    path = Path(outdir) / INDEX_NAME
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return []
    except (OSError, ValueError) as err:
        raise DeckError(f"--resume: cannot read the checkpoint index '{path}' ({err}); "
                        f"give a checkpoint to read_restart instead") from None
    if not isinstance(data, dict) or data.get("format") != INDEX_FORMAT:
        raise DeckError(f"--resume: '{path}' is not a deckrun checkpoint index")
    out = []
    try:
        for entry in data.get("checkpoints", []):
            entry = dict(entry)
            f = Path(entry["file"])
            entry["file"] = f if f.is_absolute() else Path(outdir) / f
            out.append(entry)
    except (TypeError, ValueError, KeyError) as err:
        raise DeckError(f"--resume: the checkpoint index '{path}' is damaged (its checkpoints "
                        f"are not a list of entries with a file: {type(err).__name__}: {err}); "
                        f"give a checkpoint to read_restart instead") from None
    return out


class Checkpointer:
    """Writes the checkpoints of one Simulation (see the module doc).

    every: steps between checkpoints (0: only on a signal); stem: file stem
    (Path); keep: how many of the newest are kept. ``interpreter``: the
    deck interpreter, whose executed-line count locates a checkpoint in the
    deck (None: checkpoints can be read by read_restart but not resumed).
    """

    def __init__(self, sim, interpreter=None):
        self.sim = sim
        self.interpreter = interpreter
        self.every = 0
        self.stem = Path(sim.output_dir) / DEFAULT_STEM
        self.keep = DEFAULT_KEEP
        self.entries: list[dict] = []
        self.last_step: int | None = None
        self.pending_signal: int | None = None
        #: (ordinal, steps done before) while a resumed ``run`` goes on
        self.offset: tuple[int, int] | None = None
        self._index_claimed = False

    # ------------------------------------------------------------ settings
    def configure(self, every: int, stem, keep: int = DEFAULT_KEEP) -> None:
        """Checkpoint every ``every`` steps (0: none) to ``stem``, keeping ``keep``."""
        self.every = int(every)
        self.stem = Path(stem)
        self.keep = max(1, int(keep))

    def request_stop(self, signum: int) -> None:
        """Ask for a checkpoint and a stop at the next safe point (signal handlers)."""
        self.pending_signal = int(signum)

    # ------------------------------------------------------------ hooks
    def _ordinal(self) -> int | None:
        interp = self.interpreter
        return None if interp is None else int(interp.lines_run)

    def after_step(self, scene, done: int, total: int) -> None:
        """Called by the Scene after step ``done`` of ``total`` of a command
        that steps the engine -- ``Scene.run`` (whose ``run until``
        condition did not hold) and ``Scene.prepare_jam`` (not jammed yet,
        its loop state in ``scene.jam_loop``): writes a checkpoint when one
        is due or asked for, inside that command (phase ``run`` or
        ``prepare``); raises :class:`Interrupted` after a signal."""
        if done >= total:
            return                      # the command ends here: the next boundary checkpoints
        ordinal = self._ordinal()
        if getattr(scene, "jam_loop", None) is not None:
            phase, before = "prepare", 0       # the loop state holds its own step count
        else:
            phase = "run"
            before = self.offset[1] if self.offset is not None and self.offset[0] == ordinal else 0
        step = int(scene.engine.step_count)
        if self.pending_signal is not None:
            signum = self.pending_signal
            path = self.write(phase, ordinal, before + done, _signame(signum))
            raise Interrupted(signum, path, step)
        if self.every and step % self.every == 0 and step != self.last_step:
            self.write(phase, ordinal, before + done, "every")

    def at_boundary(self, ordinal: int, line) -> None:
        """Called after each engine command of the deck (line ``ordinal``
        done): a checkpoint after a signal, or when the command's steps
        crossed a multiple of ``every``."""
        if self.pending_signal is not None:
            signum = self.pending_signal
            path = self.write("after", ordinal, 0, _signame(signum), line=line)
            scene = self.sim.current_scene
            raise Interrupted(signum, path, None if scene is None else scene.engine.step_count)
        scene = self.sim.current_scene
        if not self.every or scene is None:
            return
        step = int(scene.engine.step_count)
        last = self.last_step if self.last_step is not None else 0
        if step != self.last_step and step // self.every > last // self.every:
            self.write("after", ordinal, 0, "every", line=line)

    # ------------------------------------------------------------ writing
    def position(self, phase: str, ordinal: int | None, steps_done: int, reason: str,
                 line=None) -> dict:
        """The header's ``checkpoint`` section: phase ``"run"`` (inside the
        run command at executed line ``ordinal``, ``steps_done`` of its
        steps done), ``"prepare"`` (inside the ``prepare jam`` at line
        ``ordinal``, ``steps_done`` of its steps done; the scene holds the
        loop's state) or ``"after"`` (line ``ordinal`` done); where that line
        is; the thermo values the control flow read so far; the deck's
        sha256 and variables; this checkpointer's settings; the sizes of
        the append-only CSV files (cut back to them on resume); inside a
        run, ``progress``: its :class:`~deckrun.driver.eta.ProgressHistory`
        (the resumed run's progress bar goes on from it)."""
        sim = self.sim
        interp = self.interpreter
        if line is None and interp is not None:
            line = getattr(interp, "current_line", None)
        pos = None if line is None else {"file": line.pos.file, "line": line.pos.line,
                                         "col": line.pos.col}
        quantities = getattr(interp, "quantity_log", None)
        sizes = {}
        scene = sim.current_scene
        out = None if scene is None else scene.output
        if out is not None:
            files = [Path(sim.output_dir) / THERMO_FILE]
            files += [f.scalar_path for f in out.compute_files.values() if f.kind == "scalar"]
            for f in files:
                if f.exists():
                    sizes[_rel(f, sim.output_dir)] = f.stat().st_size
        return {
            "phase": phase, "ordinal": ordinal, "steps_done": int(steps_done), "reason": reason,
            "position": pos,
            "quantities": None if quantities is None else [list(q) for q in quantities],
            "deck": sim.run_info.get("deck"), "deck_sha256": sim.run_info.get("sha256"),
            "variables": sim.run_info.get("variables"),
            "restart": {"every": self.every, "stem": self.stem, "keep": self.keep},
            "file_sizes": sizes,
            **self._progress(phase, scene),
        }

    @staticmethod
    def _progress(phase: str, scene) -> dict:
        """``{"progress": the running run's ProgressHistory}`` inside a run, else {}."""
        progress = None if scene is None else getattr(scene, "run_progress", None)
        if phase != "run" or progress is None:
            return {}
        return {"progress": progress.history()}

    def write(self, phase: str, ordinal: int | None, steps_done: int, reason: str,
              line=None) -> Path:
        """Write one checkpoint, update the index, drop the old ones; returns its path."""
        from deckrun.io.restart import write_restart

        sim = self.sim
        scene = sim.current_scene
        step = 0 if scene is None else int(scene.engine.step_count)
        time = 0.0 if scene is None else float(scene.engine.time)
        path = Path(f"{self.stem}_{step:09d}.restart")
        write_restart(sim, path, checkpoint=self.position(phase, ordinal, steps_done, reason, line))
        outdir = Path(sim.output_dir)
        stale = []
        if not self._index_claimed:
            # a fresh run in a folder that held another run: its checkpoints go
            stale = [e["file"] for e in _safe_index(outdir)]
            self._index_claimed = True
        entry = {"file": path, "step": step, "time": time, "phase": phase, "reason": reason,
                 "written": _now()}
        same = os.path.abspath(path)
        entries = [e for e in self.entries if os.path.abspath(e["file"]) != same] + [entry]
        dropped, self.entries = entries[:-self.keep], entries[-self.keep:]
        self._write_index(outdir)
        keep = {os.path.abspath(e["file"]) for e in self.entries}
        # also the leftovers of a run killed between its index and its clean-up
        leftovers = list(path.parent.glob(f"{glob_escape(self.stem.name)}_{'[0-9]' * 9}.restart"))
        for f in [e["file"] for e in dropped] + stale + leftovers:
            if os.path.abspath(f) not in keep:
                try:
                    os.unlink(f)
                except FileNotFoundError:
                    pass
        self.last_step = step
        return path

    def _write_index(self, outdir: Path) -> None:
        data = {"format": INDEX_FORMAT, "version": 1,
                "checkpoints": [dict(e, file=_rel(e["file"], outdir)) for e in self.entries]}
        with atomic_open(outdir / INDEX_NAME, "w", fsync=True) as handle:
            json.dump(data, handle, indent=1)
            handle.write("\n")

    # ------------------------------------------------------------ resuming
    def restore(self, info: dict, step: int) -> None:
        """Take the settings of the checkpoint ``info`` (its ``restart``
        section) and the index entries up to ``step``."""
        r = info.get("restart") or {}
        self.configure(r.get("every", 0), r.get("stem", self.stem), r.get("keep", DEFAULT_KEEP))
        outdir = Path(self.sim.output_dir)
        self.entries = [e for e in _safe_index(outdir)
                        if e["step"] <= step and Path(e["file"]).exists()]
        self.last_step = step
        self._index_claimed = True


def glob_escape(text: str) -> str:
    """``text`` with the glob wildcards escaped."""
    import glob
    return glob.escape(text)


def _safe_index(outdir) -> list[dict]:
    try:
        return read_index(outdir)
    except DeckError:
        return []


def _signame(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


# ---------------------------------------------------------------- resuming


@dataclass
class Resume:
    """A checkpoint to continue from: its path, header and decoded
    ``checkpoint`` section (see :meth:`Checkpointer.position`)."""

    path: Path
    header: dict
    info: dict

    @property
    def step(self) -> int:
        return int(self.header.get("step") or 0)

    def describe(self) -> str:
        pos = self.info.get("position")
        where = f" (line {pos['line']} of {pos['file']})" if pos else ""
        inside = {"run": "inside the run", "prepare": "inside prepare jam"}.get(
            self.info.get("phase"), "after the command")
        return f"{self.path}: step {self.step}, {inside}{where}"


def plan_resume(outdir, warn=None) -> Resume | None:
    """The newest readable checkpoint of the run in ``outdir`` (None when
    it has none); damaged ones are reported through ``warn(text)`` and
    skipped."""
    from deckrun.io.restart import decode_restart, load_restart

    for entry in reversed(read_index(outdir)):
        path = Path(entry["file"])
        try:
            header, arrays = load_restart(path, who="--resume")
            info = decode_restart(header, arrays, outdir, path)["checkpoint"]
        except DeckError as err:
            if warn is not None:
                warn(f"skipping checkpoint: {err.message}")
            continue
        if not info or info.get("ordinal") is None:
            if warn is not None:
                warn(f"skipping {path}: written outside a deck, it cannot be resumed")
            continue
        return Resume(path, header, info)
    return None


def check_resume(resume: Resume, deck_sha256: str, variables: dict) -> None:
    """DeckError when the deck or its ``-var`` values differ from the checkpoint's."""
    info = resume.info
    if info.get("deck_sha256") and info["deck_sha256"] != deck_sha256:
        raise DeckError(f"--resume: the deck changed since {resume.path} was written (its "
                        f"sha256 differs); --resume replays the same deck up to the checkpoint. "
                        f"Run it afresh (without --resume), or continue from the checkpoint "
                        f"with 'read_restart {resume.path}' in a new deck")
    saved = {k: list(v) for k, v in (info.get("variables") or {}).items()}
    given = {k: list(v) for k, v in variables.items()}
    if saved != given:
        raise DeckError(f"--resume: the -var values {given} differ from those of the "
                        f"checkpointed run {saved}; give the same -var values (or none)")
