"""The install extras: ``[all]`` is what a user needs to run everything, the test and lint tools sit apart in
``[dev]`` (installed by ``.ci/run``), and nothing the product runs imports a ``[dev]``-only package."""

from __future__ import annotations

import ast
import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
SELF = canonicalize_name(PROJECT["name"])


def _extra(name: str) -> list[Requirement]:
    """The requirements of extra ``name``, with the project's own extras it names expanded."""
    found: list[Requirement] = []
    for text in PROJECT["optional-dependencies"][name]:
        req = Requirement(text)
        if canonicalize_name(req.name) == SELF:
            for sub in sorted(req.extras):
                found += _extra(sub)
        else:
            found.append(req)
    return found


def _closure(reqs: list[Requirement]) -> set[str]:
    """Canonical names of ``reqs`` and of everything their installed distributions require (no extras)."""
    seen: set[str] = set()
    todo = list(reqs)
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        if name in seen or (req.marker is not None and not req.marker.evaluate({"extra": ""})):
            continue
        seen.add(name)
        try:
            todo += [Requirement(r) for r in metadata.requires(req.name) or ()]
        except metadata.PackageNotFoundError:
            pass
    return seen


DEV = {canonicalize_name(r.name) for r in _extra("dev")}


def test_dev_holds_the_test_and_lint_tools() -> None:
    assert {"pytest", "evo", "av", "ruff", "mypy", "types-pyyaml"} <= DEV


def test_all_installs_no_test_or_lint_tool() -> None:
    """Neither ``[all]`` itself nor anything it pulls in (as installed here) is a ``[dev]`` tool."""
    direct = {canonicalize_name(r.name) for r in _extra("all")}
    assert {"pyorbslam3", "pycolmap", "dask", "rerun-sdk", "matplotlib"} <= direct
    pulled = _closure(_extra("all") + [Requirement(r) for r in PROJECT["dependencies"]])
    assert len(pulled) > len(direct)  # the walk reached installed metadata
    assert pulled & DEV == set()


def test_ci_installs_all_and_dev() -> None:
    line = next(s for s in (ROOT / ".ci/run").read_text().splitlines() if "pip install" in s and "-e" in s)
    extras = re.search(r"\.\[([a-z0-9_,]+)\]", line)
    assert extras is not None, line
    assert set(extras[1].split(",")) == {"all", "dev"}


def _imported_top_levels(path: Path) -> set[str]:
    """Top-level names of every absolute import in ``path``, at module level or inside functions alike."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_product_imports_no_dev_only_package() -> None:
    """No module of ``harness`` or ``runners`` imports a package that only a ``[dev]`` tool provides."""
    dev_modules = {mod for mod, dists in metadata.packages_distributions().items()
                   if {canonicalize_name(d) for d in dists} <= DEV}  # fmt: skip
    if not {"pytest", "evo", "mypy"} <= dev_modules:
        pytest.skip("the [dev] tools are not installed here")
    offenders = sorted(
        f"{path.relative_to(ROOT)}: {name}"
        for pkg in ("harness", "runners")
        for path in (ROOT / pkg).rglob("*.py")
        for name in _imported_top_levels(path) & dev_modules
    )
    assert offenders == []
