"""ParaView reads what the dumps write.

A small deck (three soft particles in a box, squeezed by a descending top
wall) dumps particles, contacts and walls; ``pvpython`` loads each ``.pvd``
with ParaView's own PVDReader and reports, as JSON, its time steps and, at
the last one, the cell/point counts, the array names, their component
counts and ranges. They must match what the deck produced, as read from the
engine that ran it. Skipped where ``pvpython`` is not on the PATH (CI
images without ParaView); the vtk-level round trip is tested elsewhere.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess

import numpy as np
import pytest

from deckrun.contact.pairs import pair_forces_of
from deckrun.interpreter import Interpreter

EVERY, STEPS, H = 5, 22, 0.01

DECK = f"""\
units      si
material   gel neohookean E 1e5 nu 0.3 density 1000
mesh       triangles 48 formulation T3-ANP
friction   particle-particle 0.3 particle-wall 0
wall       add -1 0 1 0
wall       add 1 0 1 3
wall       add 1 1.85 -1 1.85 velocity 0 -0.5
wall       add -1 3 -1 0
particle   add shape disk x -0.5 y 0.5 diameter 1 material gel
particle   add shape disk x 0.5 y 0.5 diameter 1 material gel
particle   add shape polygon 5 x 0 y 1.35 diameter 1 material gel
gravity    0 -9.81
solver     nlgs tol 1e-5 max_sweeps 5000
timestep   {H}
thermo     {EVERY} step time Z nlgs_sweeps
dump       particles every {EVERY} file out/p
dump       contacts every {EVERY} file out/c
dump       walls every {EVERY} file out/w
run        {STEPS}
"""

PVSCRIPT = r"""
import json, sys
from paraview.simple import PVDReader, UpdatePipeline
out = {}
for path in sys.argv[1:]:
    r = PVDReader(FileName=path)
    r.UpdatePipelineInformation()
    ts = r.TimestepValues
    ts = [] if ts is None else (list(ts) if hasattr(ts, "__len__") else [ts])
    last = ts[-1] if ts else 0.0
    UpdatePipeline(time=last, proxy=r)
    info = r.GetDataInformation()
    def arrays(group):
        return {k: {"components": group[k].GetNumberOfComponents(),
                    "range": list(group[k].GetRange(0))} for k in group.keys()}
    out[path] = {"times": [float(t) for t in ts], "n_cells": info.GetNumberOfCells(),
                 "n_points": info.GetNumberOfPoints(),
                 "cell": arrays(r.CellData), "point": arrays(r.PointData)}
print("JSON" + json.dumps(out))
"""

PARTICLE_CELL = {"cauchy_stress", "pressure", "von_mises", "J", "particle_id", "rearrangement"}
PARTICLE_POINT = {"displacement", "velocity"}
CONTACT_CELL = {"normal_force", "tangential_force", "status", "strong"}


@pytest.fixture(scope="module")
def dumped(tmp_path_factory):
    pvpython = shutil.which("pvpython")
    if pvpython is None:
        pytest.skip("pvpython not on PATH: ParaView is not installed here "
                    "(the ParaView read-back check needs it)")
    tmp = tmp_path_factory.mktemp("paraview")
    deck = tmp / "dumps.deck"
    deck.write_text(DECK)
    interp = Interpreter(output_dir=tmp, stdout=io.StringIO())
    try:
        assert interp.run_file(str(deck)) == 0
    finally:
        interp.close()
    script = tmp / "read_pvd.py"
    script.write_text(PVSCRIPT)
    files = [str(tmp / "out" / f"{k}.pvd") for k in ("p", "c", "w")]
    proc = subprocess.run([pvpython, str(script), *files], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("JSON"))
    report = json.loads(line[4:])
    return interp.sim.scene.engine, {k: report[f] for k, f in zip("pcw", files)}


def dump_steps():
    # every EVERY steps from the run's starting state, plus its last step
    return sorted(set(range(0, STEPS + 1, EVERY)) | {STEPS})


@pytest.mark.parametrize("kind", ["p", "c", "w"])
def test_time_steps_are_the_dumps(dumped, kind):
    _, report = dumped
    times = report[kind]["times"]
    assert len(times) == len(dump_steps()) == 6
    np.testing.assert_allclose(times, [H * s for s in dump_steps()], rtol=1e-12, atol=1e-15)


def test_particle_mesh_at_the_last_step(dumped):
    eng, report = dumped
    p = report["p"]
    groups = [g for g in eng.store.groups if len(g)]
    assert len(groups) == 2                          # disk mesh and pentagon mesh
    cells = sum(len(g) * g.elements.shape[0] for g in groups)
    points = sum(len(g) * g.X.shape[1] for g in groups)
    assert p["n_cells"] == cells
    assert p["n_points"] == points
    assert set(p["cell"]) == PARTICLE_CELL
    assert set(p["point"]) == PARTICLE_POINT
    # 2-vectors padded to 3 components, tensors to 9 (docs/architecture.md)
    assert p["point"]["displacement"]["components"] == 3
    assert p["point"]["velocity"]["components"] == 3
    assert p["cell"]["cauchy_stress"]["components"] == 9
    assert p["cell"]["particle_id"]["range"] == [0, 2]
    # squeezed particles: J < 1 somewhere, finite everywhere
    lo, hi = p["cell"]["J"]["range"]
    assert 0.5 < lo < 1.0 and hi < 1.5
    # displacement x at the last step, as the engine has it
    ux = np.concatenate([g.u[..., 0].ravel() for g in groups])
    np.testing.assert_allclose(p["point"]["displacement"]["range"], [ux.min(), ux.max()],
                               rtol=1e-12, atol=1e-15)


def test_contact_network_at_the_last_step(dumped):
    eng, report = dumped
    c = report["c"]
    pf = pair_forces_of(eng.contact_forces())
    loaded = pf.n_active > 0
    assert loaded.sum() >= 3                         # the scene is squeezed
    assert c["n_cells"] == int(loaded.sum())         # one line per load-bearing pair
    assert c["n_points"] == 2 * int(loaded.sum())
    assert CONTACT_CELL <= set(c["cell"])
    fn = np.abs(pf.f_n[loaded])
    np.testing.assert_allclose(c["cell"]["normal_force"]["range"], [fn.min(), fn.max()],
                               rtol=1e-12)
    assert set(c["cell"]["status"]["range"]) <= {0, 1, 2}
    assert c["cell"]["strong"]["range"] == [0, 1]


def test_walls_at_the_last_step(dumped):
    eng, report = dumped
    w = report["w"]
    assert w["n_cells"] == 4 and w["n_points"] == 8
    assert "normal_force" in w["cell"]
    f = eng.wall_normal_forces()
    np.testing.assert_allclose(w["cell"]["normal_force"]["range"], [f.min(), f.max()],
                               rtol=1e-12, atol=1e-15)
