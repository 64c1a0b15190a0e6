"""The rigid preparation's contact solver: plain NLGS unless ``prepare jam
... anderson M`` asks, whatever the soft stage's ``solver ... anderson``
(Anderson changes the jammed network, docs/speed_accuracy.md); the soft
stage gets its own setting back after the preparation, even when the
preparation fails."""

import io
import json

import pytest

from deckrun.errors import NumericalFailure
from deckrun.interpreter import Interpreter
from deckrun.run import protocol

DECK = ("material m neohookean E 1e6 nu 0.45 density 1000\n"
        "particles create 5 shape polygon 5 diameter 1e-3 material m\n"
        "walls box\n{solver}{prepare}\n")


@pytest.mark.parametrize("solver, prepare, during, after", [
    ("", "prepare jam stress 100", 0, 5),
    ("", "prepare jam stress 100 anderson 5", 5, 5),
    ("solver nlgs anderson 3\n", "prepare jam stress 100", 0, 3),
    ("solver nlgs anderson 0\n", "prepare jam stress 100 anderson 2", 2, 0),
])
def test_the_preparation_has_its_own_nlgs_acceleration(monkeypatch, solver, prepare, during,
                                                       after):
    seen = []

    def stop_at_once(engine, *args):
        seen.append((engine.settings.anderson, engine.settings.anderson_order))
        raise NumericalFailure("prepare jam: stopped by the test")

    monkeypatch.setattr(protocol, "_jam", stop_at_once)
    interp = Interpreter(stdout=io.StringIO())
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


def test_frictionless_disks_jam_with_anderson():
    # The regression deck's 16 frictionless disks (seed 11): with Anderson
    # sweeping every solve in the same detection order, each solve met tol
    # at its first check with the same bias, the force-driven walls kept
    # creeping at an inertial number of 1.4-2.7e-4 and the packing took
    # 24950 steps to count as jammed; with the order varied solve by solve
    # it jams in 964 (plain NLGS: 899). 3000 leaves room for a chaotic
    # change of path and is far from the creep.
    deck = ("seed 11\nmaterial rubber neohookean E 1e6 nu 0.495 density 1000\n"
            "particles create 16 shape disk diameter 1.0e-3 spread 0.8 1.2 material rubber\n"
            "mesh triangles 92 formulation T3-ANP\n"
            "friction particle-particle 0 particle-wall 0.0\nwalls box\n"
            "solver nlgs tol 1e-4 theta 0.5\n"
            "prepare jam stress 100 anderson 5 max_steps 3000\n")
    interp = Interpreter(stdout=io.StringIO())
    interp.run_text(deck, "disks.deck")
    jam = interp.sim.scene.jam
    assert jam.steps < 3000
    assert jam.anderson == 5
