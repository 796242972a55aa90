"""The SQLite results store: round trip, filters, migrations, and several processes writing at once."""

from __future__ import annotations

import multiprocessing as mp
import sqlite3
from pathlib import Path

import pytest

from harness.errors import ExperimentError
from harness.run.api import RunRecord
from harness.run.store import RUNS_MIGRATIONS, ResultsStore
from tests._run_fixtures import store_at_version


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


def test_a_store_made_before_resolved_inputs_keeps_its_vocabulary_checksum(tmp_path: Path) -> None:
    """A database of the schema before migration 5 (migrations 1-4 applied, one ORB row with a vocabulary_sha256 and
    one row without) opens with the current code: both rows read, the checksum is now the resolved input
    ``vocabulary`` of its row, and the old column is gone."""
    path = tmp_path / "runs.sqlite"
    conn = store_at_version(path, 4, tmp_path)
    columns = "run_id, key, system, version, dataset, backend, repeat, params_hash, params_json, status, " \
              "metrics_json, run_dir, created_at, tracked_fraction, vocabulary_sha256"
    for run_id, system, sha256 in (("orb", "orbslam3", "cd" * 32), ("dso", "dso", None)):
        conn.execute(f"INSERT INTO runs ({columns}) VALUES (?, ?, ?, 'v', 'synthetic_trail', 'local', 0, 'h', ?, "
                     "'ok', ?, ?, 1000.0, 0.75, ?)",
                     (run_id, f"key-{run_id}", system, '{"n_features": 1000}', '{"tracked_fraction": 0.75}',
                      f"{system}/synthetic_trail/{run_id}", sha256))  # fmt: skip
    conn.close()
    with ResultsStore(path) as store:
        assert store.schema_version("runs") == len(RUNS_MIGRATIONS)
        orb, dso = store.get("orb"), store.get("dso")
    assert orb is not None and dso is not None
    assert orb.input_sha256 == {"vocabulary": "cd" * 32} and dso.input_sha256 == {}
    assert orb.params == {"n_features": 1000} and orb.metrics == {"tracked_fraction": 0.75}
    assert orb.run_dir == tmp_path / "orbslam3" / "synthetic_trail" / "orb" and orb.key == "key-orb"
    columns_now = {row[1] for row in sqlite3.connect(path).execute("PRAGMA table_info(runs)")}
    assert "vocabulary_sha256" not in columns_now and "input_sha256_json" in columns_now
