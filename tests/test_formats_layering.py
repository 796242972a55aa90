"""The layering of the file formats, checked on the source with ``ast`` (every import statement of a module,
including those inside functions and under ``if TYPE_CHECKING:``):

- ``harness/types`` (the data types) imports no other harness module than ``harness.errors`` and itself;
- ``harness/formats`` (one module per file format) imports nothing from the trajectory maths, the dataset layouts,
  the experiments or the runs;
- the trajectory maths (``harness/traj``) imports no format, except the orchestration modules named in
  :data:`TRAJ_ORCHESTRATION`;
- the pure statistics (``harness/stats``) import no other harness module than themselves (numpy and scipy only).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests._imports import from_module

ROOT = Path(__file__).resolve().parents[1]

#: modules of harness/traj allowed to read or write files through harness.formats (thin orchestration); none today:
#: the callers above the maths (harness/cli, harness/run, harness/experiments) read the files and pass the data in
TRAJ_ORCHESTRATION: frozenset[str] = frozenset()

FORBIDDEN = {
    "harness.types": ("harness",),  # all of harness but what ALLOWED_BELOW lists
    "harness.formats": ("harness.traj", "harness.datasets", "harness.experiments", "harness.run", "runners"),
    "harness.traj": ("harness.formats", "harness.datasets", "harness.experiments", "harness.run", "runners"),
    "harness.stats": ("harness", "runners"),  # all of harness but what ALLOWED_BELOW lists: numpy, scipy, itself
}
ALLOWED_BELOW = {"harness.types": ("harness.errors", "harness.types"), "harness.stats": ("harness.stats",)}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(source: str, module: str, is_package: bool = False) -> set[str]:
    """Every module an import statement anywhere in ``source`` names (relative imports resolved against
    ``module``)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            name = from_module(node, module, is_package)
            found.add(name)
            found.update(f"{name}.{alias.name}" for alias in node.names)
    return found


def _under(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violations(package: str) -> list[str]:
    """``module imports target`` for every import of ``package``'s modules that its layer forbids."""
    out = []
    for path in sorted((ROOT / package.replace(".", "/")).rglob("*.py")):
        module = _module_name(path)
        if package == "harness.traj" and module in TRAJ_ORCHESTRATION:
            continue
        for target in sorted(imported_modules(path.read_text(), module, path.name == "__init__.py")):
            if _under(target, FORBIDDEN[package]) and not _under(target, ALLOWED_BELOW.get(package, ())):
                out.append(f"{module} imports {target}")
    return out


def test_scanner_sees_imports_in_functions_and_relative_ones() -> None:
    src = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from harness.traj.sync import associate\n" \
          "def f():\n    import harness.run.schema\n    from . import tum\n"
    found = imported_modules(src, "harness.formats.kitti")
    assert {"harness.traj.sync", "harness.run.schema", "harness.formats", "harness.formats.tum"} <= found
    assert _under("harness.traj.sync", FORBIDDEN["harness.formats"])
    assert not _under("harness.trajectory", ("harness.traj",))  # a prefix of a name is not a package


def test_scanner_finds_the_known_edges() -> None:
    """The dataset layouts read their files through the formats, the maths through the types."""
    kitti = imported_modules((ROOT / "harness/datasets/kitti.py").read_text(), "harness.datasets.kitti")
    assert "harness.formats.kitti" in kitti
    sync = imported_modules((ROOT / "harness/traj/sync.py").read_text(), "harness.traj.sync")
    assert "harness.types.trajectory" in sync


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_layer_imports_nothing_above_it(package: str) -> None:
    found = violations(package)
    assert not found, f"{package} imports above its layer:\n" + "\n".join(found)


def test_traj_orchestration_modules_exist() -> None:
    missing = [m for m in TRAJ_ORCHESTRATION if not (ROOT / (m.replace(".", "/") + ".py")).is_file()]
    assert not missing, f"named as orchestration but absent: {missing}"
