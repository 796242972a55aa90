"""Every function of the ``harness`` and ``runners`` packages is at most :data:`MAX_FUNCTION_LINES` lines long
(counted with ``ast`` from its ``def`` line to its last line: the docstring counts, decorators do not), and no module of
``harness/experiments`` is over :data:`MAX_EXPERIMENT_MODULE_LINES` lines."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "runners")
MAX_FUNCTION_LINES = 80


def long_functions(source: str, max_lines: int = MAX_FUNCTION_LINES) -> list[tuple[str, int, int]]:
    """(qualified name, first line, length in lines) of each function in ``source`` longer than ``max_lines``."""
    found: list[tuple[str, int, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                length = (child.end_lineno or child.lineno) - child.lineno + 1
                if length > max_lines:
                    found.append((prefix + child.name, child.lineno, length))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def test_long_functions_finds_a_long_nested_function_and_passes_a_short_one() -> None:
    body = "\n".join(f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    source = f"class A:\n    def long(self):\n{body}\n\n\ndef short():\n    return 1\n"
    assert long_functions(source) == [("A.long", 2, MAX_FUNCTION_LINES + 1)]
    assert long_functions(source, MAX_FUNCTION_LINES + 1) == []


def test_every_function_is_at_most_80_lines() -> None:
    files = [path for pkg in PACKAGES for path in sorted((ROOT / pkg).rglob("*.py"))]
    assert files
    too_long = [f"{path.relative_to(ROOT)}:{line} {name} ({length} lines)"
                for path in files for name, line, length in long_functions(path.read_text())]  # fmt: skip
    assert not too_long, f"functions over {MAX_FUNCTION_LINES} lines (split them): " + "; ".join(too_long)


#: A module of the experiments package (sweeps, reports, the study, the failure map, nightly) is at most this long.
MAX_EXPERIMENT_MODULE_LINES = 600


def test_no_experiments_module_is_over_600_lines() -> None:
    files = sorted((ROOT / "harness" / "experiments").rglob("*.py"))
    assert len(files) > 20  # the package's sub-packages are there
    too_long = [f"{p.relative_to(ROOT)} ({n} lines)" for p in files
                if (n := len(p.read_text().splitlines())) > MAX_EXPERIMENT_MODULE_LINES]
    assert not too_long, "split these modules: " + "; ".join(too_long)
