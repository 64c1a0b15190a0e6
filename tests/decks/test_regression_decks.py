"""Deck regression: the small compaction scenes of tests/decks/regression/.

Each deck (pentagons and disks, mu = 0 and 0.8, N = 16) starts from its
stored rigid jammed state (``*_jammed.restart``, made by ``jam.inc``) and is
compressed soft to P/E = 0.01. The physics at the P/E marks (phi, Z,
Gamma, R, the strains, P_stress/P: ``regression_runs.COMPARED``) is
compared with reference.json within tolerances set from the measured
spread of the same decks under settings that leave the physics as it is
(``regression/spread.json``, ``python tests/decks/regression_runs.py
--spread``), and physics that must hold whatever the reference says is
checked on the same runs. Regenerate the references with
``python tests/decks/regression_runs.py`` only for an intended change.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from regression_runs import COMPARED, DECKS, HERE, run_deck, summary

#: whole deck scenes (seconds to tens of seconds each): `pytest -m "not slow"` skips them
pytestmark = pytest.mark.slow



@functools.cache
def stored(name):
    """reference.json or spread.json of tests/decks/regression/."""
    return json.loads((HERE / name).read_text())


#: tolerance = MULTIPLE x the largest spread measured for that deck and
#: column over the marks (spread.json "spread": each deck under `anderson 0`,
#: `anderson 3`, `check_every 7` and the Anderson mixing summed in 8 chunks,
#: against its plain run; the figures are in regression/README.md), plus a
#: rounding floor of ROUNDING x |reference|: a column whose spread measured
#: 0 (Z of three decks: no contact changed) must match to rounding. Per
#: deck: the frictional pentagons are 10-1000x more sensitive than the
#: others (phi 1.3e-3 against <= 1.3e-6), and one tolerance for all would
#: hide a change of physics in the others (regression/README.md).
MULTIPLE = 3.0
ROUNDING = 1e-9


def tolerance(name, column, reference):
    """Absolute tolerance of a compared column of deck ``name``."""
    return MULTIPLE * stored("spread.json")["spread"][name][column] + ROUNDING * abs(reference)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name in DECKS:
        folder = tmp_path_factory.mktemp(name)
        out[name] = run_deck(name, folder)
    return out


@pytest.mark.parametrize("name", DECKS)
def test_jammed_state_is_the_stored_one(runs, name):
    # read from the restart file, not recomputed: exact
    _, _, info = runs[name]
    for key, value in stored("reference.json")[name]["jam"].items():
        assert info[key] == pytest.approx(value, rel=1e-12), key


@pytest.mark.parametrize("name", DECKS)
def test_physics_at_the_marks_matches_reference(runs, name):
    _, rows, info = runs[name]
    got = summary(rows, info)["marks"]
    ref = stored("reference.json")[name]["marks"]
    assert set(got) == set(ref)
    for mark in ref:
        for key in COMPARED:
            tol = tolerance(name, key, ref[mark][key])
            assert abs(got[mark][key] - ref[mark][key]) <= tol, (
                mark, key, got[mark][key], ref[mark][key], tol)


@pytest.mark.parametrize("name", DECKS)
def test_wall_and_stress_pressures_agree_when_jammed(runs, name):
    # The first row is the rigid jammed state: static, so the wall pressure and
    # tr(sigma)/2 of the granular stress tensor must agree (2 %: the NLGS
    # tolerance 1e-4 and the residual kinetic energy are far below that).
    _, rows, _ = runs[name]
    first = rows[0]
    assert first["P"] == pytest.approx(100.0, rel=0.01)     # the preparation stress S
    assert abs(first["P"] - first["P_stress"]) <= 0.02 * first["P"]


@pytest.mark.parametrize("name", DECKS)
def test_packing_fraction_grows_under_compression(runs, name):
    _, rows, _ = runs[name]
    phi = np.array([r["phi"] for r in rows])
    phi0 = np.array([r["phi_initial"] for r in rows])
    assert np.all(np.diff(phi) > 0)
    assert np.all(np.diff(phi0) > 0)
    assert rows[-1]["PE"] >= 0.01


@pytest.mark.parametrize("name", DECKS)
def test_undeformed_circularity(runs, name):
    _, rows, info = runs[name]
    if info["shape"] == "polygon":
        expected = math.pi / (5 * math.tan(math.pi / 5))          # 0.864806
    else:
        interp = runs[name][0]
        n = interp.sim.scene.engine.store.groups[0].nb           # boundary edges of the mesh
        expected = math.pi / (n * math.tan(math.pi / n))
    assert rows[0]["R"] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("name", DECKS)
def test_coordination_at_jamming(runs, name):
    # Z counts every particle, rattlers included, so a frictional jammed
    # packing can sit below the isostatic 3: the mu = 0.8 pentagons jammed
    # at Z = 2.75 (the stored state), 2.92 and 3.08 in three samples of the
    # same deck (regression/README.md). Frictionless packings jam near 4.
    _, _, info = runs[name]
    assert 2.5 <= info["Z_jam"] <= 4.5


@pytest.mark.parametrize("name", DECKS)
def test_area_change_bounded_by_bulk_estimate(runs, name):
    # No particle may lose more area than the closed-form equibiaxial
    # estimate [mu (J-1) + lambda ln J] / J = -P allows at the highest
    # particle stress P = max_i P_i of the assembly. Against its *own* P_i
    # a loaded pentagon loses 0.99-1.07 x the estimate, a loaded disk up to
    # 1.18 x (measured): these scenes compress at I = 1e-2, a hundred times
    # the paper's quasi-static rate, so each particle's contact moment M/V
    # lags its internal stress by the inertia of its vibration. Lightly loaded
    # particles of the frictionless scenes reach 1.8 x their own tiny
    # estimate while their contact load fluctuates, which is why the bound
    # uses the assembly's largest particle stress, and 1.25 x it.
    from deckrun.analysis import particle_pressures
    from deckrun.driver import observe

    interp = runs[name][0]
    scene = interp.sim.scene
    snap = observe.snapshot(scene.engine, scene.ref)
    E, nu = 1.0e6, 0.495
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))

    def area_loss(p):
        J = brentq(lambda J: (mu * (J - 1) + lam * math.log(J)) / J + p, 0.3, 1.0 + 1e-12)
        return 1.0 - J

    pressure = particle_pressures(snap)
    loss = 1.0 - snap.area / snap.area_initial
    bound = area_loss(float(pressure.max()))
    assert np.all(loss <= 1.25 * bound), (loss, bound)
    # every clearly loaded particle is compressed. Rattlers carry no load
    # and ring; so do lightly loaded particles at this rate: measured, a disk
    # at 8 % of the largest particle stress showed an area *gain* of 1.3e-5
    # where its static loss is 5e-5. From 20 % of the largest stress on the
    # static loss (>= 1.2e-4 here) is well above that ringing.
    loaded = pressure > 0.2 * pressure.max()
    assert np.all(loss[loaded] > 0), [(p, l) for p, l in zip(pressure, loss) if p > 0 and l <= 0]
