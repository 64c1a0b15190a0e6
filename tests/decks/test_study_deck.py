"""The paper's study as a shipped deck (issue 11, item 3): decks/study/in.study
checks for each of the ten cases with the paper's values as its defaults,
and one tiny case (N = 8, to P/E = 1e-3) runs through ``deckrun sweep`` on
a LocalCluster of one worker, leaving checkpoints, a summary row, every
figure of deckrun.plots drawable from its folder, its report and the
sweep's index page. The sweep machinery itself (kills, resumes, failures,
re-runs) is tested in test_sweep.py."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest

from deckrun.errors import DeckError
from deckrun.interpreter import Interpreter
from deckrun.io.checkpoint import read_index
from deckrun.plots import FIGURES
from deckrun.sweep import build_cases, run_sweep
from deckrun.sweep.cli import _check_cases
from deckrun.sweep.runner import DONE_FILE, SUMMARY_FILE

STUDY = Path(__file__).resolve().parents[2] / "decks" / "study" / "in.study"
PAPER = {"shape": ["pentagon", "disk"], "mu": ["0", "0.1", "0.2", "0.4", "0.8"]}


def test_the_ten_cases_check_with_the_paper_values_as_defaults():
    cases = build_cases(PAPER)
    assert len(cases) == 10 and cases[0].name == "shape=pentagon_mu=0"
    _check_cases(str(STUDY), cases)                           # raises on a bad case
    interp = Interpreter(check=True, stdout=io.StringIO())
    interp.run_file(str(STUDY))
    defaults = {name: interp.variables.text(name) for name in ("N", "I0", "PE_final", "shape")}
    assert defaults == {"N": "500", "I0": "1.0e-4", "PE_final": "0.3", "shape": "pentagon"}
    with pytest.raises(DeckError, match="shape_square.inc"):
        _check_cases(str(STUDY), build_cases({"shape": ["square"]}))


@pytest.mark.slow
def test_a_tiny_case_runs_through_the_sweep(tmp_path):
    cases = build_cases({"shape": ["pentagon"], "mu": ["0.4"], "N": ["8"], "PE_final": ["1e-3"],
                         "checkpoint_every": ["100"]})
    stream = io.StringIO()
    result = run_sweep(STUDY, cases, tmp_path, workers=1, stream=stream, progress_every=60)
    name = cases[0].name
    assert result.records[name]["status"] == "done", stream.getvalue() + \
        (tmp_path / name / "stderr.log").read_text()
    case = tmp_path / name
    assert (case / DONE_FILE).exists() and read_index(case)          # checkpoints to resume from
    with open(tmp_path / SUMMARY_FILE, newline="") as handle:
        row = next(csv.DictReader(handle))
    assert float(row["PE"]) >= 1e-3 and row["run_shape"] == "polygon" and row["n_particles"] == "8"
    assert float(row["phi_jam"]) > 0 and float(row["Z_jam"]) > 0
    # the deck records what every figure needs (the snapshot from its dumps)
    page = (case / "report.html").read_text(encoding="utf-8")
    # every figure but those of other scenes (a mixture's kinds, a shear: FigureSpec.applies)
    ours = sum(1 for spec in FIGURES.values() if spec.applies is None)
    assert f"Figures ({ours} drawn, 0 skipped)" in page and {"kinds", "shear"} <= set(FIGURES)
    assert f'<a href="{name}/report.html">' in (tmp_path / "index.html").read_text()


@pytest.mark.slow
def test_jam_mu_jams_without_friction_and_compresses_with_the_run_s(tmp_path):
    # the same packing jammed at mu 0 whatever the run's mu: the jammed state
    # of -var jam_mu 0 -var mu 0.4 is that of the frictionless run, while the
    # compression after it, and run.json, have mu 0.4
    import json

    def run(name, **variables):
        values = {"N": "8", "PE_final": "2e-4", **variables}
        interp = Interpreter(variables={k: [v] for k, v in values.items()},
                             output_dir=str(tmp_path / name), stdout=io.StringIO())
        interp.run_file(str(STUDY))
        return json.loads((tmp_path / name / "run.json").read_text())

    frictionless = run("mu0", mu="0")
    switched = run("switched", mu="0.4", jam_mu="0")
    frictional = run("mu04", mu="0.4")
    assert switched["phi_jam"] == frictionless["phi_jam"]
    assert switched["Z_jam"] == frictionless["Z_jam"]
    assert switched["mu"] == 0.4 and frictionless["mu"] == 0.0
    assert frictional["phi_jam"] != frictionless["phi_jam"]       # jamming with mu 0.4 differs
