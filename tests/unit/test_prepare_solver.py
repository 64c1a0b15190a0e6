"""The rigid preparation's contact solver: its own NLGS memory (``prepare
jam ... anderson M``, default JAM_ANDERSON; 0 plain NLGS), whatever the
soft stage's ``solver ... anderson``; the soft stage gets its own setting
back after the preparation, even when the preparation fails."""

import io
import json

import pytest

from deckrun.errors import NumericalFailure
from deckrun.interpreter import Interpreter
from deckrun.driver import protocol
from deckrun.driver.protocol import JAM_ANDERSON

DECK = ("material m neohookean E 1e6 nu 0.45 density 1000\n"
        "particles create 5 shape polygon 5 diameter 1e-3 material m\n"
        "walls box\n{solver}{prepare}\n")


@pytest.mark.parametrize("solver, prepare, during, after", [
    ("", "prepare jam stress 100", JAM_ANDERSON, 5),
    ("", "prepare jam stress 100 anderson 0", 0, 5),
    ("solver nlgs anderson 3\n", "prepare jam stress 100", JAM_ANDERSON, 3),
    ("solver nlgs anderson 0\n", "prepare jam stress 100 anderson 2", 2, 0),
])
def test_the_preparation_has_its_own_nlgs_acceleration(monkeypatch, tmp_path, solver, prepare,
                                                       during, after):
    seen = []

    def stop_at_once(engine, *args):
        seen.append((engine.settings.anderson, engine.settings.anderson_order))
        raise NumericalFailure("prepare jam: stopped by the test")

    monkeypatch.setattr(protocol, "_jam", stop_at_once)
    # (a stopped preparation writes its last state into the output folder)
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    with pytest.raises(NumericalFailure, match="stopped by the test"):
        interp.run_text(DECK.format(solver=solver, prepare=prepare), "t.deck")
    # the preparation varies Anderson's sweep order solve by solve; the
    # soft stage keeps the detection order
    assert seen == [(during, "varied")]
    assert interp.sim.scene.engine.settings.anderson == after
    assert interp.sim.scene.engine.settings.anderson_order == "detection"


def test_run_json_records_both(tmp_path):
    interp = Interpreter(output_dir=tmp_path, stdout=io.StringIO())
    interp.run_text(DECK.format(solver="", prepare="prepare jam stress 100 anderson 4")
                    + "compress isotropic inertial 1e-4\nrun 1\n", "t.deck")
    info = json.loads((tmp_path / "run.json").read_text())
    assert (info["jam_nlgs_anderson"], info["nlgs_anderson"]) == (4, 5)

