"""Fault matrix, stored results: `harness results --rebuild` over run folders edited or cut by hand, a sweep folder
moved or copied elsewhere, and a store of the older layout (absolute run paths) migrated."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import pytest
import yaml

from harness.experiments.sweep.run import run_sweep
from harness.experiments.sweep.sweepdir import load_sweep_runs
from harness.run.api import RunSpec, execute_run
from harness.run.safety import rebuild_store
from harness.run.store import RUNS_MIGRATIONS, STORE_NAME, ResultsStore
from runners import registry
from tests._run_fixtures import OracleRunner, write_tiny_sequence


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=20, width=160, height=120)


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)


def _runs(tiny: Path, out: Path, n: int) -> list[Path]:
    dirs = []
    for repeat in range(n):
        rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, repeat=repeat,
                                  appearance=False))  # fmt: skip
        assert rec.status == "ok"
        dirs.append(rec.run_dir)
    return dirs


def test_rebuild_skips_every_bad_folder_with_its_reason(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    """Four run folders broken by hand and one sound: the rebuild adds the sound one and each broken one is skipped
    with its path and the reason (never a traceback, never silently), counted in the summary line."""
    out = tmp_path / "out"
    good, zulu, bad_value, no_metrics, cut = _runs(tiny, out, 5)
    (out / STORE_NAME).unlink()
    config = yaml.safe_load((zulu / "config.yaml").read_text())
    config["run"]["finished_utc"] = "2026-12-18T13:03:07Z"  # no fraction: still a valid ISO time, read
    (zulu / "config.yaml").write_text(yaml.safe_dump(config))
    config = yaml.safe_load((bad_value / "config.yaml").read_text())
    config["spec"]["timeout_s"] = "soon"
    (bad_value / "config.yaml").write_text(yaml.safe_dump(config))
    (no_metrics / "metrics.json").unlink()
    text = (cut / "metrics.json").read_text()
    (cut / "metrics.json").write_text(text[: len(text) // 2])  # truncated
    from tests.test_run_safety import cli

    code, stdout, stderr = cli(["results", "--rebuild", "--out", str(out)], capsys, monkeypatch)
    assert code == 0 and "Traceback" not in stderr, stderr
    assert "2 run(s) added" in stdout and "3 unreadable run directory(ies) skipped" in stdout
    skipped = {line.split(": ", 1)[0].removeprefix("  skipped "): line for line in stdout.splitlines()
               if line.startswith("  skipped ")}  # fmt: skip
    assert set(skipped) == {str(bad_value), str(no_metrics), str(cut)}
    assert "spec.timeout_s" in skipped[str(bad_value)]
    assert "metrics.json is missing" in skipped[str(no_metrics)]
    assert "unreadable" in skipped[str(cut)]
    with ResultsStore(out / STORE_NAME) as store:
        stored = {r.run_dir for r in store.query()}
    assert stored == {good, zulu}


def test_a_moved_sweep_folder_reports_its_own_runs(tiny: Path, tmp_path: Path) -> None:
    """A sweep copied elsewhere and the original deleted: its store names the copied run folders, whose files are
    there (the store keeps run paths relative to its folder)."""
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump({"name": "moved", "systems": ["test_oracle"], "datasets": [str(tiny)],
                                   "repeats": 2, "appearance": False}))  # fmt: skip
    first = tmp_path / "first"
    result = run_sweep(exp, first, workers=0)
    assert result.executed == 2
    with sqlite3.connect(first / STORE_NAME) as conn:
        stored = [row[0] for row in conn.execute("SELECT run_dir FROM runs")]
    assert all(not Path(p).is_absolute() and p.startswith("runs/") for p in stored)
    moved = tmp_path / "elsewhere" / "moved"
    shutil.copytree(first, moved.parent / "tmp-copy")
    shutil.rmtree(first)
    (moved.parent / "tmp-copy").rename(moved)
    runs = load_sweep_runs(moved)
    assert len(runs) == 2
    for run in runs:
        assert run.record is not None and run.record.run_dir.is_relative_to(moved)
        assert (run.record.run_dir / "frames.csv").is_file()
    from harness.experiments.report.build import write_report

    report = write_report(moved, tmp_path / "report")
    assert "frames.csv is missing" not in report.markdown.read_text()


def test_an_older_store_with_absolute_paths_is_migrated(tiny: Path, tmp_path: Path) -> None:
    """A store of the older layout (schema 2, absolute run paths) moved with its runs: opening it migrates the
    paths to relative ones and finds the runs at their new place."""
    old = tmp_path / "old"
    (run_dir,) = _runs(tiny, old, 1)
    db = old / STORE_NAME
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE runs SET run_dir = ?", (str(run_dir),))
        conn.execute("UPDATE schema_versions SET version = 2 WHERE component = 'runs'")
    new = tmp_path / "new"
    old.rename(new)
    with ResultsStore(new / STORE_NAME) as store:
        assert store.schema_version() == len(RUNS_MIGRATIONS)
        (record,) = store.query()
    assert record.run_dir == new / run_dir.relative_to(old) and record.run_dir.is_dir()
    with sqlite3.connect(new / STORE_NAME) as conn:
        (stored,) = conn.execute("SELECT run_dir FROM runs").fetchone()
    assert stored == str(run_dir.relative_to(old))


def test_rebuild_store_counts_reclaimed_partials(tiny: Path, tmp_path: Path) -> None:
    """An unfinished `.partial` folder that no process holds (its harness died) is removed by the rebuild and
    listed in its result; one a live process holds is kept."""
    import os
    import time

    from harness.run.partial import claimed_partial

    out = tmp_path / "out"
    _runs(tiny, out, 1)
    dead = out / "test_oracle" / "tiny" / ".20261218T000000-deadbeef-r0-0000.partial"
    (dead / "work").mkdir(parents=True)
    live = out / "test_oracle" / "tiny" / ".20261218T000000-deadbeef-r1-0001.partial"
    with claimed_partial(live):
        old = time.time() - 60
        for path in (dead, live):
            os.utime(path, (old, old))
        result = rebuild_store(out)
        assert result.reclaimed == [dead] and not dead.exists() and live.is_dir()
