"""Thermo log, atomic tables and per-compute CSV writers."""

import os

import numpy as np
import pytest

from deckrun.errors import DeckrunError
from deckrun.io.csv_output import ComputeCSV, ThermoCSV, format_value, read_csv, write_table_csv


def test_format_value():
    assert format_value(3) == "3"
    assert format_value(0.1) == "0.1"
    assert float(format_value(1 / 3)) == 1 / 3
    assert format_value(float("nan")) == ""         # undefined: an empty cell, never 'nan'
    assert format_value(np.float64("nan")) == ""
    assert format_value(True) == "1"


def test_thermo_header_once_rows_flushed(tmp_path):
    path = tmp_path / "out" / "thermo.csv"
    log = ThermoCSV(path, ["step", "phi"])
    log.write({"step": 0, "phi": 0.8})
    # flushed: readable before close
    assert read_csv(path) == (["step", "phi"], [["0", "0.8"]])
    log.write([10, 0.81])
    log.close()
    assert path.read_text() == "step,phi\n0,0.8\n10,0.81\n"


def test_thermo_resumes_and_truncates_after_restart_step(tmp_path):
    path = tmp_path / "thermo.csv"
    with ThermoCSV(path, ["step", "phi"]) as log:
        for s in range(0, 50, 10):
            log.write([s, s / 100])
    with ThermoCSV(path, ["step", "phi"]) as log:          # plain resume: append
        log.write([50, 0.5])
    assert len(read_csv(path)[1]) == 6
    with ThermoCSV(path, ["step", "phi"], after_step=20) as log:
        log.write([30, 0.3])
    header, rows = read_csv(path)
    assert header == ["step", "phi"] and [r[0] for r in rows] == ["0", "10", "20", "30"]
    with ThermoCSV(path, ["step", "phi"], resume=False) as log:
        pass
    assert path.read_text() == "step,phi\n"


def test_thermo_refuses_a_different_header(tmp_path):
    path = tmp_path / "thermo.csv"
    ThermoCSV(path, ["step", "phi"]).close()
    with pytest.raises(DeckrunError, match="cannot resume"):
        ThermoCSV(path, ["step", "P"])


def test_thermo_row_checks(tmp_path):
    with ThermoCSV(tmp_path / "t.csv", ["step", "phi"]) as log:
        with pytest.raises(ValueError):
            log.write([1])
        with pytest.raises(KeyError):
            log.write({"step": 1})


def test_resume_repairs_a_missing_final_newline(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("step,phi\n0,0.8")
    with ThermoCSV(path, ["step", "phi"]) as log:
        log.write([1, 0.9])
    assert path.read_text() == "step,phi\n0,0.8\n1,0.9\n"


def test_write_table_is_atomic_and_leaves_no_temp(tmp_path):
    path = tmp_path / "sub" / "pdf.csv"
    write_table_csv(path, ["x", "y"], [(1, 2.5), (2, 3.5)])
    write_table_csv(path, ["x", "y"], [(3, 4.5)])
    assert path.read_text() == "x,y\n3,4.5\n"
    assert os.listdir(path.parent) == ["pdf.csv"]


def test_write_table_failure_keeps_old_file(tmp_path):
    path = tmp_path / "t.csv"
    write_table_csv(path, ["x"], [(1,)])

    class Boom:
        def __iter__(self):
            raise RuntimeError("boom")
    with pytest.raises(RuntimeError):
        write_table_csv(path, ["x"], Boom())
    assert path.read_text() == "x\n1\n"
    assert os.listdir(tmp_path) == ["t.csv"]


def test_compute_csv_scalar_and_table(tmp_path):
    with ComputeCSV(tmp_path, "coord", "scalar") as out:
        out.write(100, 0.1, ("Z", "Z_pp"), [(4.0, 3.0)])
        out.write(200, 0.2, ("Z", "Z_pp"), [(4.5, 3.5)])
        with pytest.raises(ValueError, match="columns changed"):
            out.write(300, 0.3, ("Z",), [(5.0,)])
    assert (tmp_path / "coord.csv").read_text() == "step,time,Z,Z_pp\n100,0.1,4.0,3.0\n200,0.2,4.5,3.5\n"
    table = ComputeCSV(tmp_path, "fpdf", "table")
    written = table.write(123, 0.5, ("c", "P_c"), [(3, 0.25), (4, 0.75)])
    assert written.name == "fpdf_000123.csv"
    assert read_csv(written) == (["c", "P_c"], [["3", "0.25"], ["4", "0.75"]])
    with pytest.raises(ValueError):
        ComputeCSV(tmp_path, "x", "vector")
