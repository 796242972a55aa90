"""Numbers in the docs come from files in the repository: every block a document marks as a copy of a results file
(``<!-- NAME: PATH -->`` ... ``<!-- /NAME -->``) equals that file, or with ``PATH#TITLE`` the file's ``## TITLE``
section (its body, up to the next ``## `` heading), and each results table equals what its runs.csv renders to, so
nobody can type a measured number by hand."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.formats.run_table import RUN_TABLE, read_run_table, run_table_markdown

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
BLOCK = re.compile(r"<!-- (?P<name>[\w-]+): (?P<path>[^#\s]+)(?:#(?P<section>[^>]+?))? -->\n(?P<body>.*?)"
                   r"<!-- /(?P=name) -->", re.S)


def _blocks() -> list[tuple[Path, str, str, str | None, str]]:
    return [(doc, m["name"], m["path"], m["section"], m["body"]) for doc in DOCS
            for m in BLOCK.finditer(doc.read_text())]


def section_body(text: str, title: str) -> str | None:
    """The body of ``## title`` in a markdown text (after its blank line, up to the next ``## ``); None if absent."""
    m = re.search(rf"^## {re.escape(title)}\n\n(?P<body>.*?)(?=^## |\Z)", text, re.S | re.M)
    return m["body"] if m else None


def test_a_section_is_cut_at_the_next_heading() -> None:
    text = "# T\n\n## A\n\nline 1\n\n| x |\n\n## B\n\nother\n"
    assert section_body(text, "A") == "line 1\n\n| x |\n\n" and section_body(text, "B") == "other\n"
    assert section_body(text, "C") is None


def test_the_readme_quotes_the_systems_table() -> None:
    assert any(name == "systems-table" for doc, name, *_ in _blocks() if doc.name == "README.md")


def test_the_docs_quote_the_papers_study() -> None:
    quoted = {(path, section) for _, _, path, section, _ in _blocks()}
    assert ("experiments/results/paper/findings.md", "Study: findings against the paper") in quoted
    assert ("experiments/results/paper/findings.md", "Study: cost and repeatability") in quoted


@pytest.mark.parametrize(("doc", "name", "path", "section", "body"), _blocks(),
                         ids=lambda v: getattr(v, "name", str(v)))
def test_each_quoted_block_equals_its_file(doc: Path, name: str, path: str, section: str | None, body: str) -> None:
    source = REPO / path
    assert source.is_file(), f"{doc.name} quotes {path}, which is not in the repository"
    if section is not None:
        quoted = section_body(source.read_text(), section)
        assert quoted is not None, f"{doc.name}'s {name} block quotes section {section!r}, which {path} lacks"
        assert body == quoted, f"{doc.name}'s {name} block differs from {path}#{section}: copy it in again"
        return
    assert body == source.read_text(), f"{doc.name}'s {name} block differs from {path}: copy the file in again"
    if source.name == "runs.md":  # and the table is what its runs.csv renders to
        assert source.read_text() == run_table_markdown(read_run_table(source.with_name(RUN_TABLE)))


@pytest.mark.parametrize("name", ["paper", "paper_return"])
def test_the_papers_results_are_of_the_shipped_experiment(name: str) -> None:
    """experiments/results/NAME/ holds the report of a sweep of experiments/NAME.yaml as it is now: one finding per
    arm and scene family of its plan, every planned run finished on every scene, the sweep's wall time recorded."""
    import json

    from harness.experiments.config import load_experiment
    from harness.experiments.scenes import family_name

    exp = load_experiment(REPO / "experiments" / f"{name}.yaml")
    results = REPO / "experiments" / "results" / name
    study = json.loads((results / "study.json").read_text())
    plan = exp.plan(REPO / "runs")
    arms = {(f["system"], f["params"] or "defaults", f["dataset"]) for f in study["findings"]}
    assert len(arms) == len(study["findings"]) == len(exp.arms())
    assert {f["dataset"] for f in study["findings"]} == {family_name(d) for d in exp.datasets}
    assert sum(f["n_runs"] for f in study["findings"]) == len(plan)
    scenes = {(r.arm.arm_id, r.scene) for r in plan}
    assert sum(f["n_scenes"] for f in study["findings"]) == len(scenes)  # every arm has a run on every scene
    assert study["cost"]["wall_s"] > 0 and study["cost"]["cpu_count"] >= 1
    rows = read_run_table(results / RUN_TABLE)
    assert len(rows) == len(plan) and {r.pacing for r in rows} == {"lockstep"}
    for fig in study["figures"]:
        assert (results / fig).is_file(), fig
