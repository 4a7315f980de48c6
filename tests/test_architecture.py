"""The house rules (docs/design.md), read from the source: no import cycle, no module over 400
lines, companion never imports simbridge, inside simbridge only the harness imports companion,
the lockstep runner reaches nothing of companion, redline_mavlink (what both share) imports
neither, and no class is split across modules by inheritance.

Every module of companion/ and simbridge/ is parsed with ast. An import anywhere in a module
counts (module level, inside functions, under ``if TYPE_CHECKING:``): each ties the modules
together for a reader. ``from pkg import name`` counts as an import of ``pkg.name`` when that is
a module, else of ``pkg``.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from collections.abc import Iterable
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("companion", "simbridge", "redline_mavlink")
MAX_LINES = 400

Graph = dict[str, set[str]]


def module_files(root: Path, packages: Iterable[str] = PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of ``packages`` under ``root``."""
    modules = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            modules[name] = path
    return modules


def _imported(node: ast.Import | ast.ImportFrom, module: str, is_package: bool,
              known: set[str]) -> list[str]:
    """The modules an import statement names (resolved against ``known``)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    if node.level:  # relative: from the module's package, up level - 1 more
        package = module if is_package else module.rpartition(".")[0]
        for _ in range(node.level - 1):
            package = package.rpartition(".")[0]
        base = f"{package}.{base}" if base else package
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]


def import_graph(modules: dict[str, Path]) -> Graph:
    """Module -> the modules of ``modules`` it imports (a submodule named by an import that is
    not one counts as its nearest known package)."""
    known = set(modules)
    graph: Graph = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        edges = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                for target in _imported(node, name, path.name == "__init__.py", known):
                    while target and target not in known:
                        target = target.rpartition(".")[0]
                    if target and target != name:
                        edges.add(target)
        graph[name] = edges
    return graph


def cycles(graph: Graph) -> list[tuple[list[str], list[str]]]:
    """For each strongly connected component of more than one module (Tarjan): a cycle through
    it, and the component's other modules."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[tuple[list[str], list[str]]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                cycle = _cycle_in(graph, component)
                found.append((cycle, sorted(component - set(cycle))))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _cycle_in(graph: Graph, component: set[str]) -> list[str]:
    """A shortest cycle from the component's first module back to it, inside the component."""
    start = min(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & component):
                if w == start:
                    return [*paths[v], start]
                if w not in paths:
                    paths[w] = [*paths[v], w]
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle in {component}")  # a component always has one


def reachable(graph: Graph, start: Iterable[str]) -> dict[str, list[str]]:
    """Every module reachable from ``start``, with one import path to it."""
    paths = {s: [s] for s in start}
    frontier = list(paths)
    while frontier:
        v = frontier.pop()
        for w in sorted(graph[v]):
            if w not in paths:
                paths[w] = [*paths[v], w]
                frontier.append(w)
    return paths


def _in(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


MODULES = module_files(REPO)
GRAPH = import_graph(MODULES)


def test_the_graph_sees_every_kind_of_import(tmp_path: Path) -> None:
    files = {
        "p/__init__.py": "from p import b\n",
        "p/a.py": "from . import b\nfrom .sub import thing\n",
        "p/b.py": "def f():\n    import p.sub.c\n",
        "p/sub/__init__.py": "thing = 1\n",
        "p/sub/c.py": "from ..a import x\nimport os\nfrom p.sub.c import y\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    graph = import_graph(module_files(tmp_path, ["p"]))
    assert graph == {"p": {"p.b"}, "p.a": {"p.b", "p.sub"}, "p.b": {"p.sub.c"},
                     "p.sub": set(), "p.sub.c": {"p.a"}}
    assert cycles(graph) == [(["p.a", "p.b", "p.sub.c", "p.a"], [])]
    graph["p.b"].add("p.a")  # a shorter cycle, and p.sub.c still tangled with it
    assert cycles(graph) == [(["p.a", "p.b", "p.a"], ["p.sub.c"])]


def test_no_import_cycle() -> None:
    found = cycles(GRAPH)
    lines = [" -> ".join(cycle) + (f" (tangled with {', '.join(rest)})" if rest else "")
             for cycle, rest in found]
    assert not found, "import cycles:\n" + "\n".join(lines)


def test_no_module_over_400_lines() -> None:
    sizes = {name: len(path.read_text(encoding="utf-8").splitlines())
             for name, path in MODULES.items()}
    over = {name: n for name, n in sorted(sizes.items()) if n > MAX_LINES}
    assert not over, f"modules over {MAX_LINES} lines: {over}"


def test_companion_never_imports_simbridge() -> None:
    wrong = {m: sorted(t for t in GRAPH[m] if _in(t, "simbridge"))
             for m in GRAPH if _in(m, "companion")}
    assert not {m: t for m, t in wrong.items() if t}


def test_the_shared_mavlink_package_imports_neither_side() -> None:
    wrong = {m: sorted(t for t in GRAPH[m] if _in(t, "companion") or _in(t, "simbridge"))
             for m in GRAPH if _in(m, "redline_mavlink")}
    assert not {m: t for m, t in wrong.items() if t}


def test_inside_simbridge_only_the_harness_imports_companion() -> None:
    wrong = {m: sorted(t for t in GRAPH[m] if _in(t, "companion"))
             for m in GRAPH if _in(m, "simbridge") and not _in(m, "simbridge.harness")}
    assert not {m: t for m, t in wrong.items() if t}


@pytest.mark.parametrize("package", ["simbridge.lockstep"])
def test_the_lockstep_runner_reaches_nothing_of_companion(package: str) -> None:
    paths = reachable(GRAPH, [m for m in GRAPH if _in(m, package)])
    wrong = [" -> ".join(p) for m, p in sorted(paths.items()) if _in(m, "companion")]
    assert not wrong, "imports reaching companion:\n" + "\n".join(wrong)


def _stateless_base(base: type) -> bool:
    """A base a class in another module may extend: an exception, a Protocol, or an abstract
    interface that holds no state of its own (no ``__init__``)."""
    return (issubclass(base, BaseException) or bool(getattr(base, "_is_protocol", False))
            or (inspect.isabstract(base) and "__init__" not in vars(base)))


def test_no_class_is_split_across_modules_by_inheritance() -> None:
    """A class extends a concrete, state-holding class only within its own module: a part that
    needs another's state holds it (composition) instead."""
    splits = []
    for name in MODULES:
        if name.endswith(".__main__"):  # runs its command when imported
            continue
        module = importlib.import_module(name)
        for cls in vars(module).values():
            if not (inspect.isclass(cls) and cls.__module__ == name):
                continue
            for base in cls.__bases__:
                owner = base.__module__
                if (owner != name and owner.split(".")[0] in PACKAGES
                        and not _stateless_base(base)):
                    splits.append(f"{name}.{cls.__name__}({owner}.{base.__name__})")
    assert not splits, f"classes split across modules by inheritance: {splits}"
