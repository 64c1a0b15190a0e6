"""The paper's definitions beside ours where the figures show them: the
options --phi-from, --z-from, --xi, --strain, --particles, the report's
definitions table and the sweep summary's xi_end, xi_fit; on synthetic run
folders built from the hand cases of test_paper_definitions.py."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from deckrun.analysis import pressure_model
from deckrun.io.csv_output import ComputeCSV, ThermoCSV
from deckrun.plots import RunData, build_figure
from deckrun.plots.__main__ import main
from deckrun.plots.definitions import definition_rows, summary_values
from deckrun.plots.report import run_report_html
from deckrun.sweep.cases import Case
from deckrun.sweep.runner import write_summary
from test_paper_definitions import PHI, Z

# ------------------------------------------------------------------ where a user gets them

def write_run(folder, n_rows=12):
    """A run folder with thermo phi, phi_initial, Z, Z_pp, eps_l_paper, eps_l_persist: Z
    from the hand case above (phi_0 = 0.8, Z_0 = 4, xi_end 4, xi_fit 67/15), Z_pp = Z - 1
    (Z_pp_jam = 3), phi_initial = 1.01 phi."""
    columns = ("step", "phi", "phi_initial", "PE", "Z", "Z_pp", "eps", "eps_l", "eps_l_paper",
               "eps_l_persist")
    pe = pressure_model(PHI, 0.8, 0.98, 5, 4.0, 4.0)        # phi_max 0.98, xi 4
    with ThermoCSV(folder / "thermo.csv", columns) as log:
        for k in range(5):
            phi = PHI[k]
            log.write([100 * k, phi, 1.01 * phi, pe[k], Z[k], Z[k] - 1.0, math.log(phi / 0.8),
                       -0.1 * k, -0.2 - 0.05 * k, -0.04 * k])
    (folder / "run.json").write_text(json.dumps(
        {"shape": "polygon", "n_sides": 5, "mu": 0.0, "phi_jam": 0.8, "Z_jam": 4.0,
         "Z_pp_jam": 3.0, "Z_Nc_jam": 5.0}))


def test_phi_from_initial_areas_in_the_figures(tmp_path):
    write_run(tmp_path)
    initial = RunData(tmp_path, phi_from="initial")
    np.testing.assert_allclose(initial.column("phi")[1], 1.01 * PHI)
    assert initial.phi_jam == pytest.approx(0.8)          # from eps: current areas
    fig = build_figure("coordination", [initial])
    x = fig.axes[0].lines[0].get_data()[0]
    np.testing.assert_allclose(x, 1.01 * PHI[1:] - 0.8)
    assert "undeformed areas" in fig.get_suptitle()
    with pytest.raises(Exception, match="phi_from"):
        RunData(tmp_path, phi_from="deformed")


def test_the_coordination_legend_and_the_model_say_which_xi(tmp_path):
    write_run(tmp_path)
    run = RunData(tmp_path)
    label = build_figure("coordination", [run]).axes[0].lines[0].get_label()
    assert "$\\xi_{fit}$ = 4.47" in label and "$\\xi_{end}$ = 4.00" in label
    for xi, shown in (("fit", "$\\xi_{fit}$ = 4.47"), ("end", "$\\xi_{end}$ = 4.00")):
        fig = build_figure("phi_pe", [run], xi=xi)
        assert shown in fig.axes[0].lines[0].get_label()
    # P/E is the model's with xi = 4: the end-point xi gives back phi_max = 0.98
    label = build_figure("bulk_modulus", [run], xi="end").axes[0].lines[0].get_label()
    assert "$\\phi_{max}$ = 0.9800" in label


def test_z_without_wall_contacts_in_the_figures(tmp_path, monkeypatch):
    write_run(tmp_path)
    pp = RunData(tmp_path, z_from="Z_pp")
    assert pp.z_jam == 3.0 and list(pp.column("Z")[1]) == list(Z - 1.0)
    fig = build_figure("coordination", [pp])
    label = fig.axes[0].lines[0].get_label()
    assert "$\\xi_{fit}$ = 4.47" in label and "$\\xi_{end}$ = 4.00" in label
    assert "Z without wall contacts" in fig.get_suptitle()
    # on the command line --z-jam then gives Z_pp_jam
    seen = {}
    monkeypatch.setattr("deckrun.plots.__main__.plot_figure",
                        lambda *a, meta, z_from, **k: seen.update(meta=meta, z_from=z_from))
    assert main(["coordination", str(tmp_path), "--z-from", "Z_pp", "--z-jam", "2.5"]) == 0
    assert seen == {"meta": [{"Z_pp_jam": 2.5}], "z_from": "Z_pp"}


def test_local_strain_figure_by_each_definition(tmp_path):
    write_run(tmp_path)
    run = RunData(tmp_path)
    for strain, expected in (("ours", 0.1), ("paper", 0.05), ("persist", 0.04)):
        fig = build_figure("local_strain", [run], strain=strain)
        x, _ = fig.axes[0].lines[0].get_data()
        np.testing.assert_allclose(x, expected * np.arange(5), atol=1e-15)
    # the paper's value at jamming from the compute, when recorded, over the first row
    ComputeCSV(tmp_path, "ls", "scalar").write(0, 0.0, ("eps_l_paper_jam",), [(-0.1,)])
    x, _ = build_figure("local_strain", [RunData(tmp_path)], strain="paper").axes[0] \
        .lines[0].get_data()
    np.testing.assert_allclose(x, [0.1, 0.15, 0.2, 0.25, 0.3])


def test_report_and_summary_give_both_definitions(tmp_path):
    case = tmp_path / "shape=pentagon"
    case.mkdir()
    write_run(case)
    rows = {r.quantity: r for r in definition_rows(RunData(case))}
    xi = rows["xi of Z - Z_0 = xi (phi - phi_0)^0.5"]
    assert xi.paper == ("xi_end", pytest.approx(4.0)) and xi.ours == ("xi_fit", pytest.approx(67 / 15))
    z0 = rows["coordination at jamming Z_0, particle pairs only"]
    assert z0.paper == ("Z_pp_jam", 3.0) and z0.ours == ("Z_jam", 4.0)
    z0 = rows["coordination at jamming Z_0, the paper's 2 N_c / N_p"]
    assert z0.paper == ("Z_Nc_jam", 5.0) and z0.ours == ("Z_jam", 4.0)
    phi = rows["packing fraction at the end"]
    assert phi.paper[1] == pytest.approx(1.01 * 0.96) and phi.ours[1] == pytest.approx(0.96)
    page, _ = run_report_html(case, names=[])
    assert 'id="definitions"' in page and re.search(r"<code>xi_end</code> = 4<", page)
    assert summary_values(case) == {"xi_end": pytest.approx(4.0), "xi_fit": pytest.approx(67 / 15)}
    broken = tmp_path / "shape=disk"                  # killed before its thermo header
    broken.mkdir()
    (broken / "thermo.csv").write_text("")
    assert all(math.isnan(v) for v in summary_values(broken).values())
    path = write_summary(tmp_path, [Case("shape=pentagon", {"shape": "pentagon"}),
                                    Case("shape=disk", {"shape": "disk"})])
    with open(path, newline="") as handle:
        row = next(csv.DictReader(handle))
    assert float(row["xi_end"]) == pytest.approx(4.0) and row["Z_pp_jam"] == "3.0"
    assert float(row["xi_fit"]) == pytest.approx(67 / 15)


def test_connectivity_figure_of_interior_particles(tmp_path):
    write_run(tmp_path)
    table = ComputeCSV(tmp_path, "connectivity", "table")
    header = ("c", "count", "P_c", "count_interior", "P_c_interior")
    for step in (0, 400):
        table.write(step, 0.0, header, [(3, 2, 0.5, 2, 1.0), (4, 2, 0.5, 0, 0.0)])
    fig = build_figure("connectivity", [RunData(tmp_path)], c_values=(3, 4), particles="interior")
    assert [list(line.get_data()[1]) for line in fig.axes[0].lines] == [[1.0, 1.0], [0.0, 0.0]]
    out = tmp_path / "pc.png"
    assert main(["connectivity", str(tmp_path), "--particles", "interior", "--c", "3", "4",
                 "--phi-from", "initial", "-o", str(out), "--dpi", "30"]) == 0
    assert out.exists()
