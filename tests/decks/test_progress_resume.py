"""The progress of a run resumed inside (``deckrun --resume``) goes on from
where it was: its fraction from the run's start (not 0 %), its step count,
and an ETA from the history before the resume. The checkpoint scene of
test_checkpoint_resume.py (in.resume: eight particles squeezed by the
walls, a checkpoint every 10 steps), killed in-process after step 45."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from deckrun.driver import outputs
from deckrun.driver.eta import ProgressHistory
from deckrun.io.checkpoint import plan_resume
from deckrun.testing.killed_runs import run_checkpointed

DECK = Path(__file__).parent / "checkpoint" / "in.resume"



@pytest.fixture
def seen(monkeypatch):
    """(run step, fraction, ETA s) after every progress update."""
    rows = []
    update = outputs.Progress.update

    def recording(self, steps_done, values):
        fraction = update(self, steps_done, values)
        rows.append((self.steps_done, fraction, self.eta()))
        return fraction

    monkeypatch.setattr(outputs.Progress, "update", recording)
    return rows


def run_deck(deck: Path, outdir: Path, kill_at=None, resume=None):
    run_checkpointed(deck, outdir, kill_at, resume)


@pytest.mark.parametrize("run_line", ["run        60", "run        until PE >= 0.02 max_steps 80"])
def test_the_progress_goes_on_after_resume(tmp_path, seen, run_line):
    deck = tmp_path / "in.progress"
    deck.write_text(DECK.read_text().replace("run        ${steps}", run_line))
    run_deck(deck, tmp_path, kill_at=45)
    killed = list(seen)
    assert [r[0] for r in killed] == list(range(1, 46))
    resume = plan_resume(tmp_path)
    assert resume.step == 40 and resume.info["phase"] == "run"
    saved = resume.info["progress"]
    assert isinstance(saved, ProgressHistory) and list(saved.steps)[-1] == 40
    assert saved.fraction == killed[39][1] > 0
    seen.clear()
    run_deck(deck, tmp_path, resume=resume)
    step, fraction, eta = seen[0]
    assert step == 41                                  # counted from the run's start
    assert fraction >= killed[39][1] > 0.0            # not 0 %
    if run_line.endswith("60"):
        assert fraction == pytest.approx(41 / 60)
    # the ETA from the history before the resume: known at once, as it was
    # at that step of the killed run
    assert math.isfinite(killed[40][2]) and math.isfinite(eta) and eta >= 0
