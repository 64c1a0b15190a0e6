"""Every dump writes the end state of a run, whatever its interval (``end
no`` turns it off), and the last good state of a run stopped by a
numerical failure; no step is written twice; the thermo table and the
computes get the end state the same way."""

import io

import pytest

from deckrun.errors import NumericalFailure
from deckrun.interpreter import Interpreter
from deckrun.io.pvd import read_pvd
from deckrun.simulation import Simulation
from deckrun.solver.engine import Engine

#: two rigid disks at rest, apart: nothing happens, each step is fast
SCENE = ("units si\nmaterial steel rigid E 2e11 nu 0.3 density 7800\n"
         "particle add shape disk x 0 y 0 diameter 1e-3 material steel rigid\n"
         "particle add shape disk x 2e-3 y 0 diameter 1e-3 material steel rigid\n"
         "timestep 1e-5\n")


def run_deck(tmp_path, text):
    sim = Simulation(output_dir=tmp_path)
    Interpreter(sim, stdout=io.StringIO(), output_dir=tmp_path).run_text(SCENE + text, "t.deck")
    return sim


def dumped_steps(tmp_path, stem):
    """The steps of series ``stem`` (from its .pvd), checked against its files."""
    entries = read_pvd(tmp_path / f"{stem}.pvd")
    files = sorted(p.name for p in tmp_path.glob(f"{stem}_*.vt?"))
    assert sorted(e.file for e in entries) == files
    return [int(e.file.rsplit("_", 1)[1].split(".")[0]) for e in entries]


def thermo_steps(tmp_path):
    lines = (tmp_path / "thermo.csv").read_text().splitlines()
    return [int(line.split(",")[0]) for line in lines[1:]]


def test_the_end_state_is_dumped_when_thermo_wrote_that_step(tmp_path):
    run_deck(tmp_path, "thermo 100 step time\ndump particles every 100000 file p\n"
                       "dump walls every 100000 file w\nrun 2000\n")
    assert dumped_steps(tmp_path, "p") == [0, 2000]
    assert dumped_steps(tmp_path, "w") == [0, 2000]
    assert thermo_steps(tmp_path) == list(range(0, 2001, 100))


def test_a_step_is_written_once_and_every_output_gets_the_end(tmp_path):
    run_deck(tmp_path, "thermo 50 step time\ndump particles every 100 file p\n"
                       "dump walls every 20 file w\ncompute z coordination every 100\n"
                       "run 250\n")
    assert dumped_steps(tmp_path, "p") == [0, 100, 200, 250]
    assert dumped_steps(tmp_path, "w") == [0, 20, 40, 60, 80, 100, 120, 140, 160, 180,
                                           200, 220, 240, 250]
    assert thermo_steps(tmp_path) == [0, 50, 100, 150, 200, 250]
    rows = (tmp_path / "z.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [0, 100, 200, 250]


def test_end_no_leaves_the_end_out(tmp_path):
    sim = run_deck(tmp_path, "thermo 100 step time\ndump particles every 100000 file p end no\n"
                             "dump walls every 100000 file w end yes\nrun 250\n")
    assert [d.end for d in sim.dumps] == [False, True]
    assert dumped_steps(tmp_path, "p") == [0]
    assert dumped_steps(tmp_path, "w") == [0, 250]


def test_a_second_run_starts_where_the_first_ended(tmp_path):
    run_deck(tmp_path, "thermo 100 step time\ndump particles every 100000 file p\n"
                       "dump walls every 100000 file w end no\nrun 30\nrun 20\n")
    assert dumped_steps(tmp_path, "p") == [0, 30, 50]
    # a run's start is dumped whatever `end`: the second run's start, step 30
    assert dumped_steps(tmp_path, "w") == [0, 30]
    assert thermo_steps(tmp_path) == [0, 30, 50]


def test_a_numerical_failure_dumps_the_last_good_state_in_every_series(tmp_path, monkeypatch):
    step = Engine.step

    def failing_step(engine, h):
        if engine.step_count == 7:           # the state stays that of step 7, the last good one
            raise NumericalFailure("non-finite velocity of body 0 at step 8")
        return step(engine, h)

    monkeypatch.setattr(Engine, "step", failing_step)
    written = r"last good state written to .*last_good_000007\.vtu"
    with pytest.raises(NumericalFailure, match=written):
        run_deck(tmp_path, "thermo 100 step time\ndump particles every 100000 file p\n"
                           "dump contacts every 5 file c\ndump walls every 100000 file w end no\n"
                           "run 20\n")
    assert dumped_steps(tmp_path, "p") == [0, 7]
    assert dumped_steps(tmp_path, "c") == [0, 5, 7]
    assert dumped_steps(tmp_path, "w") == [0]
    assert dumped_steps(tmp_path, "last_good") == [7]
    assert thermo_steps(tmp_path) == [0]     # the thermo table as before: no row of the failure


def test_the_dump_command_documents_end():
    from deckrun.commands.output import Dump

    end = {k.name: k for k in Dump.schema.keywords}["end"]
    assert end.default is True
    assert "end no" in Dump.__doc__


def test_a_run_after_read_restart_does_not_dump_the_restart_step_again(tmp_path):
    run_deck(tmp_path, "thermo 100 step time\ndump particles every 100000 file p\n"
                       "dump walls every 100000 file w end no\nrun 30\nwrite_restart r.restart\n")
    sim = Simulation(output_dir=tmp_path)
    Interpreter(sim, stdout=io.StringIO(), output_dir=tmp_path).run_text(
        "read_restart r.restart\nrun 20\n", "again.deck", folder=str(tmp_path))
    assert dumped_steps(tmp_path, "p") == [0, 30, 50]
    assert dumped_steps(tmp_path, "w") == [0, 30]      # `end no`: the second run's start
    assert thermo_steps(tmp_path) == [0, 30, 50]


def test_a_dump_at_levels_writes_the_first_step_past_each(tmp_path):
    # time grows by the 1e-5 s timestep: 1.055e-3 s is first reached at step
    # 106, 2.505e-3 s at 251; the second run starts past both levels (behind
    # it, seen from its start), so it dumps its start and end only
    sim = run_deck(tmp_path, "thermo 1000 step time\n"
                             "dump particles every 100000 file p at time 1.055e-3 2.505e-3\n"
                             "run 400\nrun 100\n")
    assert sim.dumps[0].at == ("time", (1.055e-3, 2.505e-3))
    assert dumped_steps(tmp_path, "p") == [0, 106, 251, 400, 500]


def test_levels_and_the_interval_share_a_step_once(tmp_path):
    run_deck(tmp_path, "thermo 1000 step time\n"
                       "dump particles every 100 file p at time 9.95e-4 9.99e-4\nrun 150\n")
    # both levels are first reached at step 100, which the interval dumps anyway
    assert dumped_steps(tmp_path, "p") == [0, 100, 150]
