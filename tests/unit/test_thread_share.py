"""deckrun.driver.thread_share: a run's numba threads follow its threads file."""

import numba
import pytest

from deckrun.driver.thread_share import ThreadShare


@pytest.fixture
def restore_threads():
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_the_count_follows_the_file_at_most_every_period(tmp_path, restore_threads):
    path = tmp_path / "threads"
    path.write_text("1\n")
    clock = Clock()
    share = ThreadShare(path, every=2.0, clock=clock)
    assert share.poll() == 1 and numba.get_num_threads() == 1
    pool = numba.config.NUMBA_NUM_THREADS
    path.write_text(f"{pool}\n")
    clock.now = 1.0
    assert share.poll() == 1 and numba.get_num_threads() == 1      # not read yet
    clock.now = 2.5
    assert share.poll() == pool and numba.get_num_threads() == pool
    path.write_text("1\n")
    assert share.poll(force=True) == 1 and numba.get_num_threads() == 1


def test_the_count_stays_within_the_pool_and_a_bad_file_changes_nothing(tmp_path, restore_threads):
    path = tmp_path / "threads"
    path.write_text("1000\n")
    share = ThreadShare(path, every=0.0)
    assert share.poll() == numba.config.NUMBA_NUM_THREADS
    path.write_text("0\n")
    assert share.poll() == 1
    path.write_text("many\n")
    assert share.poll() == 1 and numba.get_num_threads() == 1
    path.unlink()
    assert share.poll() == 1


def test_without_the_variable_there_is_no_share(monkeypatch, tmp_path):
    from deckrun.io.run_layout import THREADS_FILE_VARIABLE

    monkeypatch.delenv(THREADS_FILE_VARIABLE, raising=False)
    assert ThreadShare.from_environment() is None
    monkeypatch.setenv(THREADS_FILE_VARIABLE, str(tmp_path / "threads"))
    assert ThreadShare.from_environment().path == str(tmp_path / "threads")


def test_a_run_sets_its_threads_before_it_steps_and_reads_the_file_after_each_step(
        monkeypatch, tmp_path, restore_threads):
    from pathlib import Path

    from deckrun import cli
    from deckrun.io.run_layout import THREADS_FILE_VARIABLE

    deck = Path(__file__).parents[1] / "decks" / "checkpoint" / "in.resume"
    calls = []
    poll = ThreadShare.poll

    def spy(self, force=False):
        calls.append(force)
        return poll(self, force)

    monkeypatch.setattr(ThreadShare, "poll", spy)
    path = tmp_path / "threads"
    path.write_text("1\n")
    monkeypatch.setenv(THREADS_FILE_VARIABLE, str(path))
    assert cli.main([str(deck), "-var", "steps", "6", "-o", str(tmp_path / "out")]) == 0
    assert calls[0] is True and calls[1:].count(False) >= 6
    assert numba.get_num_threads() == 1
