"""One page per run (issue 11, item 6): ``python -m deckrun.plots report``
on synthetic run folders (as a compaction writes them, test_plots.make_run)
and on a sweep folder: sections, embedded PNGs, skipped figures, the
summary table and the links of the index page."""

import base64
import contextlib
import csv
import io
import json
import re

import pytest

from deckrun.plots.__main__ import main
from deckrun.plots.report import (INDEX_FILE, REPORT_FILE, write_report, write_run_report,
                                  write_sweep_index, write_sweep_report)
from test_plots import make_run

# rendering dominates (~1 s a figure): one full page, the other tests draw few figures

IMG = re.compile(r'<img alt="([^"]+)" src="data:image/png;base64,([A-Za-z0-9+/=]+)"')


def images(text):
    """{alt: PNG bytes} of the page's embedded images."""
    return {alt: base64.b64decode(data) for alt, data in IMG.findall(text)}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """(run folder, the page the command line wrote, what it printed) of a
    synthetic pentagon run with every table compute but no VTK dumps."""
    folder = tmp_path_factory.mktemp("run") / "pent_mu04"
    folder.mkdir()
    make_run(folder, 0.4, 5, n_rows=20, table_every=5, sd_summary=True)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["report", str(folder), "--dpi", "30"]) == 0
    return folder, (folder / REPORT_FILE).read_text(encoding="utf-8"), printed.getvalue()


def test_run_report_is_one_self_contained_page(report):
    run_folder, text, printed = report
    assert str(run_folder / REPORT_FILE) in printed
    assert not list(run_folder.glob(".*.tmp"))                    # written atomically
    for section in ("metadata", "thermo", "figures", "skipped", "files"):
        assert f'id="{section}"' in text
    # run.json with the meaning of each key; the thermo columns; no file links
    assert "<code>n_sides</code>" in text and "packing fraction phi_0 of the jammed state" in text
    assert "step, time, phi, P, PE, Z" in text
    assert 'src="http' not in text and ".png\"" not in text
    pngs = images(text)
    drawn = {"thermo curves", "phi_pe", "bulk_modulus", "rearrangement", "circularity",
             "coordination", "connectivity", "force_pdf", "gamma", "particle_stress",
             "local_strain"}
    assert set(pngs) == drawn
    assert all(data[:8] == b"\x89PNG\r\n\x1a\n" for data in pngs.values())
    # snapshot and shapes need VTK dumps, which this folder lacks: listed as skipped, with why
    skipped = text[text.index('id="skipped"'):]
    assert "<code>snapshot</code>" in skipped and "<code>shapes</code>" in skipped
    assert "missing data" in skipped and "no particle dump" in skipped
    assert "Figures (10 drawn, 2 skipped)" in text


def test_report_lists_the_figures_without_a_jamming_reference(tmp_path):
    folder = tmp_path / "loose"
    folder.mkdir()
    make_run(folder, 0.0, 5, n_rows=12, meta=False)
    (folder / "thermo.csv").write_text(
        (folder / "thermo.csv").read_text().replace(",eps,", ",eps_x,"))   # no eps either
    (folder / "run.json").write_text(json.dumps({"n_sides": 5, "phi_jam": None}))
    names = ["phi_pe", "bulk_modulus", "coordination", "local_strain", "gamma"]
    text = write_run_report(folder, dpi=30, names=names).read_text(encoding="utf-8")
    skipped = text[text.index('id="skipped"'):]
    for name in ("phi_pe", "bulk_modulus", "coordination", "local_strain"):
        assert f"<code>{name}</code></td><td>{'Fig'}" in skipped
        assert name not in images(text)
    assert skipped.count("<td>needs a jamming reference</td>") == 4
    assert "No jamming reference" in text and "gamma" in images(text)


def test_sweep_index_links_the_cases_with_the_summary_table(tmp_path):
    root = tmp_path / "sweep"
    for k, mu in enumerate(("0", "0.4")):
        make_run(_mkdir(root / f"mu={mu}"), float(mu), 5, seed=k, n_rows=12)
    (root / "sweep.json").write_text(json.dumps(
        {"deck": "/decks/in.study", "started": "now",
         "cases": [{"name": "mu=0", "variables": {"mu": "0"}},
                   {"name": "mu=0.4", "variables": {"mu": "0.4"}},
                   {"name": "mu=0.8", "variables": {"mu": "0.8"}}]}))
    with open(root / "summary.csv", "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["case", "mu", "status", "phi", "error"])
        out.writerows([["mu=0", "0", "done", "0.9123456789012", ""],
                       ["mu=0.4", "0.4", "done", "0.91", ""],
                       ["mu=0.8", "0.8", "failed", "", "overlap <pair 3, 4>"]])
    # only the index: cases without a report are linked to their folders
    text = write_sweep_index(root).read_text(encoding="utf-8")
    assert '<a href="mu=0/">mu=0</a>' in text and "/decks/in.study" in text
    assert "<td>mu=0.8</td>" in text                # not run yet, no folder: not linked
    assert "overlap &lt;pair 3, 4&gt;" in text and '<tr class="failed">' in text
    assert "0.912346" in text and "<th>phi</th>" in text

    stream = io.StringIO()
    assert write_sweep_report(root, dpi=30, stream=stream, names=["gamma"]) == root / INDEX_FILE
    assert str(root / "mu=0" / REPORT_FILE) in stream.getvalue().split()
    text = (root / INDEX_FILE).read_text(encoding="utf-8")
    assert '<a href="mu=0/report.html">mu=0</a>' in text
    assert '<a href="mu=0.4/report.html">mu=0.4</a>' in text
    assert "<td>mu=0.8</td>" in text and 'href="mu=0.8' not in text   # no folder: no link
    assert (root / "mu=0.4" / REPORT_FILE).exists()


def test_report_of_a_folder_that_is_no_run(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    with pytest.raises(Exception, match="does not exist"):
        write_report(tmp_path / "none")


def _mkdir(path):
    path.mkdir(parents=True)
    return path
