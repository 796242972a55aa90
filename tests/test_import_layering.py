"""The ``harness`` and ``runners`` packages import each other without cycles, at import time and in function bodies.

The graph is built from the source with ``ast``: every import a module runs when it is imported (module body,
class bodies, ``if``/``try``/``with`` blocks), and, in the full graph the cycle test checks, the imports in its
function bodies too (a lazy import is still a dependency); never ``if TYPE_CHECKING:`` blocks. Importing ``a.b.c``
also runs the ``__init__`` of ``a`` and ``a.b``, so those packages are edges too, except the packages the importing
module itself lives in (a package's ``__init__`` importing its own submodules is not a cycle). The core's one
import of the registry (``harness.run.systems`` -> ``runners.registry``, in a function) is an edge like any other:
the runners import only modules below it.
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pytest

from tests._imports import from_module

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "runners")


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of PACKAGES (a package is named by its __init__)."""
    mods: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = path
    return mods


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(body: list[ast.stmt], function_bodies: bool = False) -> list[ast.Import | ast.ImportFrom]:
    """The import statements that run when a module with this body is imported; with ``function_bodies``, also
    those of its functions and methods (at any depth). Never those under ``if TYPE_CHECKING:``."""
    found: list[ast.Import | ast.ImportFrom] = []
    stack = list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            if function_bodies:
                stack.extend(node.body)
        elif isinstance(node, ast.If):
            stack.extend(node.orelse)
            if not _is_type_checking(node.test):
                stack.extend(node.body)
        elif isinstance(node, ast.ClassDef | ast.With | ast.For | ast.While):
            stack.extend(node.body)
        elif isinstance(node, ast.Try):
            stack.extend(node.body + node.orelse + node.finalbody)
            for handler in node.handlers:
                stack.extend(handler.body)
    return found


def _targets(module: str, is_package: bool, node: ast.Import | ast.ImportFrom, mods: dict[str, Path]) -> set[str]:
    """The project modules an import statement of ``module`` names (before adding their parent packages)."""

    def known(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    names: list[str] = []
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    else:
        source = from_module(node, module, is_package)
        for alias in node.names:
            sub = f"{source}.{alias.name}"
            names.append(sub if sub in mods else source)
    return {m for m in (known(n) for n in names) if m is not None}


def import_graph(function_bodies: bool = False) -> dict[str, set[str]]:
    """Module -> the project modules (and their parent packages) it imports at import time (with
    ``function_bodies``: or when one of its functions runs)."""
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for module, path in mods.items():
        is_package = path.name == "__init__.py"
        own_packages = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1)}
        deps: set[str] = set()
        for node in _import_nodes(ast.parse(path.read_text(), filename=str(path)).body, function_bodies):
            for target in _targets(module, is_package, node, mods):
                deps.add(target)
                parts = target.split(".")
                deps.update(p for p in (".".join(parts[:i]) for i in range(1, len(parts))) if p in mods)
        graph[module] = deps - own_packages - {module}
    return graph


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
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
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    components.append(sorted(component))
    return components


def one_cycle(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest import cycle through the first module of ``component`` (start repeated at the end)."""
    start, members = component[0], set(component)
    parent: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for child in sorted(graph[node] & members):
            if child == start:
                path = [node]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if child not in parent:
                parent[child] = node
                queue.append(child)
    raise AssertionError(f"{component} is not a cycle")


def test_graph_sees_known_edges() -> None:
    graph = import_graph()
    assert "harness.catalog.named" in graph["harness.catalog.prepare"]
    assert "harness.datasets" in graph["harness.synth.embedded"]  # a parent package's __init__ runs too
    assert "harness.datasets" not in graph["harness.datasets.catalog_forest"]  # ... but not the importer's own package
    assert "harness.synth" not in graph["harness.catalog.named"]  # the synthetic generator is imported lazily
    full = import_graph(function_bodies=True)
    assert graph.keys() == full.keys() and all(graph[m] <= full[m] for m in graph)
    assert "harness.synth" in full["harness.catalog.named"]  # ... which the full graph follows
    assert "runners.registry" in full["harness.run.systems"]  # the core's one entry into the registry, in a function
    assert "runners.registry" not in graph["harness.run.systems"]
    assert full["harness.run"] == set()  # every adapter and backend runs this __init__: the API sits above them
    assert "harness.run.api" not in set().union(*(full[m] for m in full if m.startswith("harness.run.")))


def test_function_bodies_are_followed_but_not_type_checking_blocks() -> None:
    source = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import harness.errors\n"
        "def f():\n    import harness.settings\n"
        "    if TYPE_CHECKING:\n        import harness.progress\n"
        "class C:\n    def m(self):\n        def inner():\n            from harness import filelock\n"
    )
    body = ast.parse(source).body
    names = {getattr(n, "module", None) or n.names[0].name for n in _import_nodes(body, function_bodies=True)}
    assert names == {"typing", "harness.settings", "harness"}
    assert {getattr(n, "module", None) for n in _import_nodes(body)} == {"typing"}


def test_cycle_detection_reports_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}
    components = strongly_connected(graph)
    assert components == [["a", "b", "c"]]
    assert one_cycle(graph, components[0]) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycles(package: str) -> None:
    graph = import_graph(function_bodies=True)
    components = [c for c in strongly_connected(graph) if any(m.split(".")[0] == package for m in c)]
    report = [f"{' -> '.join(one_cycle(graph, c))}  (tangle of {len(c)}: {', '.join(c)})" for c in components]
    assert not report, "import cycles:\n" + "\n".join(report)


def folder_of(module: str) -> str:
    """The folder a module counts in for the folder graph: a sub-package of ``harness.experiments`` (a module of
    its own there is its own folder), else a top-level package of ``harness`` (a module of its own: its own folder),
    else ``runners``."""
    parts = module.split(".")
    depth = 3 if parts[:2] == ["harness", "experiments"] else 2
    return ".".join(parts[:depth]) if parts[0] == "harness" else parts[0]


def folder_graph() -> dict[str, set[str]]:
    """Folder -> the folders its modules import (the full graph, function bodies included)."""
    folders: dict[str, set[str]] = {}
    for module, deps in import_graph(function_bodies=True).items():
        folders.setdefault(folder_of(module), set()).update(folder_of(d) for d in deps)
    return {f: deps - {f} for f, deps in folders.items()}


def test_folder_of() -> None:
    assert folder_of("harness.experiments.study.build") == "harness.experiments.study"
    assert folder_of("harness.experiments.config") == "harness.experiments.config"
    assert folder_of("harness.stats.pairtest") == "harness.stats"
    assert folder_of("harness.experiments") == "harness.experiments"
    assert folder_of("harness.run.contract") == "harness.run"
    assert folder_of("runners.registry") == "runners"


def test_no_cycles_between_experiment_folders() -> None:
    """The report imports the study, never the reverse; what both use lives below both."""
    graph = {f: {d for d in deps if d.startswith("harness.experiments")}
             for f, deps in folder_graph().items() if f.startswith("harness.experiments")}
    components = strongly_connected(graph)
    assert not components, f"cycles between folders: {[one_cycle(graph, c) for c in components]}"
    assert "harness.experiments.study" in graph["harness.experiments.report"]


def test_no_cycles_between_folders() -> None:
    """No two folders import each other, directly or round a circle (function bodies included), but for the core's
    one deliberate entry into the registry (``harness.run.systems`` -> ``runners.registry``)."""
    graph = folder_graph()
    assert "runners" in graph["harness.run"] and "harness.run" in graph["runners"]
    graph["harness.run"] = graph["harness.run"] - {"runners"}
    components = strongly_connected(graph)
    assert not components, f"cycles between folders: {[one_cycle(graph, c) for c in components]}"
    assert "harness.synth" in graph["harness.catalog"] and "harness.datasets" in graph["harness.synth"]
    assert "harness.run" in graph["harness.images"]  # image building reads the registry, above the run contract
