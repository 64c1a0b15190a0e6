"""The compaction model judged against the seed spread
(:mod:`deckrun.plots.model_spread`), on synthetic series with known answers."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from deckrun.analysis import compaction
from deckrun.io.csv_output import ThermoCSV
from deckrun.plots import RunData, build_figure
from deckrun.plots.model_spread import (K_CHECK_PE, PHI_CHECK_PE, CurveSamples, PooledSpread,
                                        SeedScatter, curve_samples, judge_fit, model_values)
from deckrun.plots.run_data import PlotWarning

PHI_JAM, PHI_MAX, Z_JAM, XI = 0.80, 0.99, 4.0, 5.0


def test_the_model_is_inverted_to_round_off():
    for level in (1e-4, 1e-3, 1e-2, 0.1, 0.3, 1.0):
        phi = compaction.model_phi_at_pressure(level, PHI_JAM, PHI_MAX, 5, Z_JAM, XI, 0.5)
        assert PHI_JAM < phi < PHI_MAX
        back = float(compaction.pressure_model(phi, PHI_JAM, PHI_MAX, 5, Z_JAM, XI, 0.5))
        assert back == pytest.approx(level, rel=1e-10)
    assert math.isnan(compaction.model_phi_at_pressure(0.0, PHI_JAM, PHI_MAX, 5))
    assert math.isnan(compaction.model_phi_at_pressure(0.1, PHI_JAM, PHI_JAM, 5))


def test_curve_samples_read_phi_and_the_modulus_where_the_run_reaches_each_pressure():
    # P/E = b ln(phi / phi_a): phi = phi_a exp(P/b) in closed form, and
    # K/E = phi dP/dphi = b exactly (the local fits are exact for it)
    b, phi_a = 2.0, 0.80
    phi = np.linspace(0.80, 0.95, 3000)
    samples = curve_samples(phi, b * np.log(phi / phi_a))
    for level in PHI_CHECK_PE:
        # linear interpolation between samples 5e-5 apart: error below 1e-8
        assert samples.values[("phi", level)] == pytest.approx(phi_a * math.exp(level / b),
                                                               abs=1e-8)
    for level in K_CHECK_PE:
        assert samples.values[("ln K/E", level)] == pytest.approx(math.log(b), abs=1e-9)


def test_the_spread_is_pooled_over_the_cases():
    # squares about each mean: 2 (1, 2, 3) and 2 (2, 4); 2 + 1 degrees of freedom
    pooled = PooledSpread.of([[1.0, 2.0, 3.0], [2.0, 4.0], [7.0], [math.nan, 1.0]])
    assert pooled.dof == 3 and pooled.sd == pytest.approx(math.sqrt(4.0 / 3.0))
    assert math.isnan(PooledSpread.of([[1.0]]).sd)


def test_a_seed_scatter_pools_each_shape_over_its_frictions():
    def samples(phi):
        return CurveSamples({("phi", 0.1): phi}, {})
    cases = [("pentagons", 0.0, samples(0.90)), ("pentagons", 0.0, samples(0.92)),
             ("pentagons", 0.4, samples(0.80)), ("pentagons", 0.4, samples(0.84)),
             ("disks", 0.0, samples(0.5))]
    scatter = SeedScatter.of(cases, 100)
    s = scatter.case("pentagons")[("phi", 0.1)]
    # squares 2e-4 and 8e-4 over 1 + 1 degrees of freedom
    assert s.dof == 2 and s.sd == pytest.approx(math.sqrt(5e-4))
    assert scatter.frictions["pentagons"] == [0.0, 0.4]
    assert scatter.case("hexagons") is None


def fit_of(phi_max=PHI_MAX):
    return compaction.CompactionFit(phi_max, PHI_JAM, 5, Z_JAM, XI, 0.5, 0.0)


def test_a_level_misses_when_its_difference_is_resolved_against_the_scaled_spread():
    fit = fit_of()
    exact = CurveSamples({}, {level: compaction.model_phi_at_pressure(
        level, PHI_JAM, PHI_MAX, 5, Z_JAM, XI, 0.5) for level in K_CHECK_PE})
    model = model_values(fit, exact)
    sd, dof = 1e-3, 10
    spread = {key: PooledSpread(sd, dof) for key in model}
    critical = stats.t.ppf(0.975, dof)               # 2.23
    # N = 100 seeds, a run of N = 400: the spread halves
    for delta, misses in ((1.0e-3, False), (2.0e-3, True)):
        values = dict(model)
        values[("phi", 0.1)] += delta                # t = delta / 5e-4: 2 or 4
        judged = judge_fit(fit, CurveSamples(values, exact.phi_at), spread, 100, 400)
        check = judged.worst("phi")
        assert check.level == 0.1 and check.t == pytest.approx(delta / 5e-4)
        assert bool(abs(check.t) > critical) is misses
        assert (judged.miss is not None) is misses
    assert "misses phi by +0.0020 at P/E 0.1 (t +4.0" in judged.miss.describe()


def write_run(folder, xi_data):
    """A 500-pentagon run whose P/E follows the model with ``xi_data`` while
    its recorded Z follows xi = XI, so a fit of the model (xi from Z) can
    follow the data only when xi_data = XI."""
    folder.mkdir(parents=True)
    phi = np.linspace(PHI_JAM, 0.975, 120)
    pe = compaction.pressure_model(phi, PHI_JAM, PHI_MAX, 5, Z_JAM, xi_data, 0.5)
    z = Z_JAM + XI * np.sqrt(phi - PHI_JAM)
    with ThermoCSV(folder / "thermo.csv", ("step", "phi", "PE", "Z")) as log:
        for k in range(phi.size):
            log.write([10 * k, phi[k], pe[k], z[k]])
    (folder / "run.json").write_text(json.dumps(
        {"shape": "polygon", "n_sides": 5, "n_particles": 500, "mu": 0.4, "E": 1e6,
         "phi_jam": PHI_JAM, "Z_jam": Z_JAM}))
    run = RunData(folder)
    # phi within 1e-4 of the model; the modulus is not judged (Kglobal's own
    # approximation puts it 0.09-0.16 off in ln K/E)
    spread = {("phi", level): PooledSpread(1e-4, 10) for level in PHI_CHECK_PE}
    spread.update({("ln K/E", level): PooledSpread(math.nan, 0) for level in K_CHECK_PE})
    run.model_scatter = SeedScatter(500, {"pentagons": spread})
    return run


@pytest.mark.parametrize("name", ["phi_pe", "bulk_modulus"])
def test_a_fit_outside_the_seed_spread_is_drawn_as_failed(tmp_path, name):
    good = build_figure(name, [write_run(tmp_path / "good", XI)])
    assert not any("fit failed" in t.get_text() for ax in good.axes for t in ax.texts)
    with pytest.warns(PlotWarning, match=r"fit failed: misses phi by"):
        bad = build_figure(name, [write_run(tmp_path / "bad", 2.0 * XI)])
    # the model is drawn dotted, the note says where it misses and by how much
    assert [line.get_linestyle() for line in bad.axes[0].lines].count(":") == 1
    assert ":" not in [line.get_linestyle() for line in good.axes[0].lines]
    notes = [t.get_text() for ax in bad.axes for t in ax.texts]
    assert any("misses $\\phi$ by" in t and "(t " in t for t in notes)
