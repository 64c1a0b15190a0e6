"""Run a deck in-process under checkpointing, optionally "killed" after a
step, for the tests of checkpoints and ``--resume``."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path


class Killed(BaseException):
    """Stands for SIGKILL in-process: nothing runs after it."""


def run_checkpointed(deck: Path, outdir: Path, kill_at: int | None = None, resume=None) -> str:
    """Run ``deck`` into ``outdir`` with checkpoints (resuming from the plan
    ``resume`` if given); with ``kill_at``, stop dead once the engine has
    done that step (after its checkpoint, if one falls due). Returns what
    the run printed."""
    from deckrun.checkpointing import CheckpointInterpreter

    out = io.StringIO()
    interp = CheckpointInterpreter(output_dir=outdir, stdout=out, resume=resume)
    text = Path(deck).read_bytes()
    interp.sim.run_info.update(deck=str(deck), sha256=hashlib.sha256(text).hexdigest(),
                               variables={})
    if kill_at is not None:
        ck = interp.sim.checkpoint
        after_step = ck.after_step

        def killing(scene, done, total):
            after_step(scene, done, total)
            if scene.engine.step_count == kill_at:
                raise Killed

        ck.after_step = killing
    try:
        interp.run_file(str(deck))
    except Killed:
        pass
    finally:
        interp.close()
        if interp.sim._scene is not None and interp.sim.scene.output is not None:
            interp.sim.scene.output.close()
    return out.getvalue()
