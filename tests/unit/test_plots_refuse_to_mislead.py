"""Plots that refuse to mislead (issue 11, item 5), on synthetic run folders:
a compaction fit that ends at its phi_max bound warns and is drawn as
failed (no model curve, a red note), and a run folder without a jamming
reference skips the figures measured from the jammed state, saying which."""

import json

import numpy as np
import pytest

from deckrun.analysis import compaction
from deckrun.io.csv_output import ThermoCSV
from deckrun.plots import RunData, build_figure
from deckrun.plots.__main__ import main
from deckrun.plots.gallery import draw_every_figure
from deckrun.plots.registry import jamming_figures
from deckrun.plots.run_data import MissingJammingReference, PlotWarning

COLUMNS = ("step", "time", "phi", "PE", "Z", "gamma", "R", "eps")
PHI_JAM, Z_JAM = 0.84, 3.9


def write_run(folder, pe_of_phi, jammed=True, n_rows=30):
    """A pentagon run folder with P/E = pe_of_phi(phi); ``jammed``: run.json has
    phi_jam / Z_jam and eps is finite (False: as a run without 'prepare jam'
    writes them, phi_jam null and eps NaN)."""
    folder.mkdir(parents=True, exist_ok=True)
    phi = np.linspace(PHI_JAM, 0.90, n_rows)
    z = Z_JAM + 5.1 * np.sqrt(phi - PHI_JAM)
    eps = np.log(phi / PHI_JAM) if jammed else np.full(n_rows, np.nan)
    with ThermoCSV(folder / "thermo.csv", COLUMNS) as log:
        for k in range(n_rows):
            log.write([100 * k, 1e-3 * k, phi[k], pe_of_phi(phi[k]), z[k], 0.7, 0.86, eps[k]])
    (folder / "run.json").write_text(json.dumps(
        {"shape": "polygon", "n_sides": 5, "mu": 0.4, "E": 1e6,
         "phi_jam": PHI_JAM if jammed else None, "Z_jam": Z_JAM if jammed else None}))
    return folder


def below_the_limit(phi):
    """P/E a third of the small-deformation limit: no phi_max below the bound fits."""
    return compaction.pressure_small_deformation(phi, PHI_JAM, 5) / 3.0


def the_model(phi):
    return float(compaction.pressure_model(phi, PHI_JAM, 0.97, 5, Z_JAM, 5.1, 0.5))


def test_fit_reports_where_it_ended():
    phi = np.linspace(PHI_JAM, 0.90, 30)
    good = compaction.fit_phi_max(phi, [the_model(p) for p in phi], PHI_JAM, 5, Z_JAM)
    assert good.at_bound is None and not good.failed and good.phi_max == pytest.approx(0.97)
    upper = compaction.fit_phi_max(phi, below_the_limit(phi), PHI_JAM, 5, Z_JAM)
    assert upper.at_bound == "upper" and upper.failed and upper.phi_max == pytest.approx(1.5)
    steep = np.array([the_model(p) for p in phi])
    steep[-1] *= 50                                  # diverges at the last sample
    lower = compaction.fit_phi_max(phi, steep, PHI_JAM, 5, Z_JAM)
    assert lower.at_bound == "lower" and lower.phi_max == pytest.approx(0.90, abs=1e-9)


@pytest.mark.parametrize("name", ["phi_pe", "bulk_modulus"])
def test_a_fit_at_its_bound_is_drawn_as_failed(tmp_path, name):
    good = build_figure(name, [RunData(write_run(tmp_path / "good", the_model))])
    with pytest.warns(PlotWarning, match=r"fit failed: phi_max at bound 1\.5"):
        bad = build_figure(name, [RunData(write_run(tmp_path / "bad", below_the_limit))])
    # the model curve is gone; the data (and in phi_pe P_sd) stay
    assert len(bad.axes[0].lines) == len(good.axes[0].lines) - 1
    assert "fit failed" in bad.axes[0].lines[0].get_label()
    notes = [t.get_text() for ax in bad.axes for t in ax.texts]
    assert any("fit failed: $\\phi_{max}$ at bound 1.5" in t for t in notes)
    assert not any("fit failed" in t.get_text() for ax in good.axes for t in ax.texts)


def test_cli_prints_the_failed_fit_as_a_warning(tmp_path, capsys):
    run = write_run(tmp_path / "bad", below_the_limit)
    out = tmp_path / "fig2.png"
    assert main(["phi_pe", str(run), "-o", str(out), "--dpi", "40"]) == 0
    err = capsys.readouterr().err
    assert "warning: phi_pe" in err and "phi_max at bound 1.5" in err and out.exists()


def test_no_jamming_reference_is_no_guess(tmp_path):
    run = RunData(write_run(tmp_path / "loose", the_model, jammed=False))
    assert not run.has_jamming_reference
    with pytest.raises(MissingJammingReference, match="no jamming reference"):
        run.phi_jam
    with pytest.raises(MissingJammingReference, match="Z_0"):
        run.z_jam
    for name in jamming_figures():
        with pytest.raises(MissingJammingReference,
                           match=f"figure {name} needs a jamming reference.*prepare jam"):
            build_figure(name, [run])
    # given on the command line (or in run.json) it is used
    given = RunData(tmp_path / "loose", meta={"phi_jam": PHI_JAM, "Z_jam": Z_JAM})
    assert given.has_jamming_reference and given.phi_jam == PHI_JAM
    assert build_figure("coordination", [given]).axes


def test_cli_skips_the_figures_that_need_a_reference(tmp_path, capsys):
    run = str(write_run(tmp_path / "loose", the_model, jammed=False))
    assert set(jamming_figures()) == {"phi_pe", "bulk_modulus", "coordination", "local_strain"}
    out = tmp_path / "fig7.png"
    assert main(["coordination", run, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "skipped coordination, nothing written" in err and "--phi-jam" in err
    assert "figures that need one: phi_pe, bulk_modulus, coordination, local_strain" in err
    assert "Traceback" not in err and not out.exists()

    folder = tmp_path / "figs"
    assert main(["all", run, "-o", str(folder), "--dpi", "40"]) == 0
    captured = capsys.readouterr()
    for name in jamming_figures():
        assert f"skipped {name} (needs a jamming reference)" in captured.err
        assert not (folder / f"{name}.png").exists()
    for name in ("gamma", "circularity"):
        assert (folder / f"{name}.png").exists() and f"{name}.png" in captured.out
    assert "skipped snapshot (missing data)" in captured.err      # no dumps in this folder

    assert main(["--list"]) == 0
    listing = capsys.readouterr().out
    assert "coordination" in listing and "[needs a jamming reference: phi_0, Z_0]" in listing


def test_gallery_outcomes(tmp_path):
    runs = [RunData(write_run(tmp_path / "loose", the_model, jammed=False))]
    outcomes = {o.name: o for o in draw_every_figure(runs, names=["gamma", "phi_pe"])}
    assert outcomes["gamma"].drawn and outcomes["gamma"].png_bytes(30)[:4] == b"\x89PNG"
    assert not outcomes["phi_pe"].drawn and outcomes["phi_pe"].needs_jamming


def beyond_one(phi):
    """The model with phi_max = 1.05: a fit that finds it describes no packing."""
    return float(compaction.pressure_model(phi, PHI_JAM, 1.05, 5, Z_JAM, 5.1, 0.5))


def test_a_fit_above_phi_one_is_unphysical():
    phi = np.linspace(PHI_JAM, 0.90, 30)
    fit = compaction.fit_phi_max(phi, [beyond_one(p) for p in phi], PHI_JAM, 5, Z_JAM)
    # the least-squares optimum is found (inside the search), and it is 1.05
    assert fit.at_bound is None and fit.phi_max == pytest.approx(1.05, rel=1e-6)
    assert fit.unphysical and fit.failed


@pytest.mark.parametrize("name", ["phi_pe", "bulk_modulus"])
def test_an_unphysical_fit_is_drawn_as_failed_with_its_reason(tmp_path, name):
    good = build_figure(name, [RunData(write_run(tmp_path / "good", the_model))])
    with pytest.warns(PlotWarning, match=r"fit failed: phi_max = 1\.0500 > 1"):
        bad = build_figure(name, [RunData(write_run(tmp_path / "bad", beyond_one))])
    # its optimum is drawn, dotted, where the good fit's model is solid
    styles = [line.get_linestyle() for line in bad.axes[0].lines]
    assert len(styles) == len(good.axes[0].lines) and ":" in styles
    assert ":" not in [line.get_linestyle() for line in good.axes[0].lines]
    notes = [t.get_text() for ax in bad.axes for t in ax.texts]
    assert any("> 1" in t for t in notes)


def test_the_modulus_divergence_gives_phi_max_without_the_model():
    # model data up to 0.012 below phi_max: the straight line of phi^2 / K over
    # the top third of the range lands within 1e-3 of it (measured 3e-4 at
    # 0.97 and 1.05: the model's prefactor varies slowly over that range)
    for phi_max in (0.97, 1.05):
        phi = np.linspace(0.80, phi_max - 0.012, 60)
        pe = compaction.pressure_model(phi, 0.80, phi_max, 5, 3.9, 5.1, 0.5)
        assert compaction.phi_max_from_modulus(phi, pe) == pytest.approx(phi_max, abs=1e-3)
    flat = np.linspace(0.80, 0.90, 30)
    assert np.isnan(compaction.phi_max_from_modulus(flat, 0.01 * (flat - 0.80)))


def test_other_warnings_are_printed_once_inside_the_recording(capsys):
    # the CLI prints what it recorded while still recording: each warning once
    import warnings
    from deckrun.plots.__main__ import _print_warnings
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.warn("a layout warning", UserWarning)
        _print_warnings(caught)
    assert capsys.readouterr().err.count("UserWarning: a layout warning") == 1
