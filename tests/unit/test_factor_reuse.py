"""Kept K_eff factorisations across quasi-static steps (deckrun.solver.factor_reuse).

A body keeps the factorisation of an earlier step while its K_eff changed
by at most ``tangent_reuse``; which bodies must be factorised again is
decided body by body. A restart stores what the kept factorisations were
built from, and the resumed run rebuilds them bit for bit -- so it takes
the path of the run it continues (the whole-state check is
tests/decks/test_study_outputs.py's bit-for-bit restart, run quasi-statically).
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from deckrun.geometry import random_packing, write_packing_csv
from deckrun.interpreter import Interpreter
from deckrun.io.restart import read_restart
from deckrun.simulation import Simulation
from deckrun.solver.factor_reuse import FactorRecord, keff_diagonal, stale
from deckrun.solver.integrators.quasistatic import QuasiStaticSettings
from deckrun.solver.step_policies import FactorReuse
from deckrun.solver.moreau_jean import prepare_groups
from deckrun.solver.records import StepStats


def test_stale_members_are_those_changed_beyond_tol_rescaled_or_backed_off():
    rng = np.random.default_rng(1)
    B, n = 7, 3
    K = rng.standard_normal((B, 2 * n, 2 * n))
    K = K @ K.transpose(0, 2, 1)
    mass = np.full((B, n), 2.0)
    record = FactorRecord.empty(B, n)
    record.diag[...] = keff_diagonal(K, mass, 0.5)
    np.testing.assert_array_equal(record.diag, np.repeat(mass, 2, 1)
                                  + 0.5 * np.einsum("bii->bi", K))
    record.rot[...] = 3.0
    # body 1: its K_eff 0.5 % stiffer, body 2: 2 %, body 3: unchanged but
    # its inertia raised since (the kept factor holds another K_eff), body
    # 4: off-diagonal terms changed only, body 5: 30 % stiffer along its
    # rotation (the correction switched on), body 6: backed off
    K_new = K.copy()
    K_new[4] += 0.3 * (1 - np.eye(2 * n))
    diag = keff_diagonal(K_new, mass, 0.5)
    diag[1] *= 1.005
    diag[2] *= 1.02
    rot = record.rot.copy()
    rot[5] *= 1.3
    rot[1] *= 1.2             # within rotation_tol: a slower rotation only
    scale = np.ones(B)
    scale[3] = 10.0
    record.backoff[6] = 1
    assert stale(record, diag, rot, scale, reuse(1e-2)).tolist() == [2, 3, 5, 6]
    assert stale(record, diag, rot, scale, reuse(1e-3)).tolist() == [1, 2, 3, 5, 6]
    record.tick()
    assert stale(record, record.diag, record.rot, np.ones(B), reuse(0.0)).tolist() == []


def reuse(tol):
    """The quasi-static style's default policy at diagonal tolerance ``tol``."""
    qs = QuasiStaticSettings()
    return FactorReuse(tol, qs.rotation_tol, qs.keep_backoff)


KEEP_BACKOFF = QuasiStaticSettings().keep_backoff


def test_a_body_the_kept_factorisation_missed_is_factorised_afresh_for_a_while():
    record = FactorRecord.empty(4, 3)
    record.diag[...] = 1.0
    record.rot[...] = 1.0
    record.note_missed(np.array([1, 3]), KEEP_BACKOFF)
    counts = []
    for _ in range(KEEP_BACKOFF + 1):
        counts.append(stale(record, record.diag, record.rot, np.ones(4), reuse(1e-2)).tolist())
        record.tick()
    assert counts == [[1, 3]] * KEEP_BACKOFF + [[]]


HEADER = """units      si
seed       5
material   rubber neohookean E 1e6 nu 0.495 density 1000
particles  read {packing} material rubber
friction   particle-particle 0.2 particle-wall 0.0
walls      box
prepare    jam stress 100
compress   isotropic inertial 1e-4
solver     nlgs tangent_reuse {reuse}
thermo     10 step phi P PE Z
"""


@pytest.fixture(scope="module")
def compacted(tmp_path_factory):
    """Ten soft disks compressed quasi-statically for 25 steps, and the
    restart written after them."""
    folder = tmp_path_factory.mktemp("kept")
    pk = random_packing(10, shape="disk", n_sides=0, mean_diameter=1e-3,
                        rng=np.random.default_rng(3))
    write_packing_csv(folder / "sample.csv", pk)
    deck = folder / "in.deck"
    deck.write_text(HEADER.format(packing=folder / "sample.csv", reuse=1e-2)
                    + "run 25\nwrite_restart state.bin\n")
    interp = Interpreter(output_dir=folder, stdout=io.StringIO())
    interp.run_file(str(deck))
    interp.close()
    return interp.sim.scene.engine, folder / "state.bin"


def test_the_quasistatic_steps_keep_factorisations(compacted):
    engine, _ = compacted
    assert engine.integrator.name == "quasistatic"
    stats = engine.last_stats
    # the last step kept most of its bodies' factorisations: every body is
    # soft and loaded by now, and its K_eff changes by ~1e-3 a step
    assert stats.bodies_kept > 0


def test_a_restart_rebuilds_the_kept_factorisations_bit_for_bit(compacted):
    engine, path = compacted
    (gw,) = [gw for gw in engine.group_work.values() if gw.kept is not None]
    sim = Simulation(output_dir=path.parent, stdout=io.StringIO())
    read_restart(sim, path)
    resumed = sim.scene.engine
    assert resumed._factor_pending                      # rebuilt at the next step
    (rebuilt,) = prepare_groups(resumed, StepStats(step=resumed.step_count + 1, h=0.0))
    assert not resumed._factor_pending
    np.testing.assert_array_equal(np.tril(rebuilt.A), np.tril(gw.A))
    np.testing.assert_array_equal(rebuilt.G, gw.G)
    for name in FactorRecord.STATE_FIELDS:
        np.testing.assert_array_equal(getattr(rebuilt.kept, name), getattr(gw.kept, name))


def test_unchanged_settings_keep_the_factorisations(compacted):
    engine, path = compacted
    sim = Simulation(output_dir=path.parent, stdout=io.StringIO())
    read_restart(sim, path)
    resumed = sim.scene.engine
    # a resumed run configures the engine again with the same settings
    resumed.configure(tol=resumed.settings.tol)
    assert resumed._factor_pending
    # a setting changed: the run it continues drops them too
    resumed.configure(tol=resumed.settings.tol / 2)
    assert not resumed._factor_pending and not resumed.group_work
