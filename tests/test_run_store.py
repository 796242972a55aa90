"""The SQLite results store: round trip, filters, migrations, and several processes writing at once."""

from __future__ import annotations

import multiprocessing as mp
import sqlite3
from pathlib import Path

import pytest

from harness.errors import ExperimentError
from harness.run.api import RunRecord
from harness.run.store import RUNS_MIGRATIONS, ResultsStore


def _record(i: int, system: str = "orbslam3", status: str = "ok") -> RunRecord:
    return RunRecord(
        run_id=f"run-{i:04d}", key=f"key-{i % 7}", run_dir=Path(f"/tmp/runs/{i}"), status=status,
        metrics={"tracked_fraction": i / 1000, "ate_sim3_rmse": None, "n_frames": 100, "system": {"n_models": 2}},
        params={"n_features": 1000 + i}, system=system, dataset="synthetic_trail", repeat=i % 3,
        created_at=1000.0 + i, input_sha256={"vocabulary": "ab" * 32},
    )  # fmt: skip


def _writer(path: str, start: int, count: int) -> None:
    store = ResultsStore(path)
    for i in range(start, start + count):
        store.add(_record(i))
    store.close()


def test_round_trip_and_query(tmp_path: Path) -> None:
    with ResultsStore.under(tmp_path) as store:
        for i in range(5):
            store.add(_record(i, system="orbslam3" if i < 3 else "pycolmap", status="ok" if i % 2 else "lost"))
        assert store.count() == 5
        got = store.get("run-0002")
        assert got == _record(2, status="lost")
        assert [r.run_id for r in store.query(system="pycolmap")] == ["run-0003", "run-0004"]
        assert [r.run_id for r in store.query(system="orbslam3", status="ok")] == ["run-0001"]
        assert store.get_by_key("key-3").run_id == "run-0003"
        assert store.get_by_key("nope") is None
        assert store.schema_version("runs") == len(RUNS_MIGRATIONS)
    conn = sqlite3.connect(tmp_path / "runs.sqlite")
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("SELECT tracked_fraction FROM runs WHERE run_id='run-0004'").fetchone()[0] == 0.004


def test_concurrent_processes_lose_no_row(tmp_path: Path) -> None:
    path = str(tmp_path / "runs.sqlite")
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(path, k * 40, 40)) for k in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    with ResultsStore(path) as store:
        assert store.count() == 160
        assert len({r.run_id for r in store.query()}) == 160


def test_migrations_upgrade_and_other_components(tmp_path: Path) -> None:
    path = tmp_path / "runs.sqlite"
    # a database made by an older harness: only the first migration applied
    old = ResultsStore.__new__(ResultsStore)
    old.path, old.timeout_s = path, 5.0
    old._conn = sqlite3.connect(path, isolation_level=None)
    old._conn.row_factory = sqlite3.Row
    old.apply_migrations("runs", RUNS_MIGRATIONS[:1])
    old._conn.close()
    with ResultsStore(path) as store:  # upgrades in place
        assert store.schema_version() == len(RUNS_MIGRATIONS)
        store.add(_record(1))
        extra = ("CREATE TABLE sweeps (id TEXT PRIMARY KEY, name TEXT)", "ALTER TABLE sweeps ADD COLUMN n INTEGER")
        assert store.apply_migrations("experiments", extra) == 2
        assert store.apply_migrations("experiments", extra) == 2  # idempotent
        store._conn.execute("INSERT INTO sweeps VALUES ('a', 'b', 3)")
    with ResultsStore(path) as store, pytest.raises(ExperimentError, match="version 2"):
        store.apply_migrations("experiments", extra[:1])  # a database newer than the code is refused
