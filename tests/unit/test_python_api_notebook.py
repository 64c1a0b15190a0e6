"""docs/python_api.ipynb runs from top to bottom in a fresh kernel (nbclient
+ ipykernel, this checkout's deckrun on the kernel's path) and its key
cells show what the text around them says. About 20 s."""

from __future__ import annotations

import json
import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "python_api.ipynb"


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    """The executed notebook's code cells by tag (an error in a cell fails here)."""
    tmp = tmp_path_factory.mktemp("notebook")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    with pytest.MonkeyPatch.context() as mp:
        # the kernel imports this checkout's deckrun; the notebook's outputs go under tmp
        mp.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT),
                                                              os.environ.get("PYTHONPATH")])))
        mp.setenv("TMPDIR", str(tmp))
        NotebookClient(nb, timeout=300, kernel_name="python3",
                       resources={"metadata": {"path": str(tmp)}}).execute()
    tagged = {}
    for cell in nb.cells:
        for tag in cell.get("metadata", {}).get("tags", []):
            tagged[tag] = cell
    return tagged


def stdout(cell) -> str:
    return "".join(o.text for o in cell.outputs if o.output_type == "stream" and o.name == "stdout")


def data(cell, mime) -> list:
    return [o.data[mime] for o in cell.outputs if "data" in o and mime in o.data]


def test_the_notebook_is_small_and_tagged():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert "particles  create 16" in "".join(c.source for c in nb.cells)
    tags = {t for c in nb.cells for t in c.get("metadata", {}).get("tags", [])}
    assert {"setup", "state", "compress", "thermo", "plot", "run", "dumps", "error",
            "summary"} <= tags


def test_setup_jams_and_the_state_has_its_shapes(cells):
    assert "jammed after" in stdout(cells["setup"])
    text = stdout(cells["state"])
    assert "centres (16, 2) diameters (16,)" in text
    assert "walls (4, 2, 2)" in text and "nodes of particle 0 (" in text


def test_thermo_is_a_dataframe_and_the_plot_an_image(cells):
    assert data(cells["thermo"], "text/html")            # pandas' table
    assert data(cells["plot"], "image/png")


def test_run_of_the_deck_equals_the_session_and_its_dump_reads(cells):
    assert "same thermo as the session: True" in stdout(cells["run"])
    text = stdout(cells["dumps"])
    assert "4 dumped steps" in text and "<meshio mesh object>" in text
    assert "Cell data: cauchy_stress, pressure, von_mises, J, particle_id" in text


def test_the_error_names_the_command_and_the_closest_name(cells):
    lines = stdout(cells["error"]).splitlines()
    assert lines[0] == "<command 5>:1:1: error: unknown command 'compres'; did you mean 'compress'?"
    assert lines[-1] == "where: <command 5> 1 1 hint: compress"


def test_summary_values(cells):
    summary = json.loads(stdout(cells["summary"]).strip().splitlines()[-1])
    assert summary["rows"] == 10                  # steps 898 (jammed), 900, 905, ..., 935, 938
    assert summary["n_particles"] == 16 and summary["same"] is True
    assert 0.7 < summary["phi_first"] < summary["phi_last"] < 0.8
    assert 0 < summary["PE_last"] < 0.01
    assert summary["dumped"] == 4 and summary["cells"] > 16 * 20
