"""One self-contained HTML page per run, and an index page per sweep.

``python -m deckrun.plots report RUN_DIR`` writes ``RUN_DIR/report.html``:
the run's metadata (``run.json``, with the units and meaning of each key),
its state (a sweep's ``done.json`` / ``failed.json``, the newest
checkpoint), the thermo curves (every ``thermo.csv`` column vs step) with
the first and last rows, every figure of :mod:`deckrun.plots` its data
allow, and the figures skipped with the reason (missing columns or tables,
no jamming reference). The figures are PNGs embedded as base64 ``data:``
URIs, so the page is one file that can be mailed or copied off a cluster.

``python -m deckrun.plots report SWEEP_DIR`` (a folder holding a
``deckrun sweep``'s ``summary.csv`` / ``sweep.json``) writes each case's
report and ``SWEEP_DIR/index.html``: the sweep's deck, the summary CSV as
a table, each case linked to its report (or its folder when it has none;
a case not run yet, without a folder, is not linked). ``deckrun sweep``
writes the case reports as the cases finish and the index at its end.

Every page is written atomically (:mod:`deckrun.io.atomic`).
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import io
import json
import math
import urllib.parse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deckrun.io.atomic import atomic_open
from deckrun.io.run_layout import (CHECKPOINT_INDEX_FILE, DONE_FILE, FAILED_FILE, RUN_INFO_FILE,
                                   RUN_INFO_KEYS, SUMMARY_FILE, SWEEP_FILE, THERMO_FILE)
from deckrun.plots.definitions import definition_rows
from deckrun.plots.gallery import draw_every_figure
from deckrun.plots.run_data import PlotDataError, RunData, read_csv_table
from deckrun.plots.style import run_color

REPORT_FILE = "report.html"
INDEX_FILE = "index.html"
#: a case's end records (deckrun.sweep.runner)
CASE_RECORDS = (DONE_FILE, FAILED_FILE)
REPORT_DPI = 100
THERMO_PANEL = (3.3, 2.4)          # inches per thermo panel
THERMO_COLUMNS_PER_ROW = 4

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1300px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
.scroll { overflow-x: auto; }
.figure { margin: 1em 0 2em 0; } .figure img { max-width: 100%; border: 1px solid #eee; }
.warning { color: #a00; font-weight: bold; }
.failed td { background: #fde8e8; } .notrun td { background: #f4f4f4; color: #777; }
.muted { color: #777; font-size: 0.85em; }
code { background: #f4f4f4; padding: 0 3px; }
"""


def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _page(title: str, body: list[str]) -> str:
    made = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{_e(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            + "\n".join(body)
            + f"\n<p class=\"muted\">written by python -m deckrun.plots report, {_e(made)}</p>\n"
              "</body>\n</html>\n")


def png_data_uri(data: bytes) -> str:
    """``data:image/png;base64,...`` of PNG bytes (an ``<img src>`` needing no file)."""
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _table(header, rows, row_classes=None) -> str:
    out = ["<div class=\"scroll\"><table>", "<tr>" + "".join(f"<th>{_e(h)}</th>" for h in header)
           + "</tr>"]
    for k, row in enumerate(rows):
        cls = f" class=\"{row_classes[k]}\"" if row_classes and row_classes[k] else ""
        out.append(f"<tr{cls}>" + "".join(f"<td>{cell}</td>" for cell in row) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def _format_value(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (dict, list)):
        return json.dumps(value, separators=(", ", ": "))
    return str(value)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


# ---------------------------------------------------------------- run page


def metadata_section(folder: Path) -> list[str]:
    """The run.json keys with their units and meaning (RUN_INFO_KEYS)."""
    out = ["<h2 id=\"metadata\">Metadata (run.json)</h2>"]
    info = _read_json(folder / RUN_INFO_FILE)
    if not isinstance(info, dict):
        out.append(f"<p>No readable {RUN_INFO_FILE} in this folder.</p>")
        return out
    rows = []
    for key, value in info.items():
        spec = RUN_INFO_KEYS.get(key)
        rows.append([f"<code>{_e(key)}</code>",
                     _e("null" if value is None else _format_value(value)),
                     _e(spec.units if spec else ""), _e(spec.doc if spec else "")])
    out.append(_table(["key", "value", "units", "meaning"], rows))
    if info.get("phi_jam") is None:
        out.append("<p class=\"warning\">No jamming reference: run.json has no phi_jam "
                   "(the run had no 'prepare jam' stage); figures measured from the jammed "
                   "state are skipped.</p>")
    return out


def state_section(folder: Path) -> list[str]:
    """How the run ended (a sweep case's done.json / failed.json) and its checkpoints."""
    out = []
    for name in CASE_RECORDS:
        record = _read_json(folder / name)
        if isinstance(record, dict):
            rows = [[f"<code>{_e(k)}</code>", _e(_format_value(v))] for k, v in record.items()]
            out += [f"<h3>{_e(name)}</h3>", _table(["key", "value"], rows)]
    index = _read_json(folder / CHECKPOINT_INDEX_FILE)
    if isinstance(index, dict) and index.get("checkpoints"):
        newest = index["checkpoints"][-1]
        out.append(f"<p>Newest checkpoint: <code>{_e(newest.get('file'))}</code> at step "
                   f"{_e(newest.get('step'))} ({_e(len(index['checkpoints']))} kept; "
                   f"<code>deckrun DECK -o {_e(folder)} --resume</code> continues).</p>")
    if out:
        out.insert(0, "<h2 id=\"state\">State</h2>")
    return out


def definitions_section(folder: Path) -> list[str]:
    """The paper's definitions beside ours (:func:`deckrun.plots.definitions.definition_rows`):
    one row per quantity, the paper's name and value, ours, how they differ."""
    out = ["<h2 id=\"definitions\">The paper's definitions and ours</h2>"]
    try:
        rows = definition_rows(RunData(folder))
    except PlotDataError as err:
        out.append(f"<p class=\"warning\">{_e(err)}</p>")
        return out

    def cell(name, value):
        shown = "&ndash;" if not math.isfinite(value) else _e(f"{value:.6g}")
        return f"<code>{_e(name)}</code> = {shown}"

    out.append(_table(["quantity", "the paper's (or the alternative)",
                       "ours (the figures' default)", "difference"],
                      [[_e(r.quantity), cell(*r.paper), cell(*r.ours), _e(r.note)]
                       for r in rows]))
    out.append("<p class=\"muted\">&ndash;: not recorded (add the thermo keyword) or "
               "undefined; docs/plots.md, \"The paper's definitions and ours\".</p>")
    return out


def thermo_figure(table, dpi: int = REPORT_DPI):
    """Every column of a thermo table vs step, one small panel each
    (a Figure; None when there is no column besides step)."""
    columns = [h for h in table.header if h != "step"]
    if not columns or not table.has("step"):
        return None
    n_cols = min(THERMO_COLUMNS_PER_ROW, len(columns))
    n_rows = math.ceil(len(columns) / n_cols)
    width, height = THERMO_PANEL[0] * n_cols, THERMO_PANEL[1] * n_rows
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    # fixed margins (inches): a constrained layout of a dozen panels costs seconds
    fig.subplots_adjust(left=0.7 / width, right=1 - 0.15 / width, bottom=0.5 / height,
                        top=1 - 0.3 / height, wspace=0.45, hspace=0.6)
    axes = np.atleast_1d(fig.subplots(n_rows, n_cols, squeeze=False)).ravel()
    step = table.columns["step"]
    for k, name in enumerate(columns):
        ax = axes[k]
        values = table.columns[name]
        ok = np.isfinite(step) & np.isfinite(values)
        ax.plot(step[ok], values[ok], color=run_color(0), marker="o", markersize=2,
                linewidth=1.0)
        if not ok.any():
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center",
                    va="center", fontsize="small")
        ax.set_title(name, fontsize="small")
        ax.set_xlabel("step", fontsize="small")
        ax.tick_params(labelsize="x-small")
    for ax in axes[len(columns):]:
        ax.set_visible(False)
    return fig


def thermo_section(folder: Path, dpi: int = REPORT_DPI) -> list[str]:
    out = ["<h2 id=\"thermo\">Thermo (thermo.csv)</h2>"]
    path = folder / THERMO_FILE
    if not path.exists():
        out.append(f"<p>No {THERMO_FILE} in this folder.</p>")
        return out
    try:
        table = read_csv_table(path)
    except (PlotDataError, OSError, UnicodeDecodeError) as err:
        out.append(f"<p class=\"warning\">{_e(THERMO_FILE)} cannot be read: {_e(err)}</p>")
        return out
    n = table.n_rows
    out.append(f"<p>{n} rows; columns: {_e(', '.join(table.header))}.</p>")
    if n:
        picks = [0, n - 1] if n > 1 else [0]
        rows = [[_e(f"{'first' if i == 0 else 'last'}")]
                + [_e(_format_value(float(table.columns[h][i]))) for h in table.header]
                for i in picks]
        out.append(_table(["row", *table.header], rows))
    fig = thermo_figure(table, dpi)
    if fig is not None:
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=dpi)
        out.append(f"<div class=\"figure\"><img alt=\"thermo curves\" "
                   f"src=\"{png_data_uri(buffer.getvalue())}\"></div>")
    return out


def short_label(run: RunData) -> str:
    """A legend label for a run alone on its page: "pentagons, mu = 0.4" (a
    sweep case's folder name, with every variable in it, would not fit)."""
    parts = [run.shape_name] if run.n_sides is not None else []
    if run.mu is not None:
        parts.append(f"$\\mu$ = {run.mu:g}")
    if parts:
        return ", ".join(parts)
    name = run.folder.resolve().name
    return name if len(name) <= 30 else name[:27] + "..."


def figures_sections(folder: Path, dpi: int = REPORT_DPI, names=None) -> tuple[list[str], list]:
    """The drawn figures (embedded PNGs, with their warnings) and the table of
    the skipped ones; returns (html lines, outcomes). ``names``: the figures
    to try (default: every registered one)."""
    try:
        runs = [RunData(folder)]
        runs[0].meta.setdefault("label", short_label(runs[0]))
    except PlotDataError as err:
        return [f"<h2 id=\"figures\">Figures</h2><p class=\"warning\">{_e(err)}</p>"], []
    outcomes = draw_every_figure(runs, names=names)
    drawn = [o for o in outcomes if o.drawn]
    skipped = [o for o in outcomes if not o.drawn]
    out = [f"<h2 id=\"figures\">Figures ({len(drawn)} drawn, {len(skipped)} skipped)</h2>"]
    for o in drawn:
        out.append(f"<div class=\"figure\" id=\"fig-{_e(o.name)}\"><h3>{_e(o.name)} "
                   f"&mdash; {_e(o.paper)}: {_e(o.summary)}</h3>")
        for text in o.warnings:
            out.append(f"<p class=\"warning\">warning: {_e(text)}</p>")
        out.append(f"<img alt=\"{_e(o.name)}\" src=\"{png_data_uri(o.png_bytes(dpi))}\">"
                   f"<p class=\"muted\"><code>python -m deckrun.plots {_e(o.name)} "
                   f"{_e(folder)} -o {_e(o.name)}.png</code></p></div>")
    out.append("<h2 id=\"skipped\">Figures skipped</h2>")
    if skipped:
        rows = [[f"<code>{_e(o.name)}</code>", _e(o.paper),
                 _e("needs a jamming reference" if o.needs_jamming else "missing data"),
                 _e(o.skipped)] for o in skipped]
        out.append(_table(["figure", "paper", "why", "details"], rows))
    else:
        out.append("<p>None: the run's data allow every figure.</p>")
    return out, outcomes


def files_section(folder: Path) -> list[str]:
    """What the folder holds, grouped (thermo, compute CSVs, dump series, checkpoints)."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and not p.name.startswith("."))
    groups: dict[str, list[Path]] = {}
    for p in files:
        kind = {".csv": "CSV (thermo, computes)", ".pvd": "dump series (.pvd)",
                ".vtu": "dump files", ".vtp": "dump files", ".restart": "checkpoints / restarts",
                ".json": "JSON", ".log": "logs", ".html": "pages", ".png": "images"}.get(
                    p.suffix, "other")
        groups.setdefault(kind, []).append(p)
    rows = []
    for kind, paths in groups.items():
        names = [str(p.relative_to(folder)) for p in paths]
        shown = ", ".join(names[:12]) + (f", ... ({len(names) - 12} more)" if len(names) > 12 else "")
        rows.append([_e(kind), _e(len(names)), _e(shown)])
    return ["<h2 id=\"files\">Files</h2>", _table(["kind", "count", "files"], rows)]


def run_report_html(folder, dpi: int = REPORT_DPI, names=None) -> tuple[str, list]:
    """The report page of one run folder as HTML text, and the figure outcomes
    (``names``: the figures to try, default all)."""
    folder = Path(folder)
    label = folder.resolve().name
    body = [f"<h1>Run {_e(label)}</h1>", f"<p class=\"muted\">{_e(folder.resolve())}</p>",
            "<p>Sections: <a href=\"#metadata\">metadata</a> &middot; <a href=\"#thermo\">"
            "thermo</a> &middot; <a href=\"#definitions\">definitions</a> &middot; "
            "<a href=\"#figures\">figures</a> &middot; <a href=\"#skipped\">skipped figures</a> "
            "&middot; <a href=\"#files\">files</a></p>"]
    body += metadata_section(folder)
    body += state_section(folder)
    body += thermo_section(folder, dpi)
    body += definitions_section(folder)
    figures, outcomes = figures_sections(folder, dpi, names)
    body += figures
    body += files_section(folder)
    return _page(f"deckrun run {label}", body), outcomes


def write_run_report(folder, path=None, dpi: int = REPORT_DPI, names=None) -> Path:
    """Write the report of run folder ``folder`` to ``path`` (default
    ``FOLDER/report.html``), atomically; returns the path. ``names``: the
    figures to try (default: every registered figure).

    PlotDataError when ``folder`` is no run folder (no thermo.csv nor run.json).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise PlotDataError(f"run folder '{folder}' does not exist")
    if not (folder / THERMO_FILE).exists() and not (folder / RUN_INFO_FILE).exists():
        raise PlotDataError(f"'{folder}' holds no {THERMO_FILE} nor {RUN_INFO_FILE}: not a run "
                            f"folder (nor a sweep folder with {SUMMARY_FILE})")
    text, _ = run_report_html(folder, dpi, names)
    path = Path(path) if path is not None else folder / REPORT_FILE
    with atomic_open(path) as handle:
        handle.write(text)
    return path


# ---------------------------------------------------------------- sweep index


def is_sweep_folder(folder) -> bool:
    """True for a ``deckrun sweep`` output folder (summary.csv or sweep.json)."""
    folder = Path(folder)
    return (folder / SUMMARY_FILE).exists() or (folder / SWEEP_FILE).exists()


def sweep_case_names(folder: Path) -> list[str]:
    """The cases of a sweep folder: sweep.json's, else summary.csv's, else the
    sub-folders holding a run.json or thermo.csv."""
    info = _read_json(folder / SWEEP_FILE)
    if isinstance(info, dict) and info.get("cases"):
        return [c["name"] for c in info["cases"] if isinstance(c, dict) and "name" in c]
    summary = folder / SUMMARY_FILE
    if summary.exists():
        with open(summary, newline="", encoding="utf-8") as handle:
            return [row["case"] for row in csv.DictReader(handle) if row.get("case")]
    return sorted(p.name for p in folder.iterdir()
                  if p.is_dir() and ((p / RUN_INFO_FILE).exists() or (p / THERMO_FILE).exists()))


def sweep_index_html(folder) -> str:
    """The index page of a sweep folder: its deck, the summary table, case links."""
    folder = Path(folder)
    info = _read_json(folder / SWEEP_FILE)
    body = [f"<h1>Sweep {_e(folder.resolve().name)}</h1>",
            f"<p class=\"muted\">{_e(folder.resolve())}</p>"]
    if isinstance(info, dict):
        body.append(f"<p>Deck <code>{_e(info.get('deck'))}</code>, started "
                    f"{_e(info.get('started'))}, {_e(len(info.get('cases', [])))} case(s).</p>")
    names = sweep_case_names(folder)
    summary = folder / SUMMARY_FILE
    body.append(f"<h2 id=\"summary\">Summary ({SUMMARY_FILE})</h2>")
    linked: set[str] = set()

    def case_link(name: str) -> str:
        # a case not run yet has no folder: its name, unlinked (no dead link)
        linked.add(name)
        if not (folder / name).is_dir():
            return _e(name)
        report = folder / name / REPORT_FILE
        # percent-encoded: a name with '#', '?', '%' or ':' stays a relative path
        href = urllib.parse.quote(name, safe="=,+")
        target = f"{href}/{REPORT_FILE}" if report.exists() else f"{href}/"
        return f"<a href=\"{_e(target)}\">{_e(name)}</a>"

    if summary.exists():
        with open(summary, newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            header = next(reader, [])
            rows = [r for r in reader if r]
        status_col = header.index("status") if "status" in header else None
        cells, classes = [], []
        for row in rows:
            cells.append([case_link(row[0]) if j == 0 else _e(_short(v))
                          for j, v in enumerate(row)])
            status = row[status_col] if status_col is not None and status_col < len(row) else ""
            classes.append({"failed": "failed", "not run": "notrun"}.get(status, ""))
        body.append(_table(header, cells, classes))
        body.append(f"<p><a href=\"{SUMMARY_FILE}\">{SUMMARY_FILE}</a></p>")
    else:
        body.append(f"<p>No {SUMMARY_FILE} yet (the sweep writes it at its end).</p>")
    rest = [n for n in names if n not in linked]
    if rest:
        body.append("<h2 id=\"cases\">Cases</h2><ul>"
                    + "".join(f"<li>{case_link(n)}</li>" for n in rest) + "</ul>")
    return _page(f"deckrun sweep {folder.resolve().name}", body)


def _short(value: str) -> str:
    """A long number in a summary cell (a thermo value) shortened to 6
    significant digits; short ones (variables as given, 1e-3) stay as written."""
    if len(value) <= 10:
        return value
    try:
        return f"{float(value):.6g}"
    except ValueError:
        return value


def write_sweep_index(folder, path=None) -> Path:
    """Write ``FOLDER/index.html`` (or ``path``) for a sweep folder, atomically."""
    folder = Path(folder)
    path = Path(path) if path is not None else folder / INDEX_FILE
    with atomic_open(path) as handle:
        handle.write(sweep_index_html(folder))
    return path


def write_sweep_report(folder, path=None, dpi: int = REPORT_DPI, stream=None,
                       names=None) -> Path:
    """Each case's report (cases with a run folder; figures ``names``, default
    all) and the sweep's index page; the reports' paths printed on ``stream``."""
    folder = Path(folder)
    for name in sweep_case_names(folder):
        case = folder / name
        if (case / THERMO_FILE).exists() or (case / RUN_INFO_FILE).exists():
            written = write_run_report(case, dpi=dpi, names=names)
            if stream is not None:
                print(written, file=stream)
    return write_sweep_index(folder, path)


def write_report(folder, path=None, dpi: int = REPORT_DPI, stream=None, names=None) -> Path:
    """A sweep folder's reports and index, or one run folder's report."""
    if is_sweep_folder(folder):
        return write_sweep_report(folder, path, dpi, stream, names)
    return write_run_report(folder, path, dpi, names)
