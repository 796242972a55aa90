"""The experiments name no dataset: what a study needs to know of a catalog entry (the environment it films, the
paper's name for it, whether it is generated) it reads from the entry, so no string of ``harness/experiments/``
(docstrings aside) holds a catalog name and no comparison there tests a catalog name, a paper's name of a dataset
or a reader format. Experiment files (``experiments/*.yaml``) name their datasets."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from harness.catalog.named import CATALOG

ROOT = Path(__file__).resolve().parents[1]
TOKEN = re.compile(r"[A-Za-z0-9_]+")


def dataset_literals(root: Path, names: set[str]) -> list[str]:
    """``path:line: 'literal'`` for every string constant under ``root/harness/experiments`` (docstrings aside)
    with a word that is a catalog name."""
    found = []
    for path in sorted((root / "harness" / "experiments").rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        tree = ast.parse(path.read_text(), filename=rel)
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and n.body
                and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}  # fmt: skip
        found += [f"{rel}:{node.lineno}: {node.value!r}" for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
                  and names & set(TOKEN.findall(node.value))]  # fmt: skip
    return found


def compared_names(root: Path, names: set[str]) -> list[str]:
    """``path:line: 'literal'`` for every string constant of ``names`` that a comparison under
    ``root/harness/experiments`` tests against (``==``, ``!=``, ``in``; a literal set, tuple or list too): code
    deciding by a dataset's name what the catalog states."""
    found = []
    for path in sorted((root / "harness" / "experiments").rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        for node in ast.walk(ast.parse(path.read_text(), filename=rel)):
            if not isinstance(node, ast.Compare):
                continue
            for side in (node.left, *node.comparators):
                items = side.elts if isinstance(side, ast.Set | ast.Tuple | ast.List) else [side]
                found += [f"{rel}:{c.lineno}: {c.value!r}" for c in items
                          if isinstance(c, ast.Constant) and isinstance(c.value, str) and c.value in names]
    return found


def test_the_experiments_name_no_dataset() -> None:
    names = set(CATALOG)
    assert {"synthetic_forest", "euroc", "unreal", "sfu_forest"} <= names  # the names looked for are the real ones
    assert dataset_literals(ROOT, names) == []


def test_the_experiments_decide_nothing_by_a_dataset_name() -> None:
    # catalog names, the paper's names of its datasets and the catalog's formats: none is compared with
    names = set(CATALOG) | {e.paper_name for e in CATALOG.values() if e.paper_name} | {
        e.format for e in CATALOG.values() if e.format}
    assert {"Unreal", "SFU Forest", "synthetic", "euroc"} <= names
    assert compared_names(ROOT, names) == []


def test_the_count_sees_a_dataset_name(tmp_path: Path) -> None:
    (tmp_path / "harness" / "experiments" / "study").mkdir(parents=True)
    (tmp_path / "harness" / "experiments" / "study" / "roles.py").write_text(
        '"""Names euroc in prose."""\nFORESTS = {"sfu_forest", "x"}\nNOTE = f"{1} beside euroc"\n'
    )
    assert dataset_literals(tmp_path, {"euroc", "sfu_forest"}) == [
        "harness/experiments/study/roles.py:2: 'sfu_forest'", "harness/experiments/study/roles.py:3: ' beside euroc'"]
    (tmp_path / "harness" / "experiments" / "study" / "roles.py").write_text(
        'def role(a, e):\n    return a == "Unreal" or e.format != "synthetic" or a in ("x", "SFU Forest")\n'
    )
    assert compared_names(tmp_path, {"Unreal", "synthetic", "SFU Forest"}) == [
        "harness/experiments/study/roles.py:2: 'Unreal'", "harness/experiments/study/roles.py:2: 'synthetic'",
        "harness/experiments/study/roles.py:2: 'SFU Forest'"]
