"""Compute styles and thermo keywords by name."""

import numpy as np
import pytest

from deckrun.analysis import (COMPUTE_STYLES, THERMO_KEYWORDS, AnalysisContext, compute_kind,
                              compute_table, thermo_values)
from deckrun.testing import snapshots
from deckrun.errors import DeckError

PAPER_STYLES = ("phi pressure stress coordination connectivity force_pdf gamma "
                "particle_stress circularity rearrangement local_strain bulk_modulus").split()
PAPER_KEYWORDS = ("step time dt phi phi_initial P P_stress PE Z Z_pp gamma R theta eps "
                  "eps_l nlgs_sweeps nlgs_error").split()


def test_every_name_of_the_brief_is_registered():
    assert set(PAPER_STYLES) <= set(COMPUTE_STYLES)
    assert set(PAPER_KEYWORDS) <= set(THERMO_KEYWORDS)


def test_thermo_values_of_the_lattice():
    snap = snapshots.square_lattice(4, 4, diameter=0.5, force=2.0, strain_rate=0.1,
                                   E=10.0).replace(step=120, time=0.25)
    stats = {"dt": 1e-4, "nlgs_sweeps": 37, "nlgs_error": 3e-5}
    v = thermo_values(snap, PAPER_KEYWORDS, stats)
    assert list(v) == PAPER_KEYWORDS
    assert v["step"] == 120 and v["time"] == 0.25
    assert (v["dt"], v["nlgs_sweeps"], v["nlgs_error"]) == (1e-4, 37, 3e-5)
    assert isinstance(v["nlgs_sweeps"], int)
    assert v["phi"] == pytest.approx(np.pi / 4) and v["phi_initial"] == pytest.approx(np.pi / 4)
    assert v["P"] == pytest.approx(4.0) and v["P_stress"] == pytest.approx(4.0)
    assert v["PE"] == pytest.approx(0.4)
    assert (v["Z"], v["Z_pp"], v["gamma"], v["R"]) == (4.0, 3.0, 1.0, 1.0)
    assert v["theta"] == pytest.approx(0.0, abs=1e-12)
    assert v["eps"] == pytest.approx(0.0) and v["eps_l"] == pytest.approx(0.0)


def test_missing_solver_stats_are_nan():
    v = thermo_values(snapshots.square_lattice(), ["dt", "nlgs_sweeps"])
    assert np.isnan(v["dt"]) and np.isnan(v["nlgs_sweeps"])


def test_unknown_names_suggest_the_closest():
    with pytest.raises(DeckError) as err:
        thermo_values(snapshots.square_lattice(), ["step", "gama"])
    assert "gamma" in err.value.hint
    with pytest.raises(DeckError) as err:
        compute_table("coordinaton", snapshots.square_lattice())
    assert "coordination" in err.value.hint
    with pytest.raises(DeckError) as err:
        compute_table("force_pdf", snapshots.square_lattice(), bin=3)
    assert "bins" in err.value.hint
    with pytest.raises(DeckError, match="compute force_pdf: pdf scale"):
        compute_table("force_pdf", snapshots.square_lattice(), scale="lg")


@pytest.mark.parametrize("style", PAPER_STYLES)
def test_every_style_returns_a_table_of_plain_numbers(style):
    snap = snapshots.square_lattice(3, 3, strain_rate=0.2, E=2.0)
    opts = {}
    if style == "bulk_modulus":
        phi = np.linspace(0.8, 0.9, 10)
        opts = {"history": {"phi": phi, "P": np.log(phi)}}
    header, rows = compute_table(style, snap, **opts)
    assert rows and all(len(r) == len(header) for r in rows)
    assert all(isinstance(x, (int, float)) for r in rows for x in r)
    kind = compute_kind(style)
    assert kind in ("scalar", "table")
    if kind == "scalar":
        assert len(rows) == 1


def test_kinds_follow_the_output_option():
    assert compute_kind("particle_stress") == "table"
    assert compute_kind("particle_stress", output="summary") == "scalar"
    assert compute_kind("rearrangement", output="summary") == "scalar"
    assert compute_kind("coordination") == "scalar"
    assert compute_kind("force_pdf") == "table"


def test_tables_agree_with_the_known_lattice_answers():
    ctx = AnalysisContext(snapshots.square_lattice(4, 4, force=1.5))
    header, rows = compute_table("connectivity", ctx)
    assert header == ("c", "count", "P_c", "count_interior", "P_c_interior")
    table = {row[0]: dict(zip(header, row)) for row in rows}
    assert table[4]["P_c"] == 1.0 and table[4]["count"] == 16
    # the 2 x 2 disks in the middle touch no wall, and have 4 contacts each
    assert table[4]["count_interior"] == 4 and table[4]["P_c_interior"] == 1.0
    header, rows = compute_table("particle_stress", ctx, output="summary")
    assert rows[0][1] == pytest.approx(0.0, abs=1e-12)
    header, rows = compute_table("stress", ctx)
    assert dict(zip(header, rows[0]))["P_stress"] == pytest.approx(1.5)
    header, rows = compute_table("bulk_modulus", ctx,
                                 history={"phi": [0.8, 0.85, 0.9], "P": np.log([0.8, 0.85, 0.9])})
    assert [r[2] for r in rows] == pytest.approx([1.0, 1.0, 1.0])
    with pytest.raises(DeckError):
        compute_table("bulk_modulus", ctx)


def test_deck_thermo_keywords_are_the_analysis_keywords():
    # the deck layer documents the thermo keywords (units, descriptions) and the
    # analysis registry computes them: the two lists must name the same set
    from deckrun.analysis.registry import THERMO_KEYWORDS as COMPUTED
    from deckrun.simulation import THERMO_KEYWORDS as DOCUMENTED

    assert set(DOCUMENTED) == set(COMPUTED)
