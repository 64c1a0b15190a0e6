"""The extremes matrix's N = 500 cell (docs/validation.md, issue 10 item 6):
500 soft disks, in contact from the first step (a square lattice of touching
1 mm disks read with ``particles read``: no preparation, which at N = 500
costs minutes), compressed quasi-statically by the four walls, mu = 0.4.
Every step's contact solve must converge, thermo.csv and the dump must hold
only finite numbers, the pressure must grow with the strain, and the wall
and stress pressures must come to agree (static equilibrium) once the
start-up transient has passed."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from deckrun.interpreter import Interpreter
from deckrun.io.vtk_output import read_dump

DECK = """units      si
seed       3
material   gel neohookean E 1.0e6 nu 0.495 density 1000
particles  read lattice.csv material gel
walls      box
friction   particle-particle 0.4 particle-wall 0.0
solver     nlgs tol 1e-4 integrator quasistatic strain_step 1e-3
compress   isotropic velocity 0.01
thermo     1 step time phi P P_stress PE Z nlgs_sweeps nlgs_error newton_iters
dump       particles every 5 file out/lattice
run        5
"""


@pytest.mark.slow
def test_500_soft_disks_compress_quasistatically(tmp_path):
    nx, ny, d = 25, 20, 1e-3
    rows = [f"box,0,{nx * d!r},0,{ny * d!r}", "x,y,diameter"]
    rows += [f"{(i + 0.5) * d!r},{(j + 0.5) * d!r},{d!r}" for j in range(ny) for i in range(nx)]
    (tmp_path / "lattice.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "in.deck").write_text(DECK)
    interp = Interpreter(output_dir=tmp_path)
    try:
        interp.run_file(str(tmp_path / "in.deck"))
    finally:
        interp.close()
    assert len(interp.sim.scene.particles) == 500
    with open(tmp_path / "thermo.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 6
    for row in table:
        for key, value in row.items():
            assert value == "" or math.isfinite(float(value)), (key, value)
    steps = table[1:]
    assert all(float(r["nlgs_error"]) <= 1e-4 for r in steps)       # every solve converged
    pe = np.array([float(r["PE"]) for r in steps])
    assert pe[0] > 0 and np.all(np.diff(pe) > 0)
    # the walls start at once from a force-free lattice: the first steps are
    # a transient (measured P_stress / P = 0.890, 0.985), then static
    # equilibrium within 1 % (0.9933, 0.9906, 0.9960: each step of 1e-3
    # strain rearranges the lattice a little, so the imbalance left by a
    # step need not fall from one step to the next)
    dev = np.abs(np.array([float(r["P_stress"]) / float(r["P"]) for r in steps]) - 1)
    assert dev[0] > dev[1] > max(dev[2:]) and np.all(dev[2:] < 0.01), dev
    dump = sorted((tmp_path / "out").glob("lattice_*.vtu"))
    assert dump, "no particle dump written"
    points, _, point_data, cell_data = read_dump(dump[-1])
    assert points.shape[0] > 500 * 50                              # every body meshed
    for array in (points, *point_data.values(), *cell_data.values()):
        assert np.all(np.isfinite(array))
