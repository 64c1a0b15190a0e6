"""The semismooth Newton and the body-pair block contact solves on the
regression scenes.

``solver ... contact_solve newton`` solves every soft step's contact
problem exactly (to round-off) instead of to NLGS's tol 1e-4; on the N = 16
regression scenes the physics at the P/E marks must stay within the
tolerances the regression tests allow NLGS itself (3x the spread of NLGS
variants, ``regression/spread.json``). Measured on the four decks: disks
and frictionless pentagons within 2e-4 of the reference in every compared
column, Z identical; the frictional pentagons (10-1000x more sensitive to
any change of the solves) within half their tolerance (Z +0.125, Gamma
-0.022 at P/E 0.01). ``contact_solve blocks`` (exact per pair of bodies,
frictionless problems only) is held to the same tolerances on the
frictionless pentagons.
"""

from __future__ import annotations

import pytest

from regression_runs import COMPARED, SOLVER_LINE, run_deck, summary
from test_regression_decks import stored, tolerance

pytestmark = pytest.mark.slow


def assert_reference_physics(name, tmp_path, solver_words):
    """Deck ``name`` with ``solver_words`` added to its solver line: every
    compared column at every P/E mark within the regression tolerance."""
    _, rows, info = run_deck(name, tmp_path, [(SOLVER_LINE, f"{SOLVER_LINE} {solver_words}")])
    got = summary(rows, info)["marks"]
    ref = stored("reference.json")[name]["marks"]
    for mark in ref:
        for key in COMPARED:
            tol = tolerance(name, key, ref[mark][key])
            assert abs(got[mark][key] - ref[mark][key]) <= tol, (
                mark, key, got[mark][key], ref[mark][key], tol)


@pytest.mark.parametrize("name", ["pentagons_mu0", "disks_mu08"])
def test_newton_contact_solve_gives_the_reference_physics(tmp_path, name):
    assert_reference_physics(name, tmp_path, "contact_solve newton")


def test_block_contact_solve_gives_the_reference_physics(tmp_path):
    """``contact_solve blocks`` (frictionless problems by body-pair blocks)
    on the frictionless pentagons: within the regression tolerances."""
    assert_reference_physics("pentagons_mu0", tmp_path, "contact_solve blocks sweep_cap_min 3000")
