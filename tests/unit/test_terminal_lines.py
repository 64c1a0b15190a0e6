"""The terminal while a run steps: the progress bar and the ``prepare jam``
line are redrawn in place with no leftover characters and cleared before
whatever is written next (thermo rows, messages, warnings); on a stream
that is no terminal, plain lines every 5 % instead of carriage returns;
the numba compile notice, said once."""

import io
import warnings

import pytest

from deckrun.interpreter import Interpreter
from deckrun.driver import outputs, terminal
from deckrun.driver.outputs import Progress
from deckrun.driver.scene import JamProgress
from deckrun.driver.terminal import COMPILE_NOTICE, StatusLine
from deckrun.simulation import Simulation
from deckrun.solver.records import StepStats


class FakeTerminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def screen(text):
    """The lines a terminal shows for ``text`` ("\\r" back to column 0,
    "\\n" a new line, other characters overwrite), trailing blanks dropped."""
    lines, row, col = [[]], 0, 0
    for ch in text:
        if ch == "\r":
            col = 0
        elif ch == "\n":
            lines.append([])
            row, col = row + 1, 0
        else:
            line = lines[row]
            line.extend(" " * (col + 1 - len(line)))
            line[col] = ch
            col += 1
    return ["".join(line).rstrip() for line in lines]


@pytest.fixture(autouse=True)
def no_line_left():
    yield
    terminal.clear_status()


def with_etas(progress, etas):
    """Make ``progress.eta()`` return the values of ``etas`` in turn."""
    values = iter(etas)
    progress.eta = lambda: next(values)
    return progress


def test_a_shorter_bar_leaves_nothing_of_the_longer_one():
    out = FakeTerminal()
    p = with_etas(Progress("", 100, stream=out), [3777.0, 1777.0, 600.0, 384.0])
    for step in (10, 20, 30, 40):
        p.update(step, {})
        p.draw()
    got = out.getvalue()
    bars = [f"[{'#' * n}{'.' * (30 - n)}] {pc:5.1f}%  ETA {eta}"
            for n, pc, eta in ((3, 10.0, "1:02:57"), (6, 20.0, "29:37"),
                               (9, 30.0, "10:00"), (12, 40.0, "6:24"))]
    want = "\r" + bars[0]
    for before, after in zip(bars, bars[1:]):
        want += "\r" + after + " " * (len(before) - len(after))
    assert got == want
    assert screen(got) == [bars[-1]]                 # "ETA 6:24", not "ETA 6:240"


def test_thermo_rows_and_the_end_of_a_run_find_a_clean_line():
    out = FakeTerminal()
    p = with_etas(Progress("", 100, stream=out), [600.0, 384.0, 384.0])
    p.update(10, {})
    p.draw()
    p.clear()                                        # RunOutput.thermo: clear, row, draw
    out.write("          10       0.0001\n")
    p.update(20, {})
    p.draw()
    p.close()                                        # the run ends
    p.draw()                                         # nothing is drawn once closed
    out.write("jammed after 12 rigid steps\n")
    assert screen(out.getvalue()) == ["          10       0.0001",
                                      "jammed after 12 rigid steps", ""]
    last = f"[{'#' * 6}{'.' * 24}]  20.0%  ETA 6:24"
    assert not p.line.shown
    cleared = "\r" + last + "\r" + " " * len(last) + "\r"
    assert out.getvalue().endswith(cleared + "jammed after 12 rigid steps\n")


def test_a_line_is_cut_to_the_terminal_width():
    out = FakeTerminal()
    line = StatusLine(out, width=20)
    line.draw("x" * 50)
    line.draw("x" * 50)                               # the same text: not written again
    line.clear()
    assert out.getvalue() == "\r" + "x" * 19 + "\r" + " " * 19 + "\r"


def test_a_warning_clears_the_line_first():
    out = FakeTerminal()
    line = StatusLine(out)
    seen = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with terminal.stepping(out):
            line.draw("[###...] 10.0%  ETA 1:00")
            original = warnings.showwarning
            warnings.warn("mesh cache not writable")
            seen.append(out.getvalue())
        assert warnings.showwarning is not original   # restored on the way out
    assert len(caught) == 1
    assert seen[0] == "\r[###...] 10.0%  ETA 1:00\r" + " " * 24 + "\r"


def test_the_jam_line_is_padded_and_cleared():
    out = FakeTerminal()
    report = JamProgress(out, 1e-6, 1e-4)
    report.every_s = 0.0
    long_stats, short_stats = StepStats(), StepStats()
    long_stats.sweeps, short_stats.sweeps = 600, 10
    report(12345, long_stats, 1.5e-3, 2.5e-2)
    report(12346, short_stats, 1.5e-3, 2.5e-2)
    first = report.text(12345, long_stats, 1.5e-3, 2.5e-2, 0.0)
    second = report.text(12346, short_stats, 1.5e-3, 2.5e-2, 0.0)
    assert out.getvalue() == "\r" + first + "\r" + second + " "       # "...sweeps 10" + " "
    report.close()
    out.write("jammed after 12346 rigid steps: phi_0 = 0.8400\n")
    rows = screen(out.getvalue())
    assert rows == ["jammed after 12346 rigid steps: phi_0 = 0.8400", ""]     # no "ps 600"


def test_no_terminal_gets_one_plain_line_every_5_percent(monkeypatch):
    monkeypatch.setattr(outputs, "PLAIN_MIN_S", 0.0)
    log = io.StringIO()
    p = Progress("", 200, stream=log)
    for step in range(1, 201):
        p.update(step, {})
        p.draw()                                      # nothing: no terminal
    p.close()
    text = log.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert [line.split()[1] for line in lines] == [f"{k}%" for k in range(5, 101, 5)]
    assert lines[0].startswith("progress 5% (step 10 of 200), 0:00 elapsed, ETA ")
    assert lines[-1].startswith("progress 100% (step 200 of 200)")


def test_no_terminal_lines_are_a_second_apart_at_least():
    log = io.StringIO()
    p = Progress("", 200, stream=log)
    for step in range(1, 201):                        # 200 steps within a second
        p.update(step, {})
    assert len(log.getvalue().splitlines()) == 1


def test_no_terminal_without_a_step_cap_prints_every_minute(monkeypatch):
    monkeypatch.setattr(outputs, "PLAIN_MIN_S", 0.0)
    monkeypatch.setattr(outputs, "PLAIN_EVERY_S", 0.0)
    log = io.StringIO()
    p = Progress("", None, stream=log)
    p.update(3, {})
    assert log.getvalue() == "progress (step 3), 0:00 elapsed, ETA --\n"


def test_no_terminal_jam_lines_are_plain():
    log = io.StringIO()
    report = JamProgress(log, 1e-6, 1e-4)
    report.every_s = 0.0
    stats = StepStats()
    stats.sweeps = 7
    report(5, stats, 1e-3, 1e-2)
    report.close()
    assert log.getvalue() == ("prepare jam: step 5, 0 s, kinetic 1.00e-03 (jammed below 1e-06), "
                              "wall I 1.00e-02 (below 0.0001), NLGS sweeps 7\n")


def test_the_jam_line_says_how_far_each_test_is():
    # one step's values are shown; the line also gives the quiet run
    # against settle_steps and the stationary test's drift against phi_tol
    from deckrun.driver.protocol import JamState

    log = io.StringIO()
    report = JamProgress(log, 1e-6, 1e-4)
    report.every_s = 0.0
    stats = StepStats()
    stats.sweeps = 7
    state = JamState(100.0, 1e-4, 1000, 1e-6, 1e-4, 20, 5, quiet=3, longest_quiet=9)
    report(5, stats, 1e-7, 5e-5, state)
    state.drift = 2.5e-7
    report(6, stats, 1e-7, 5e-5, state)
    first, second = log.getvalue().splitlines()
    assert first == ("prepare jam: step 5, 0 s, kinetic 1.00e-07 (jammed below 1e-06), wall I "
                     "5.00e-05 (below 0.0001), quiet 3 of 20 steps (longest 9), phi drift - "
                     "(below 3e-06), NLGS sweeps 7")
    assert "phi drift 2.5e-07 (below 3e-06)" in second


def _compile_event():
    from numba.core import event

    with event.trigger_event("numba:compile", data={}):
        pass


def test_the_compile_notice_is_said_once_when_numba_compiles(monkeypatch):
    monkeypatch.setattr(terminal, "_compile_noticed", False)
    out = FakeTerminal()
    line = StatusLine(out)
    _compile_event()                                  # outside a run: nothing
    assert out.getvalue() == ""
    with terminal.stepping(out):
        line.draw("[#..] 1.0%")
        _compile_event()                              # numba starts compiling
        _compile_event()
    assert out.getvalue() == "\r[#..] 1.0%\r" + " " * 10 + "\r" + COMPILE_NOTICE + "\n"
    with terminal.stepping(out):                      # a later run of the process
        _compile_event()
    assert out.getvalue().count(COMPILE_NOTICE) == 1


def test_a_real_compilation_says_the_notice(monkeypatch):
    import numba

    monkeypatch.setattr(terminal, "_compile_noticed", False)
    log = io.StringIO()
    with terminal.stepping(log):
        assert numba.njit(lambda x: x + 1)(1) == 2    # not cached: compiled now
    assert log.getvalue() == COMPILE_NOTICE + "\n"


def test_a_run_on_a_terminal_leaves_only_its_rows(tmp_path, monkeypatch):
    """Thermo rows and the progress bar on one terminal (stdout and stderr):
    what the screen shows at the end is the table, nothing of a bar."""
    out = FakeTerminal()
    monkeypatch.setattr("sys.stderr", out)
    monkeypatch.setattr(terminal, "_compile_noticed", True)
    deck = ("units si\nmaterial steel rigid E 2e11 nu 0.3 density 7800\n"
            "particle add shape disk x 0 y 0 diameter 1e-3 material steel rigid\n"
            "particle add shape disk x 2e-3 y 0 diameter 1e-3 material steel rigid\n"
            "timestep 1e-5\nthermo 10 step time\nrun 25\nprint done\n")
    Interpreter(Simulation(output_dir=tmp_path), stdout=out).run_text(deck, "t.deck")
    rows = screen(out.getvalue())
    assert [r.split()[0] for r in rows[1:-2]] == ["0", "10", "20", "25"]
    assert rows[0].split() == ["step", "time"] and rows[-2:] == ["done", ""]
    assert "#" in out.getvalue()                      # the bar was drawn, and cleared


def test_a_plain_line_of_a_run_until_names_its_condition_not_the_step_cap():
    # ``run until PE >= 0.3`` reports the condition's progress; the step cap
    # (max_steps, often 10^7) says nothing about how far the run is
    stream = io.StringIO()
    progress = Progress("PE >= 0.3", 10_000_000, stream=stream)
    progress.update(1, {"PE": 1e-4})
    progress.update(50, {"PE": 0.03})
    line = progress.plain_text()
    assert line.startswith("progress ") and "of PE >= 0.3 (step 50)" in line
    assert "10000000" not in line
