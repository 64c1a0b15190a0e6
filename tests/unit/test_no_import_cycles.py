"""No two deckrun modules import each other, directly or around a loop.

The import graph is read from the sources with ``ast``: every ``import``
and ``from ... import`` of a deckrun module, at module level and inside
functions alike (a function-level import is a cycle postponed, not one
removed), except those under ``if TYPE_CHECKING:`` (never run). Importing
``a.b.c`` also runs the ``__init__`` of ``a.b``, so an import reaches the
packages of the module it names too (not the importer's own packages,
which are loading already). A cycle is a strongly connected component of
that graph; the test names one loop through it, each edge with its line.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "deckrun"

#: cycles tolerated: a cycle all of whose modules lie in one of these scopes
#: (a package and its modules, or one module) passes, for the reason given
#: (none is)
TOLERATED: dict = {}


def _modules(root: Path, package: str) -> dict[str, Path]:
    """Module name -> source file, for every module of ``package`` under ``root``."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Every Import / ImportFrom node that can run (not under TYPE_CHECKING)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def import_graph(root: Path, package: str) -> dict[str, dict[str, int]]:
    """module -> {imported module: first line of such an import} over ``package``."""
    modules = _modules(root, package)

    def known(name: str) -> str | None:
        """The module ``name`` is, or the deepest package of it that is one."""
        parts = name.split(".")
        while parts:
            if ".".join(parts) in modules:
                return ".".join(parts)
            parts.pop()
        return None

    graph: dict[str, dict[str, int]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        is_package = path.name == "__init__.py"
        own = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 2)}
        edges: dict[str, int] = {}

        def add(target: str | None, line: int) -> None:
            if target is None:
                return
            parts = target.split(".")
            reached = [".".join(parts[:i]) for i in range(1, len(parts) + 1)]
            for mod in reached:                     # the packages run their __init__ first
                if mod in modules and mod not in own:
                    edges.setdefault(mod, line)

        for node in _imports(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(known(alias.name), node.lineno)
                continue
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                add(sub if sub in modules else known(source), node.lineno)
        edges.pop(name, None)
        graph[name] = edges
    return graph


def strongly_connected(graph: dict[str, dict[str, int]]) -> list[set[str]]:
    """The components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(component)
    return found


def one_loop(graph: dict[str, dict[str, int]], component: set[str]) -> str:
    """A loop through ``component``, as ``a (line N) -> b (line M) -> a``."""
    start = min(component)
    # breadth-first from start back to start inside the component: a shortest loop
    previous = {start: None}
    frontier = [start]
    end = None
    while frontier and end is None:
        nxt = []
        for node in frontier:
            for child in sorted(graph[node]):
                if child not in component:
                    continue
                if child == start:
                    end = node
                    break
                if child not in previous:
                    previous[child] = node
                    nxt.append(child)
            if end is not None:
                break
        frontier = nxt
    path = [end]
    while previous[path[-1]] is not None:
        path.append(previous[path[-1]])
    path.reverse()
    path.append(start)
    return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(path, path[1:])) + f" -> {start}"


def _tolerated(component: set[str]) -> bool:
    return any(all(any(m == p or m.startswith(p + ".") for p in scope) for m in component)
               for scope in TOLERATED)


def test_no_import_cycles():
    graph = import_graph(ROOT, PACKAGE)
    cycles = [one_loop(graph, c) for c in strongly_connected(graph) if not _tolerated(c)]
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_check_sees_module_and_function_level_cycles(tmp_path):
    pkg = tmp_path / "demo"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from demo.sub import c\n")
    (pkg / "a.py").write_text("from demo import b\n")
    (pkg / "b.py").write_text("def f():\n    from demo.a import thing\n")
    (pkg / "sub" / "c.py").write_text("from typing import TYPE_CHECKING\n"
                                      "if TYPE_CHECKING:\n    from demo import a\n")
    (pkg / "d.py").write_text("from .sub.c import x\n")        # runs sub/__init__ too
    (pkg / "e.py").write_text("import demo.d\n")
    graph = import_graph(tmp_path, "demo")
    assert graph["demo.b"] == {"demo.a": 2}
    assert "demo.a" not in graph["demo.sub.c"]                  # TYPE_CHECKING only
    assert set(graph["demo.d"]) == {"demo.sub", "demo.sub.c"}
    components = strongly_connected(graph)
    assert components == [{"demo.a", "demo.b"}]
    assert one_loop(graph, components[0]) == "demo.a (line 1) -> demo.b (line 2) -> demo.a"


def test_tolerated_cycles_are_explained():
    assert all(reason for reason in TOLERATED.values())
