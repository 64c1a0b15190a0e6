"""The README's set-up lines are CI's: ``.ci/run`` runs, word for word, the
lines between README.md's ``<!-- setup -->`` and ``<!-- /setup -->`` markers
(the install line, then the test command; ``--print`` shows them and is
compared with the README here), so the two cannot drift apart; and the
install line installs every package the tests and deckrun import.

The shell side is tested by sourcing ``.ci/run`` (it defines its functions
and runs nothing when sourced) on small READMEs, with ``pytest`` a shell
function: no virtual environment, no install, a fraction of a second each.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
CI_SCRIPT = ROOT / ".ci" / "run"
README = ROOT / "README.md"
BEGIN, END = "<!-- setup", "<!-- /setup -->"
#: the folders whose imports the test command needs: the tests and the package
IMPORTING_TREES = ("tests", "deckrun")
INSTALL_LINE = re.compile(r"^pip install (?:-e )?['\"]?\.(?:\[(?P<extras>[^\]]*)\])?['\"]?(?:\s|$)")


def readme_setup_lines(text: str) -> list[str]:
    """The command lines of the set-up block (inside its fence, no blank lines)."""
    lines = text.splitlines()
    begins = [k for k, line in enumerate(lines) if line.startswith(BEGIN)]
    ends = [k for k, line in enumerate(lines) if line.startswith(END)]
    assert len(begins) == len(ends) == 1 and begins[0] < ends[0], \
        f"README.md needs one '{BEGIN} ... -->' line and one '{END}' line around its set-up block"
    return [line for line in lines[begins[0] + 1:ends[0]]
            if line.strip() and not line.startswith("```")]


def command(line: str) -> str:
    """A set-up line without its comment."""
    return line.split("#", 1)[0].strip()


def run_setup_of(tmp_path: Path, readme_text: str, pytest_status: int = 0
                 ) -> subprocess.CompletedProcess:
    """.ci/run's run_setup_lines on README.md = ``readme_text`` in ``tmp_path``,
    with ``pytest`` a shell function exiting ``pytest_status``; the last line
    of stdout is ``status N``, N what run_setup_lines returned."""
    (tmp_path / "README.md").write_text(readme_text)
    script = (f'pytest() {{ echo "pytest ran: $*"; return {pytest_status}; }}\n'
              f'source "{CI_SCRIPT}"\n'
              'status=0; run_setup_lines "$(setup_lines README.md)" || status=$?; '
              'echo "status $status"\n')
    return subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=60)


def block(*lines: str) -> str:
    return "# x\n\n<!-- setup: run by CI -->\n```\n" + "\n".join(lines) + "\n```\n<!-- /setup -->\n"


def test_ci_prints_exactly_the_readme_setup_lines():
    printed = subprocess.run(["bash", str(CI_SCRIPT), "--print"], capture_output=True,
                             text=True, stdin=subprocess.DEVNULL, timeout=60, check=True)
    lines = readme_setup_lines(README.read_text(encoding="utf-8"))
    assert printed.stdout.splitlines() == lines


def test_the_setup_installs_the_checkout_then_runs_pytest():
    lines = [command(line) for line in readme_setup_lines(README.read_text(encoding="utf-8"))]
    assert INSTALL_LINE.match(lines[0]), f"first set-up line installs the checkout: {lines[0]!r}"
    assert lines[-1].split()[0] == "pytest", f"last set-up line is the test command: {lines[-1]!r}"


def test_ci_runs_the_lines_in_order_and_stops_at_a_failure(tmp_path):
    ran = run_setup_of(tmp_path, block("echo installed  # a comment", "pytest -q"))
    assert ran.stdout.splitlines()[-1] == "status 0", ran.stderr
    assert "installed\n" in ran.stdout and "pytest ran: -q" in ran.stdout
    assert "ci: $ echo installed  # a comment" in ran.stdout

    ran = run_setup_of(tmp_path, block("echo installed", "(exit 3)", "pytest"))
    assert ran.stdout.splitlines()[-1] == "status 3"
    assert "pytest ran" not in ran.stdout and "ci: failed (exit 3): (exit 3)" in ran.stderr


def test_pytest_collecting_no_test_fails_the_ci(tmp_path):
    ran = run_setup_of(tmp_path, block("echo installed", "pytest"), pytest_status=5)
    assert ran.stdout.splitlines()[-1] == "status 5"
    assert "pytest collected no test (exit 5)" in ran.stderr


def test_a_readme_without_a_setup_block_fails_the_ci(tmp_path):
    ran = run_setup_of(tmp_path, "# deckrun\n\n```\npytest\n```\n")
    assert ran.stdout.splitlines()[-1] == "status 2"
    assert "has no set-up block" in ran.stderr and "pytest ran" not in ran.stdout


# ------------------------------------------------ what the install line installs


def imported_packages(tree: Path, skip_optional: bool) -> dict[str, Path]:
    """{top-level module: first file importing it} of the third-party imports
    under ``tree`` (the standard library, deckrun and the tests' own modules
    left out); ``skip_optional``: leave out imports under ``try: ... except
    ImportError``."""
    local = {p.stem for p in (ROOT / "tests").rglob("*.py")} | {"deckrun"}
    found: dict[str, Path] = {}
    for path in sorted(tree.rglob("*.py")):
        syntax = ast.parse(path.read_text(encoding="utf-8"))
        optional = set()
        if skip_optional:
            for node in ast.walk(syntax):
                if isinstance(node, ast.Try) and any(_catches_import_error(h) for h in node.handlers):
                    optional |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
        for node in ast.walk(syntax):
            if id(node) in optional:
                continue
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in (n.split(".")[0] for n in names):
                if name not in sys.stdlib_module_names and name not in local:
                    found.setdefault(name, path)
    return found


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(k, ast.Name) and k.id in ("ImportError", "ModuleNotFoundError")
               for k in kinds)


def installed_by(requirements: list[str]) -> set[str]:
    """The distributions (canonical names) that installing ``requirements``
    brings, following the installed packages' own requirements and extras."""
    seen: set[tuple[str, frozenset]] = set()
    todo = [Requirement(r) for r in requirements]
    while todo:
        req = todo.pop()
        key = (canonicalize_name(req.name), frozenset(req.extras))
        if key in seen or (req.marker is not None and not req.marker.evaluate({"extra": ""})):
            continue
        seen.add(key)
        try:
            sub_requirements = importlib.metadata.requires(req.name) or []
        except importlib.metadata.PackageNotFoundError:
            continue
        for text in sub_requirements:
            sub = Requirement(text)
            extras = req.extras or {""}
            if sub.marker is None or any(sub.marker.evaluate({"extra": e}) for e in extras):
                sub.marker = None
                todo.append(sub)
    return {name for name, _ in seen}


def test_the_install_line_installs_what_the_tests_and_deckrun_import():
    line = command(readme_setup_lines(README.read_text(encoding="utf-8"))[0])
    extras = [e.strip() for e in (INSTALL_LINE.match(line)["extras"] or "").split(",") if e.strip()]
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    optional = project.get("optional-dependencies", {})
    assert set(extras) <= set(optional), f"{line!r} names an extra pyproject.toml lacks"
    requirements = list(project["dependencies"]) + [r for e in extras for r in optional[e]]
    installed = installed_by(requirements)
    providers = importlib.metadata.packages_distributions()
    missing = []
    for tree in IMPORTING_TREES:
        # deckrun's optional imports (guarded by except ImportError) are its own choice;
        # a test's guarded import would only turn into a skip, so the tests' count too
        for module, path in imported_packages(ROOT / tree, skip_optional=tree == "deckrun").items():
            dists = {canonicalize_name(d) for d in providers.get(module, [])}
            if not dists & installed:
                missing.append(f"{path.relative_to(ROOT)} imports {module} "
                               f"({', '.join(sorted(dists)) or 'not installed here'})")
    assert not missing, (f"{line!r} does not install what the tests need; add each to "
                         f"pyproject.toml's dependencies or test extra:\n" + "\n".join(missing))


def test_the_import_check_sees_a_missing_package(tmp_path):
    (tmp_path / "test_x.py").write_text(
        "import numpy\nimport not_a_package_anywhere\ntry:\n    import also_missing\n"
        "except ImportError:\n    pass\n")
    assert set(imported_packages(tmp_path, skip_optional=True)) == {"numpy",
                                                                    "not_a_package_anywhere"}
    assert "also_missing" in imported_packages(tmp_path, skip_optional=False)
    assert "numpy" in installed_by(["numpy>=1"]) and "scipy" not in installed_by(["numpy"])
    assert "distributed" in installed_by(["dask[distributed]"])
