"""The study benchmark's table (benchmarks/paper_scene.py): a row per case of
the (shape, N, mu) lists, every column parses, the wall-time split adds up
to the soft stage's wall time, the JSON rows match. Two cases of 16
pentagons run to P/E = 1e-3 (about 25 s together once numba's cache is
warm)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from benchmark_scripts import load_benchmark

paper_scene = load_benchmark("paper_scene")

#: the columns that hold text; every other one is a number (or "-")
TEXT_COLUMNS = {"shape", "stop"}
INT_COLUMNS = {"N", "prep_steps", "soft_steps", "step_cuts", "newton_solves",
               "newton_set_iterations", "newton_fallbacks"}
SPLIT = ("t_detection", "t_fem", "t_condensation", "t_contact", "t_output", "t_cut", "t_other")


def parse_markdown(table: str):
    """(header cells, rows of cells) of a markdown table."""
    lines = [line for line in table.splitlines() if line.strip()]
    cells = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines]
    assert all(re.fullmatch(r":?-+:?", c) for c in cells[1]), lines[1]
    return cells[0], cells[2:]


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_scene")
    options = paper_scene.Options(target=0.001, budget=30.0)
    return paper_scene.run_table(["pentagon"], [16], [0.0, 0.4], options, out=out,
                                 echo=lambda *a: None)


def test_one_row_per_case_and_every_column_parses(rows):
    header, body = parse_markdown(paper_scene.markdown_table(rows))
    keys = [key for key, _, _ in paper_scene.COLUMNS]
    assert header == [head for _, head, _ in paper_scene.COLUMNS]
    assert len(body) == 2
    for cells in body:
        assert len(cells) == len(keys)
        row = dict(zip(keys, cells))
        assert row["shape"] == "pentagon"
        if row["stop"] != "reached":
            assert re.fullmatch(r"budget hit at P/E \S+", row["stop"]), row["stop"]
            float(row["stop"].rsplit(" ", 1)[1])
        for key in keys:
            if key in TEXT_COLUMNS:
                continue
            if key in INT_COLUMNS:
                assert int(row[key]) >= 0, key
            else:
                assert row[key] == "-" or not math.isnan(float(row[key])), key
    assert [float(cells[keys.index("mu")]) for cells in body] == [0.0, 0.4]
    assert {int(cells[keys.index("N")]) for cells in body} == {16}


def test_cases_ran_in_their_own_folders(rows):
    folders = [Path(row["out"]) for row in rows]
    assert len(set(folders)) == 2
    for row, folder in zip(rows, folders):
        assert folder.name == f"pentagon_N16_mu{row['mu']:g}"
        assert (folder / "jammed.restart").exists()
        assert row["soft_steps"] > 0 and row["prep_steps"] > 0
        # the target is small enough to be reached well inside the budget
        assert row["reached"] and row["stop"] == "reached" and row["PE"] >= 0.001


def test_wall_time_split_adds_up_to_the_soft_stage(rows):
    for row in rows:
        assert all(row[k] >= 0.0 for k in SPLIT[:5])
        assert sum(row[k] for k in SPLIT) == pytest.approx(row["soft_s"], rel=1e-9)
        assert row["newton_median"] >= 1 and row["newton_mean"] >= 1
        assert row["s_per_strain"] == pytest.approx(row["soft_s"] / row["strain"])


def test_json_rows_hold_every_column(rows):
    back = json.loads(paper_scene.json_rows(rows))
    assert len(back) == 2
    for row, again in zip(rows, back):
        for key, _, _ in paper_scene.COLUMNS:
            assert again[key] == row[key]


def test_restart_is_refused_for_several_cases(tmp_path, capsys):
    with pytest.raises(SystemExit):
        paper_scene.main(["--n", "16", "--mu", "0", "0.4", "--restart",
                          str(tmp_path / "jammed.restart")])
    assert "--restart" in capsys.readouterr().err
    with pytest.raises(ValueError, match="restart"):
        paper_scene.run_table(["pentagon", "disk"], [16], [0.4],
                              paper_scene.Options(restart=str(tmp_path / "jammed.restart")))


def test_markdown_cell_of_a_missing_value():
    assert paper_scene.format_cell(float("nan"), "{:.2f}") == "-"
    assert paper_scene.format_cell(1.234, "{:.2f}") == "1.23"
