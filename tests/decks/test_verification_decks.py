"""Verification scenes written as decks (issue 4): tests/decks/verification/.

Each deck builds an explicit scene with ``particle add`` / ``wall add`` /
``gravity`` / ``timestep`` / ``run N``; the tests run it through the
Interpreter, as ``deckrun DECK`` does, and check the physics on the engine
the deck built (``interp.sim.scene.engine``) against closed forms
(REFERENCE.md §B). The same physics is verified on engine-built scenes in
tests/verification/test_contact_*.py; these tests check that the deck
commands reach the engine with the meaning the documentation gives them.

A deck only leaves its final state behind, so where a test needs the time
history (sliding acceleration, per-step action-reaction and gaps) it wraps
``Engine.step`` with a recorder that reads the engine after every step and
changes nothing.

The run-time failures (time step 100 x too large, deep initial overlap) are
run through the ``deckrun`` command line in a subprocess, to check the exit
status and the one-line error a user sees.
"""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from deckrun.interpreter import Interpreter
from deckrun.solver.engine import Engine

#: whole deck scenes (seconds to tens of seconds each): `pytest -m "not slow"` skips them
pytestmark = pytest.mark.slow

HERE = Path(__file__).parent / "verification"

MU = 0.5          # incline_block.deck: particle-wall mu
G0 = 9.81         # incline_block.deck: |g|
H_INCLINE = 1e-3  # incline_block.deck: time step, s


# ---------------------------------------------------------------- helpers

@pytest.fixture
def recorder(monkeypatch):
    """Wrap Engine.step: after each step append what the tests read
    (read-only: the wrapped step is the engine's own)."""
    records = []
    step = Engine.step

    def recording_step(self, h=None):
        stats = step(self, h)
        records.append({"stats": stats, "summary": self.particle_summary(),
                        "contacts": self.contact_forces(), "pairs": self.pair_forces(),
                        "body_forces": self.body_contact_forces(),
                        "wall_forces": self.wall_forces()})
        return stats

    monkeypatch.setattr(Engine, "step", recording_step)
    return records


def run_deck(name, output_dir, **variables):
    """Run verification deck ``name`` with ``-var`` style variables; returns the engine."""
    interp = Interpreter(variables={k: [str(v)] for k, v in variables.items()},
                         output_dir=output_dir, stdout=io.StringIO())
    try:
        status = interp.run_file(str(HERE / f"{name}.deck"))
    finally:
        interp.close()
    assert status == 0
    return interp.sim.scene.engine


def body_masses(engine):
    """Mass of every body (kg/m), in global body order."""
    st = engine.store
    m = np.zeros(st.nbody)
    m[st.rigid.ids] = st.rigid.mass
    for grp in st.groups:
        if len(grp):
            m[grp.ids] = grp.mass.sum(1)
    return m


def run_cli(name, output_dir):
    """``deckrun DECK -o DIR`` in a subprocess: (exit status, stdout, stderr)."""
    exe = Path(sys.executable).with_name("deckrun")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "deckrun.cli"]
    proc = subprocess.run(cmd + [str(HERE / f"{name}.deck"), "-o", str(output_dir)],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
    return proc.returncode, proc.stdout, proc.stderr


def assert_action_reaction(rec, scale):
    """Per-body contact forces (from the impulses applied to the dofs,
    H^T r / h) equal the sums of that body's pair forces, and every pair's
    forces on its two bodies cancel: 1e-10 of ``scale`` (the forces are
    sums of a few dozen terms of size ``scale``: round-off is ~1e-15 x
    scale; 1e-10 leaves room and still catches any lost impulse)."""
    pf, fb, fw = rec["pairs"], rec["body_forces"], rec["wall_forces"]
    nbody = fb.shape[0]
    from_pairs = np.zeros((nbody, 2))
    on_walls = np.zeros_like(fw)
    for i, j, f in zip(pf.first, pf.second, pf.force):
        from_pairs[i] += f                  # force on `first` from `second`
        if j >= 0:
            from_pairs[j] -= f              # the reaction on the other particle
        else:
            on_walls[-1 - j] -= f           # ... or on the wall
    np.testing.assert_allclose(fb, from_pairs, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(fw, on_walls, rtol=0, atol=1e-10 * scale)
    # all contact forces together: zero (Newton's third law, summed)
    assert np.abs(fb.sum(0) + fw.sum(0)).max() <= 1e-10 * scale


# ---------------------------------------------------------------- Coulomb threshold

def incline_history(tmp_path, recorder, block, ratio, theta):
    run_deck("incline_block", tmp_path, block=block, ratio=ratio, theta=theta)
    assert len(recorder) == 200
    assert all(r["stats"].converged for r in recorder)
    t = np.array([r["stats"].time for r in recorder])
    x = np.array([r["summary"].centroid[0, 0] for r in recorder])
    v = np.array([r["summary"].velocity[0, 0] for r in recorder])
    beta = math.atan(ratio * MU)
    return t, x, v, beta


# soft block: theta = 1, as in the engine test. With theta = 0.5 the
# elastic vibration started by switching gravity on at t = 0 makes the
# normal force oscillate: measured on this deck, at tan(beta) = 0.999 mu
# the block creeps at 0.032 m/s^2 instead of sticking, and at 1.01 mu it
# slides at 0.098 m/s^2 instead of 0.0438. theta = 1 damps that mode in a
# few steps (energy ratio 1/(1 + (w h)^2) per step, w h ~ 3 here).
# Near the threshold the rigid block is checked at 0.999 mu, the soft one
# at 0.95 mu: the soft block starts with no normal force and slips while its contact
# loads up (v = 2e-3 m/s after step 1); at 0.999 mu it then decelerates at
# g (mu cos - sin) = 0.0043 m/s^2 (measured 0.0044) and is still sliding
# at 0.2 s (physical: it stops at ~0.55 s).
STICK_CASES = [("steel", 0.5, 0.5), ("steel", 0.999, 0.5),
               ("rubber", 0.5, 1.0), ("rubber", 0.95, 1.0)]


@pytest.mark.parametrize("block, ratio, theta", STICK_CASES)
def test_block_sticks_below_the_coulomb_threshold(tmp_path, recorder, block, ratio, theta):
    t, x, v, beta = incline_history(tmp_path, recorder, block, ratio, theta)
    q = 3 * len(t) // 4
    # no drift over the last quarter, at rest (measured: drift <= 1.4e-17 m,
    # |v| <= 5.6e-14 m/s, the NLGS tol 1e-8 on velocities ~ g h = 1e-2 m/s);
    # 1e-9 as the engine test
    assert abs(x[-1] - x[q]) < 1e-9
    assert abs(v[-1]) < 1e-9
    # total displacement: rigid exactly 0 (round-off); soft: elastic shear
    # of the block (tau / G * H / 2 = 5.5e-6 m at 0.95 mu) plus the slip
    # while its contact loads up (measured 1.4e-5 m at 0.95 mu, 1.9e-6 m at
    # 0.5 mu); sliding at the threshold would move it 1e-3 m in 0.2 s
    bound = 1e-9 if block == "steel" else 1e-4
    assert abs(x[-1] - x[0]) < bound
    cf = recorder[-1]["contacts"]
    act = cf.status > 0
    assert act.sum() >= 2                      # the block rests on its side
    assert np.all(cf.status[act] == 1)         # every loaded node sticks
    assert np.all(np.abs(cf.f_t) <= MU * cf.f_n * (1 + 1e-12) + 1e-300)
    # the friction force holds the block: sum f_t / sum f_n = tan(beta)
    assert cf.f_t.sum() / cf.f_n.sum() == pytest.approx(math.tan(beta), rel=1e-6)


@pytest.mark.parametrize("block, theta", [("steel", 0.5), ("rubber", 1.0)])
def test_block_slides_above_the_coulomb_threshold(tmp_path, recorder, block, theta):
    t, x, v, beta = incline_history(tmp_path, recorder, block, 1.01, theta)
    a_ref = G0 * (math.sin(beta) - MU * math.cos(beta))       # 0.043784 m/s^2
    half = len(t) // 2
    a = np.polyfit(t[half:], v[half:], 1)[0]
    # 1 %: the brief's bound; measured rel. error < 1e-10 for both blocks
    # (the soft one after its first-steps transient, hence the fit over
    # the second half)
    assert a == pytest.approx(a_ref, rel=0.01)
    if block == "steel":
        # the rigid block slides from the first step: v = a t exactly
        assert v[-1] == pytest.approx(a_ref * t[-1], rel=1e-6)
    cf = recorder[-1]["contacts"]
    act = cf.status > 0
    assert np.all(cf.status[act] == 2)                 # every loaded node slips
    np.testing.assert_allclose(np.abs(cf.f_t[act]), MU * cf.f_n[act], rtol=1e-12)
    assert np.all(cf.force[act, 0] < 0)                # friction opposes sliding (+x)
    # no interpenetration at any step (end-of-step gap estimate)
    assert min(r["contacts"].gap_end.min() for r in recorder) > -1e-9


# ---------------------------------------------------------------- stack

def test_stack_of_three_soft_disks_carries_its_weight(tmp_path, recorder):
    eng = run_deck("soft_disk_stack", tmp_path)
    assert len(recorder) == 12
    assert all(r["stats"].converged and not r["stats"].cap_hit for r in recorder)
    g = 1e-3
    m = body_masses(eng)
    weight = m.sum() * g
    # floor force = total weight: 1e-4, the engine test's bound for NLGS
    # tol 1e-6 after 12 quasi-static steps (measured 1.7e-5 relative)
    assert eng.wall_normal_forces()[0] == pytest.approx(weight, rel=1e-4)
    # each disk: its contact forces balance its weight (vertical)
    fb = eng.body_contact_forces()
    np.testing.assert_allclose(fb[:, 1], m * g, rtol=1e-4)
    # disk 1 - disk 2 carries the top disk's weight, disk 0 - disk 1 two disks
    pf = eng.pair_forces()
    k12 = np.flatnonzero((pf.first == 1) & (pf.second == 2))[0]
    k01 = np.flatnonzero((pf.first == 0) & (pf.second == 1))[0]
    assert pf.force[k12, 1] == pytest.approx(-m[2] * g, rel=1e-4)
    assert pf.force[k01, 1] == pytest.approx(-(m[1] + m[2]) * g, rel=1e-4)
    assert_action_reaction(recorder[-1], weight)
    # no interpenetration: end-of-step gaps >= -1e-6 d (measured -3.3e-7 d:
    # the NLGS tolerance 1e-6 on velocities times theta h = 10 s)
    for r in recorder:
        assert r["contacts"].gap_end.min() > -1e-6


# ---------------------------------------------------------------- action-reaction

def test_action_reaction_and_momentum_in_a_frictional_collision(tmp_path, recorder):
    eng = run_deck("two_disk_collision", tmp_path)
    m = body_masses(eng)
    p0 = m @ np.array([[1.0, 0.0], [-1.0, 0.0]])        # initial momentum = 0
    hit = 0
    for r in recorder:
        assert r["stats"].converged
        if r["stats"].n_active:
            hit += 1
            fb = r["body_forces"]
            scale = np.abs(fb).max()
            # the two bodies' forces cancel, and equal the pair force
            assert np.abs(fb.sum(0)).max() <= 1e-10 * scale
            assert_action_reaction(r, scale)
            # no interpenetration (NLGS tol 1e-8: measured -6.3e-11 m)
            assert r["contacts"].gap_end.min() > -1e-9
    assert hit >= 5                          # the disks were in contact for several steps
    assert np.any([r["stats"].n_slip > 0 or r["stats"].n_stick > 0 for r in recorder])
    # momentum of the pair: conserved to round-off (1e-10 of m v0)
    p1 = m @ eng.particle_summary().velocity
    assert np.abs(p1 - p0).max() < 1e-10 * m.sum()


# ---------------------------------------------------------------- mu = 0

def test_frictionless_contacts_have_exactly_zero_tangential_force(tmp_path, recorder):
    eng = run_deck("three_disks_box", tmp_path, mu=0)
    assert len(recorder) == 30
    for r in recorder:
        st, cf = r["stats"], r["contacts"]
        assert st.converged
        assert st.tangential_updates == 0
        assert np.all(cf.f_t == 0.0)                # exactly, not to a tolerance
        assert np.all(r["pairs"].f_t == 0.0)
        # end-of-step gaps >= -1e-6 d (NLGS tol 1e-5; measured -4.7e-7 m)
        assert cf.gap_end.min() > -1e-6
        # no particle body force is lost: action-reaction with the walls
        assert_action_reaction(r, max(np.abs(r["body_forces"]).max(), 1.0))
    assert recorder[-1]["stats"].n_active > 0           # the disks did touch
    assert eng.store.nbody == 3


def test_same_scene_with_friction_uses_tangential_forces(tmp_path, recorder):
    # the contrast that makes the mu = 0 test meaningful: with mu = 0.3 the
    # same deck does update tangential impulses (measured: from step 13 on)
    run_deck("three_disks_box", tmp_path, mu=0.3)
    assert sum(r["stats"].tangential_updates for r in recorder) > 0
    assert any(np.any(r["contacts"].f_t != 0.0) for r in recorder)
    cf = recorder[-1]["contacts"]
    assert np.all(np.abs(cf.f_t) <= 0.3 * cf.f_n * (1 + 1e-12) + 1e-300)


# ---------------------------------------------------------------- extremes

#: what a run prints on stderr besides its error: the one-time compile
#: notice and, off a terminal, a progress line every few percent
PROGRESS_PREFIXES = ("deckrun: compiling numba kernels", "progress ", "prepare jam: step")


def error_lines(err):
    """The non-blank stderr lines of a run that are not progress reports."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(PROGRESS_PREFIXES)]


def test_time_step_100x_too_large_stops_cleanly(tmp_path):
    rc, out, err = run_cli("large_timestep", tmp_path)
    assert rc == 3, (rc, err)
    lines = error_lines(err)
    assert len(lines) == 1, err                     # one line ...
    assert "Traceback" not in err + out             # ... and no traceback
    line = lines[0]
    # where: the `run` line of the included scene deck
    scene = (HERE / "three_disks_box.deck").read_text().splitlines()
    run_line = next(i for i, ln in enumerate(scene, 1) if ln.startswith("run"))
    assert f"three_disks_box.deck:{run_line}:" in line, line
    # names the failure and what to do: at 100 h0 (theta 0.5, 1 s steps) the
    # falling disks are carried 0.13 d into the floor at the detection
    # configuration (before the load-stiffness correction of
    # solver/rotation_stabilisation.py the step failed earlier, on K_eff)
    assert "error:" in line and "reduce h" in line
    assert "overlap" in line or "not positive definite" in line
    assert "last good state written to" in line
    good = sorted(tmp_path.glob("last_good_*.vtu"))
    assert good, list(tmp_path.iterdir())
    assert good[0].stat().st_size > 0
    assert (tmp_path / "last_good.pvd").exists()


def test_deep_initial_overlap_names_the_pair(tmp_path):
    rc, out, err = run_cli("deep_overlap", tmp_path)
    assert rc == 3, (rc, err)
    lines = error_lines(err)
    assert len(lines) == 1, err
    assert "Traceback" not in err + out
    assert ("body 0 and body 1 overlap" in lines[0]) or ("body 1 and body 0 overlap" in lines[0])
    assert "deep_overlap.deck:" in lines[0] and "error:" in lines[0]
    assert "at step 1" in lines[0]
    assert sorted(tmp_path.glob("last_good_*.vtu"))


# ---------------------------------------------------------------- quasi-static to P/E = 1

def finite_vtk_arrays(path):
    """The points and every point / cell array of a .vtu / .vtp dump are
    finite; returns the number of arrays checked."""
    from deckrun.io.vtk_output import read_dump

    points, _, point_data, cell_data = read_dump(path)
    arrays = {"points": points, **point_data, **cell_data}
    checked = 0
    for name, a in arrays.items():
        assert np.all(np.isfinite(a)), (path.name, name)
        checked += 1
    return checked


def test_quasistatic_compaction_to_pe_1_converges_without_nan(tmp_path):
    # issue 9 item 7: P/E up to 1 in a packing, quasi-statically. Measured:
    # 141 steps, phi 0.775 -> 0.997, P/E 1.02 (before the contact law got
    # the step's theta, session 17: 765 steps, the 1e-3 increments cut ~6x).
    # Until the NLGS also checked the end-of-step penetration
    # (penetration_tol, session 18) it stopped on its relative impulse
    # change with loaded contacts 1-3e-5 m (2 % of d) inside, and the
    # current-area phi passed 1.0 (1.008 at P/E 0.56); now the deepest is
    # <= 1e-3 d and phi stays within 0.0025 of a run with tol 1e-6
    # (0.9637 / 0.9615 at P/E 0.3), below 1 on every row.
    import csv

    engine = run_deck("four_disks_to_pe1", tmp_path)
    text = (tmp_path / "thermo.csv").read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    rows = list(csv.DictReader(text.splitlines()))
    last = rows[-1]
    assert float(last["PE"]) >= 1.0
    assert 0.98 < float(last["phi"]) < 1.0        # the voids filled, the disks barely compressed
    # no row overlaps (phi counts overlapped area twice): the penetration test
    # held -- every solve within penetration_tol (1e-3 d), or a capped solve
    # whose norm was met kept within the quasi-static integrator's grace
    # (penetration_grace x penetration_tol, the next step pushes it out;
    # measured: one row at 2.7e-3 d)
    from deckrun.solver.integrators.quasistatic import QuasiStaticSettings
    grace = QuasiStaticSettings().penetration_grace
    pen = [float(r["penetration"]) for r in rows if r["penetration"] != ""]
    assert max(float(r["phi"]) for r in rows) < 1.0
    assert max(pen) <= grace * 1e-3 * (1 + 1e-9)
    assert sum(p > 1e-3 * (1 + 1e-9) for p in pen) <= 0.05 * len(pen)
    for row in rows:
        for key, value in row.items():
            if key in ("Z", "gamma", "penetration") and row["step"] == "0":
                # before the first step no contact carries a force: the
                # force-network statistics (Z over non-rattlers, Gamma) are
                # undefined, and no solve has left a penetration: written
                # as empty cells by design
                assert value == "", (key, value)
                continue
            assert math.isfinite(float(value)), (row["step"], key, value)
    # static equilibrium: the wall pressure and the granular stress agree
    # on the typical row (measured every 10 steps: median 0.4 %); rows
    # inside a rearrangement of the lattice (it buckles near P/E 0.25 with
    # mu 0.4) are out of balance by up to 10 % (29 of 77 rows above 1 %)
    # until the over-damped steps relax them
    ratio = np.array([float(r["P_stress"]) / float(r["P"]) for r in rows if float(r["P"]) > 0])
    assert np.median(np.abs(ratio - 1.0)) < 0.01
    # every dump written (every 100 steps) is finite
    dumps = sorted((tmp_path / "out").glob("*.vt[up]"))
    assert len(dumps) >= 8
    for path in dumps:
        # every array of every dump is finite; at step 0 no particle has
        # moved, its rearrangement angle (of the velocity against the
        # direction to the centre) is undefined and the array left out
        assert finite_vtk_arrays(path) >= 3
        if path.suffix == ".vtu":
            from deckrun.io.vtk_output import read_dump
            has_theta = "rearrangement" in read_dump(path)[3]
            assert has_theta == (not path.stem.endswith("_000000")), path.name
    for body in range(4):
        assert np.all(np.isfinite(engine.soft_positions(body)))
