"""Every ``fidelity`` preset runs every canonical deck (issue 10 item 4):
decks/in.pentagons and decks/in.disks, mu = 0 and 0.8, from
``particles create`` through the rigid preparation into the quasi-static
compaction, at N = 8 to P/E = 1e-3 (the full runs are measured in
docs/speed_accuracy.md, not here). Each run must exit 0 with the preset's
element on its particles, reach the target, and write only finite numbers."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from deckrun.settings import FIDELITY_PRESETS

DECKS = Path(__file__).resolve().parents[2] / "decks"


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(FIDELITY_PRESETS))
@pytest.mark.parametrize("mu", ["0", "0.8"])
@pytest.mark.parametrize("deck", ["in.pentagons", "in.disks"])
def test_preset_runs_the_canonical_deck(tmp_path, deck, mu, preset):
    proc = subprocess.run(
        [sys.executable, "-m", "deckrun", str(DECKS / deck), "-o", str(tmp_path),
         "-var", "N", "8", "-var", "mu", mu, "-var", "fidelity", preset,
         "-var", "PE_final", "1e-3", "--log", "none"],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(tmp_path / "thermo.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[-1]["PE"]) >= 1e-3
    for row in rows:
        for key, value in row.items():
            assert value == "" or math.isfinite(float(value)), (key, value)
    info = json.loads((tmp_path / "run.json").read_text())
    expected = FIDELITY_PRESETS[preset]
    assert info["fidelity"] == preset and info["formulation"] == expected.formulation
    assert info["triangles"] == expected.triangles and info["nlgs_tol"] == expected.tol
