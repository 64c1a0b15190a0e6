"""The study page (``python -m deckrun.plots paper``): its helpers on small
inputs, and the shipped study data regenerating docs/paper.md's tables and
every figure the page shows."""

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from deckrun.plots.__main__ import main
from deckrun.plots.run_data import PlotDataError
from deckrun.plots.study_page import (BEGIN, END, first_crossing, replace_block, study_runs)

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "paper.md"
DATA = ROOT / "docs" / "data" / "study500"
SEEDS = ROOT / "docs" / "data" / "seeds100"
T3 = ROOT / "docs" / "data" / "t3_100"
T3_500 = ROOT / "docs" / "data" / "t3_500"
PROTOCOL = ROOT / "docs" / "data" / "protocol100"
IMAGES = "img/study500/"


def test_first_crossing_interpolates_at_the_first_pass():
    x = np.array([0.0, 1.0, 2.0, 1.5, 3.0])
    y = np.array([0.0, 10.0, 20.0, 15.0, 30.0])
    assert first_crossing(x, y, 1.5) == pytest.approx(15.0)      # between 1 and 2, not 1.5 later
    assert first_crossing(x, y, 0.0) == 0.0
    assert np.isnan(first_crossing(x, y, 3.5))                   # never reached
    assert np.isnan(first_crossing(np.array([1.0, 2.0]), np.array([1.0, 2.0]), 0.5))


def test_replace_block_keeps_the_page_around_the_markers():
    page = f"intro\n{BEGIN}\nold tables\n{END}\nverdicts\n"
    new = replace_block(page, "| a | b |\n")
    assert new.startswith(f"intro\n{BEGIN}\n") and new.endswith(f"{END}\nverdicts\n")
    assert "old tables" not in new and "| a | b |" in new
    assert replace_block(new, "| a | b |\n") == new              # idempotent
    with pytest.raises(PlotDataError, match="no generated block"):
        replace_block("a page without markers", "x")


def test_an_empty_folder_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(PlotDataError, match="holds no case folder"):
        study_runs(tmp_path)
    assert main(["paper", str(tmp_path), "-o", str(tmp_path / "out")]) == 2
    assert "holds no case folder" in capsys.readouterr().err


def test_the_cases_come_pentagons_first_friction_ascending():
    names = [run.folder.name for run in study_runs(DATA)]
    shapes = [n.split("_mu=")[0] for n in names]
    assert shapes == sorted(shapes, key=lambda s: s != "shape=pentagon")
    for shape in set(shapes):
        mus = [float(n.split("_mu=")[1]) for n in names if n.startswith(shape + "_")]
        assert mus == sorted(mus)


def test_the_shipped_data_regenerate_the_page(tmp_path):
    """docs/paper.md's generated tables are what its data give, and every
    figure it shows from img/study500/ is drawn by the one command."""
    page = tmp_path / "paper.md"
    shutil.copy(PAGE, page)
    out = tmp_path / "img"
    assert main(["paper", str(DATA), "-o", str(out), "--page", str(page), "--dpi", "40",
                 "--seeds", str(SEEDS), "--element-study", str(T3), str(T3_500),
                 "--protocol-study", str(PROTOCOL)]) == 0
    assert page.read_text(encoding="utf-8") == PAGE.read_text(encoding="utf-8"), \
        "docs/paper.md's tables differ from its data: rerun the command under 'Reproduce'"
    shown = set(re.findall(re.escape(IMAGES) + r"((?:[\w.-]+/)?[\w.-]+\.png)", PAGE.read_text()))
    assert shown, "the page shows no figure of the study"
    assert any(name.startswith("T3/") for name in shown), "the page shows no plain-T3 figure"
    drawn = {p.relative_to(out).as_posix() for p in out.rglob("*.png")}
    assert shown <= drawn, f"figures the page shows but the command did not draw: {shown - drawn}"


def test_a_snapshot_close_up_shows_the_centre_with_its_mesh_and_the_state():
    from deckrun.plots import RunData, build_figure
    run = RunData(DATA / "shape=pentagon_mu=0.0")
    from deckrun.io.pvd import read_pvd
    from deckrun.io.vtk_output import read_dump
    series = run.folder / "out" / "pentagons.pvd"
    points = read_dump(series.parent / read_pvd(series)[-1].file)[0]
    close = build_figure("snapshot", [run], chains=False, zoom=0.25)
    c0, c1 = close.axes[0].get_xlim()
    width = points[:, 0].max() - points[:, 0].min()
    assert c1 - c0 == pytest.approx(0.25 * width, rel=1e-9)
    assert 0.5 * (c0 + c1) == pytest.approx(0.5 * (points[:, 0].max() + points[:, 0].min()))
    assert close.axes[0].collections[0].get_linewidth()[0] > 0     # element edges drawn
    assert "P/E = " in close.axes[0].get_title() and "phi = " in close.axes[0].get_title()
    assert "(Pa)" in close.axes[1].get_ylabel()                     # the colour bar's unit
    with pytest.raises(PlotDataError, match="zoom must lie in"):
        build_figure("snapshot", [run], zoom=0.0)
