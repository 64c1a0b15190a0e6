"""The Interpreter's command hooks: one execute_line, what a subclass adds around it."""

import io

import pytest

from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter


class Recording(Interpreter):
    """Echoes nothing on line 2, skips ``units``, records every hook call."""

    def __init__(self, **kw):
        super().__init__(stdout=io.StringIO(), echo=True, **kw)
        self.calls = []

    def echo_line(self, line, ordinal):
        return ordinal != 2

    def before_command(self, call):
        self.calls.append(("before", call.name, call.ordinal))
        return call.name != "units"

    def after_command(self, call, failed):
        self.calls.append(("after", call.name, call.ordinal, failed))


def test_hooks_surround_each_command_and_can_skip_it():
    interp = Recording()
    interp.run_text('print one\nprint two\nunits si\nif "1 > 0" then "print three"\n', "t.deck")
    assert interp.stdout.getvalue().splitlines() == [
        "print one", "one", "two", "units si", 'if "1 > 0" then "print three"',
        "print three", "three"]
    assert interp.calls == [
        ("before", "print", 1), ("after", "print", 1, False),
        ("before", "print", 2), ("after", "print", 2, False),
        ("before", "units", 3),                                   # skipped: no after
        ("before", "if", 4), ("before", "print", 5), ("after", "print", 5, False),
        ("after", "if", 4, False)]
    assert interp.lines_run == 5
    assert (interp.current_line.pos.line, interp.current_line.pos.col) == (4, 18)  # the quoted one


def test_after_command_hears_of_a_failure():
    interp = Recording()
    with pytest.raises(DeckError):
        interp.run_text("jump SELF nowhere\n", "t.deck")
    assert interp.calls[-1] == ("after", "jump", 1, True)


def test_check_mode_passes_only_control_commands_to_the_hooks():
    interp = Recording(check=True)
    interp.run_text("units si\nprint hi\n", "t.deck")
    assert [c[1] for c in interp.calls] == ["print", "print"]
