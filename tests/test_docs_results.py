"""Numbers in the docs come from files in the repository: every block a document marks as a copy of a results file
(``<!-- NAME: PATH -->`` ... ``<!-- /NAME -->``) equals that file, and each results table equals what its runs.csv
renders to, so nobody can type a measured number by hand."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.formats.run_table import RUN_TABLE, read_run_table, run_table_markdown

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
BLOCK = re.compile(r"<!-- (?P<name>[\w-]+): (?P<path>\S+) -->\n(?P<body>.*?)<!-- /(?P=name) -->", re.S)


def _blocks() -> list[tuple[Path, str, str, str]]:
    return [(doc, m["name"], m["path"], m["body"]) for doc in DOCS for m in BLOCK.finditer(doc.read_text())]


def test_the_readme_quotes_the_systems_table() -> None:
    assert any(name == "systems-table" for doc, name, _, _ in _blocks() if doc.name == "README.md")


@pytest.mark.parametrize(("doc", "name", "path", "body"), _blocks(), ids=lambda v: getattr(v, "name", str(v)))
def test_each_quoted_block_equals_its_file(doc: Path, name: str, path: str, body: str) -> None:
    source = REPO / path
    assert source.is_file(), f"{doc.name} quotes {path}, which is not in the repository"
    assert body == source.read_text(), f"{doc.name}'s {name} block differs from {path}: copy the file in again"
    if source.name == "runs.md":  # and the table is what its runs.csv renders to
        assert source.read_text() == run_table_markdown(read_run_table(source.with_name(RUN_TABLE)))
