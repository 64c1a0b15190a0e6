"""Run-folder names and run.json keys: one definition for writers and readers."""

import json

import pytest

from deckrun.io.csv_output import ComputeCSV
from deckrun.io.run_layout import (RUN_INFO_FILE, RUN_INFO_KEYS, THERMO_FILE,
                                   parse_step_file_name, run_info_record, scalar_file_name,
                                   step_file_name, write_run_info)
from deckrun.plots.run_data import META_KEYS, RunData


def test_step_file_names_round_trip():
    assert step_file_name("out_fpdf", 123) == "out_fpdf_000123.csv"
    assert step_file_name("p", 5, ".vtu") == "p_000005.vtu"
    assert parse_step_file_name("out_fpdf_000123.csv") == ("out_fpdf", 123)
    assert parse_step_file_name("p_000005.vtu") is None                 # not a table
    assert parse_step_file_name("p_000005.vtu", ".vtu") == ("p", 5)
    assert parse_step_file_name(THERMO_FILE) is None
    assert scalar_file_name("pstress") == "pstress.csv"


def test_compute_writer_uses_the_layout(tmp_path):
    table = ComputeCSV(tmp_path, "fpdf", "table")
    assert table.table_path(7).name == step_file_name("fpdf", 7)
    assert ComputeCSV(tmp_path, "z", "scalar").scalar_path.name == scalar_file_name("z")


def test_run_info_keys_are_declared_and_read_back(tmp_path):
    assert set(META_KEYS) <= set(RUN_INFO_KEYS)
    with pytest.raises(ValueError, match="'phi0'"):
        run_info_record({"phi0": 0.8})
    path = write_run_info(tmp_path, {"mu": 0.4, "shape": "polygon", "n_sides": 5,
                                     "phi_jam": 0.81})
    assert path.name == RUN_INFO_FILE
    assert list(json.loads(path.read_text())) == ["shape", "n_sides", "mu", "phi_jam"]
    run = RunData(tmp_path)
    assert (run.mu, run.n_sides, run.phi_jam) == (0.4, 5, 0.81)
