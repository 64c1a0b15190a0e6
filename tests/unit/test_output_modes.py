"""Every output file honours the umask (0o666 & ~umask), like a plain
open(): thermo.csv and table CSVs (once written through mkstemp, 0600), the
VTK files and their .pvd series, run.json-style atomic_open files."""

import os
import stat

import numpy as np
import pytest

from deckrun.io.atomic import atomic_open, current_umask, file_mode
from deckrun.io.csv_output import ComputeCSV, ThermoCSV, write_table_csv
from deckrun.io.pvd import PvdSeries
from deckrun.io.vtk_output import write_contacts_vtp, write_particles_vtu


@pytest.fixture(params=[0o022, 0o027, 0o002])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_current_umask_reads_without_changing(umask):
    assert current_umask() == umask
    assert current_umask() == umask
    assert file_mode() == 0o666 & ~umask


def test_thermo_and_compute_csvs_get_the_umask_mode(tmp_path, umask):
    want = 0o666 & ~umask
    log = ThermoCSV(tmp_path / "thermo.csv", ["step", "phi"])
    log.write([0, 0.8])
    log.close()
    assert mode(tmp_path / "thermo.csv") == want
    # a resumed log truncated after a restart step is rewritten atomically
    ThermoCSV(tmp_path / "thermo.csv", ["step", "phi"], after_step=-1).close()
    assert mode(tmp_path / "thermo.csv") == want
    assert mode(write_table_csv(tmp_path / "t.csv", ["a"], [[1]])) == want
    with ComputeCSV(tmp_path, "fpdf", "table") as table:
        assert mode(table.write(10, 0.1, ["x"], [[1.0]])) == want
    with atomic_open(tmp_path / "run.json") as handle:
        handle.write("{}")
    assert mode(tmp_path / "run.json") == want


def test_vtk_dumps_and_series_get_the_umask_mode(tmp_path, umask):
    want = 0o666 & ~umask
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    vtu = write_particles_vtu(tmp_path / "p_000000.vtu", points, np.array([[0, 1, 2]]), "T3")
    vtp = write_contacts_vtp(tmp_path / "c_000000.vtp", points[:1], points[1:2])
    series = PvdSeries(tmp_path / "p.pvd", resume=False)
    series.add(0.0, vtu)
    for path in (vtu, vtp, tmp_path / "p.pvd"):
        assert mode(path) == want, path
