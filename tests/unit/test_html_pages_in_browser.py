"""The report pages in a real browser: a run's ``report.html`` (written by
``python -m deckrun.plots report RUN_DIR``) and a sweep's ``index.html`` with
the case pages it links, opened from disk in headless Chromium (Debian's
``chromium`` and ``chromium-driver``, driven by selenium). On every page,
every ``<img>`` has loaded (``naturalWidth > 0``) and every ``<a href>``
resolves: an anchor to an element of its page, or a file or folder that
exists (an anchor into another page: an element of that page).

The run and sweep folders are synthetic (test_plots.make_run, as
tests/unit/test_plots_report.py makes them), their figures at 30 dpi: the
module takes about 15 s, most of it drawing the run's eleven figures. Where selenium, Chromium or ChromeDriver
is missing, or the browser does not start, the tests skip and say which.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import pytest

from deckrun.plots.__main__ import main
from deckrun.plots.report import INDEX_FILE, REPORT_FILE, write_sweep_report
from test_plots import make_run

#: the figures the run's page draws from make_run's data (test_plots_report)
RUN_FIGURES = {"thermo curves", "phi_pe", "bulk_modulus", "rearrangement", "circularity",
               "coordination", "connectivity", "force_pdf", "gamma", "particle_stress",
               "local_strain"}
INSTALL_HINT = "apt-get install chromium chromium-driver"
PAGE_LOAD_TIMEOUT_S = 30

#: per <img>: what it shows and whether it loaded; per <a href>: the
#: attribute as written and the URL the browser resolved it to
PAGE_CONTENT_JS = """
return {
  images: Array.from(document.images).map(img => ({
      alt: img.alt, src: img.src.slice(0, 60), complete: img.complete,
      width: img.naturalWidth})),
  links: Array.from(document.querySelectorAll('a[href]')).map(a => ({
      text: a.textContent.trim(), href: a.getAttribute('href'), url: a.href})),
};
"""
HAS_ANCHOR_JS = """
const name = arguments[0];
return document.getElementById(name) !== null
    || document.getElementsByName(name).length > 0;
"""


def _executable(names, variable):
    """The first of ``names`` on PATH, or the path in environment ``variable``."""
    given = os.environ.get(variable)
    if given:
        return given if os.access(given, os.X_OK) else None
    return next((found for found in map(shutil.which, names) if found), None)


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium under selenium, shared by the module's tests."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install -e '.[test]')")
    chromium = _executable(["chromium", "chromium-browser", "google-chrome"], "CHROMIUM")
    if chromium is None:
        pytest.skip(f"no Chromium on PATH nor in $CHROMIUM ({INSTALL_HINT})")
    driver_path = _executable(["chromedriver"], "CHROMEDRIVER")
    if driver_path is None:
        pytest.skip(f"no chromedriver on PATH nor in $CHROMEDRIVER ({INSTALL_HINT})")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    # --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start;
    # the pages are local files written by the test itself
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                 "--window-size=1300,900", "--allow-file-access-from-files"):
        options.add_argument(flag)
    try:
        # an explicit driver path: selenium does not try to download one
        driver = webdriver.Chrome(options=options, service=Service(executable_path=driver_path))
    except Exception as exc:                 # a browser that cannot start: say why
        first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        pytest.skip(f"Chromium ({chromium}) with {driver_path} did not start: {first_line}")
    driver.set_page_load_timeout(PAGE_LOAD_TIMEOUT_S)
    yield driver
    driver.quit()


def local_path(url: str) -> Path | None:
    """The file a ``file://`` URL names (no fragment), else None."""
    parsed = urlparse(url)
    return Path(unquote(parsed.path)) if parsed.scheme == "file" else None


def has_anchor(driver, name: str) -> bool:
    return bool(driver.execute_script(HAS_ANCHOR_JS, name))


def check_page(driver, page: Path) -> tuple[list[str], list[Path]]:
    """Open ``page`` in the browser; the problems found (one line each: an
    image that did not load, a link that does not resolve) and the pages it
    links (local .html files)."""
    driver.get(page.resolve().as_uri())
    content = driver.execute_script(PAGE_CONTENT_JS)
    problems = [f"{page.name}: image {img['alt']!r} ({img['src']}...) did not load"
                for img in content["images"] if not (img["complete"] and img["width"] > 0)]
    here = urldefrag(driver.current_url).url
    linked, other_page_anchors = [], []
    for link in content["links"]:
        what = f"{page.name}: link {link['text']!r} -> {link['href']!r}"
        target, fragment = urldefrag(link["url"])
        if target == here:
            if fragment and not has_anchor(driver, unquote(fragment)):
                problems.append(f"{what}: no element with id or name {fragment!r} in the page")
            continue
        path = local_path(target)
        if path is None:
            problems.append(f"{what}: not a local file (the page must work offline)")
        elif not path.exists():
            problems.append(f"{what}: {path} does not exist")
        elif path.suffix == ".html":
            linked.append(path)
            if fragment:
                other_page_anchors.append((what, path, unquote(fragment)))
    for what, path, fragment in other_page_anchors:
        driver.get(path.as_uri())
        if not has_anchor(driver, fragment):
            problems.append(f"{what}: no element with id or name {fragment!r} in {path.name}")
    return problems, linked


def check_pages(driver, start: Path) -> tuple[list[str], list[Path]]:
    """check_page on ``start`` and every local page reachable from it by links;
    (all problems, the pages opened in order)."""
    problems, opened, queue = [], [], [start.resolve()]
    while queue:
        page = queue.pop(0)
        if page in opened:
            continue
        opened.append(page)
        found, linked = check_page(driver, page)
        problems += found
        queue += [p for p in linked if p not in opened]
    return problems, opened


def images_shown(driver, page: Path) -> list[str]:
    """The alt texts of ``page``'s images that the browser shows (loaded, laid out)."""
    driver.get(page.resolve().as_uri())
    return driver.execute_script(
        "return Array.from(document.images)"
        ".filter(i => i.complete && i.naturalWidth > 0 && i.getBoundingClientRect().width > 0)"
        ".map(i => i.alt);")


@pytest.fixture(scope="module")
def run_report(tmp_path_factory):
    """The page ``python -m deckrun.plots report RUN_DIR`` wrote for a
    synthetic pentagon run with every table compute (every figure but the
    two that need VTK dumps; about 5 s at 30 dpi)."""
    folder = tmp_path_factory.mktemp("browser") / "pent_mu04"
    folder.mkdir()
    make_run(folder, 0.4, 5, n_rows=12, table_every=4, sd_summary=True)
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["report", str(folder), "--dpi", "30"]) == 0
    return folder / REPORT_FILE


@pytest.fixture(scope="module")
def sweep_index(tmp_path_factory):
    """A sweep folder as ``deckrun sweep`` leaves it after a stop: two cases
    done, one failed with its folder but no thermo rows, one not run (no
    folder); the case reports and index.html written by write_sweep_report."""
    root = tmp_path_factory.mktemp("browser") / "sweep"
    for k, mu in enumerate(("0", "0.4")):
        case = root / f"mu={mu}"
        case.mkdir(parents=True)
        make_run(case, float(mu), 5, seed=k, n_rows=12, table_every=4)
    failed = root / "mu=0.8"
    failed.mkdir()
    (failed / "failed.json").write_text(json.dumps({"case": "mu=0.8", "status": "failed"}))
    cases = {"mu=0": "0", "mu=0.4": "0.4", "mu=0.8": "0.8", "mu=1.6": "1.6"}
    (root / "sweep.json").write_text(json.dumps(
        {"deck": "/decks/in.study", "started": "now",
         "cases": [{"name": n, "variables": {"mu": v}} for n, v in cases.items()]}))
    with open(root / "summary.csv", "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["case", "mu", "status", "phi", "error"])
        out.writerows([["mu=0", "0", "done", "0.91", ""], ["mu=0.4", "0.4", "done", "0.9", ""],
                       ["mu=0.8", "0.8", "failed", "", "overlap"],
                       ["mu=1.6", "1.6", "not run", "", ""]])
    assert write_sweep_report(root, dpi=30, names=["gamma"]) == root / INDEX_FILE
    return root / INDEX_FILE


def test_run_report_images_load_and_links_resolve(browser, run_report):
    problems, opened = check_pages(browser, run_report)
    assert problems == [], "\n".join(problems)
    assert opened == [run_report.resolve()]
    shown = images_shown(browser, run_report)
    assert sorted(shown) == sorted(RUN_FIGURES), shown


def test_sweep_index_and_case_pages_load_and_links_resolve(browser, sweep_index):
    problems, opened = check_pages(browser, sweep_index)
    assert problems == [], "\n".join(problems)
    root = sweep_index.parent.resolve()
    # the index, then each case page it links (the failed case: its folder)
    assert opened == [root / INDEX_FILE, root / "mu=0" / REPORT_FILE,
                      root / "mu=0.4" / REPORT_FILE]
    assert set(images_shown(browser, root / "mu=0" / REPORT_FILE)) == {"thermo curves", "gamma"}


def test_a_broken_image_and_broken_links_are_reported(browser, tmp_path):
    """The checks themselves: a page with one image that cannot load, a link
    to a missing file, one to a missing anchor and one off the machine."""
    (tmp_path / "there.html").write_text('<p id="top">here</p>')
    page = tmp_path / "page.html"
    page.write_text(
        '<!DOCTYPE html><html><body><h1 id="top">t</h1>'
        '<img alt="gone" src="gone.png"><img alt="empty" src="data:image/png;base64,">'
        '<a href="#top">ok</a> <a href="there.html#top">ok too</a> <a href="./">folder</a>'
        '<a href="missing.html">m</a> <a href="#nowhere">n</a> <a href="there.html#x">x</a>'
        '<a href="https://example.org/">e</a></body></html>')
    problems, opened = check_pages(browser, page)
    assert opened == [page.resolve(), (tmp_path / "there.html").resolve()]
    text = "\n".join(problems)
    assert len(problems) == 6, text
    assert "image 'gone'" in text and "image 'empty'" in text
    assert "missing.html does not exist" in text
    assert "'#nowhere'" in text and "'nowhere' in the page" in text
    assert "'x' in there.html" in text and "not a local file" in text
