"""The SQLite results store: one row per finished run (``runs.sqlite`` under the output root).

WAL journal, a busy timeout and ``BEGIN IMMEDIATE`` transactions make several processes writing at once safe (each
waits its turn; none loses a row). The schema is versioned per component: ``schema_versions(component, version)``
records how many migrations of each component were applied; :meth:`ResultsStore.apply_migrations` runs the missing
ones in one exclusive transaction. The core component is ``runs``; another area (e.g. experiments) registers its own
tables by calling ``apply_migrations("experiments", [...])`` with its own list.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from harness.errors import ExperimentError
from harness.run.model import RunRecord

STORE_NAME = "runs.sqlite"


class StoreError(ExperimentError):
    """The results store cannot be opened, read or written (corrupt, truncated, not a database, read-only)."""


def rebuild_hint(out_root: str | Path) -> str:
    """The command that rebuilds (or re-imports into) the store of ``out_root`` from its run directories."""
    return f"rebuild it from the run directories with `harness results --rebuild --out {out_root}`"


def _writable(path: Path) -> bool:
    """Whether the store at ``path`` (and its directory, for the WAL and shm files) can be written by this process."""
    if path.exists() and not os.access(path, os.W_OK):
        return False
    parent = path.parent if path.parent.exists() else next(p for p in path.parents if p.exists())
    return os.access(parent, os.W_OK)

# Columns copied out of metrics.json so that queries can filter and sort on them; metrics_json keeps everything.
METRIC_COLUMNS: tuple[str, ...] = (
    "tracked_fraction",
    "correct_fraction",
    "n_frames",
    "n_tracked",
    "init_frame",
    "n_losses",
    "longest_tracked_fraction",
    "ate_sim3_rmse",
    "ate_coverage",
    "scale_drift_pct_per_100m",
    "runtime_s",
    "ms_per_frame_median",
    "peak_rss_mb",
)

def locate_run_dir(root: Path, stored: str) -> Path:
    """The run directory a stored ``run_dir`` names: relative to the store's folder ``root``; an absolute path of
    an older store that no longer exists is looked for under ``root`` by its last components
    (``[runs/]SYSTEM/DATASET/RUN_ID``: the store's folder was moved or copied)."""
    path = Path(stored)
    if not path.is_absolute():
        return root / path
    if path.exists():
        return path
    for depth in (4, 3):
        if len(path.parts) > depth:
            candidate = root.joinpath(*path.parts[-depth:])
            if candidate.is_dir():
                return candidate
    return path


def stored_run_dir(root: Path, run_dir: Path) -> str:
    """``run_dir`` as the store records it: relative to ``root`` when inside it, else absolute."""
    try:
        return str(Path(run_dir).resolve().relative_to(root.resolve()))
    except ValueError:
        return str(Path(run_dir).resolve())


def _add_correct_fraction(conn: sqlite3.Connection, root: Path) -> None:
    """Migration 3: the correct_fraction column (NULL for older runs), unless a store already has it."""
    columns = {row[1] for row in conn.execute("PRAGMA table_info(runs)")}
    if "correct_fraction" not in columns:
        conn.execute("ALTER TABLE runs ADD COLUMN correct_fraction REAL")


def _relative_run_dirs(conn: sqlite3.Connection, root: Path) -> None:
    """Migration 4: every absolute run_dir inside (or found again under) the store's folder made relative."""
    rows = conn.execute("SELECT run_id, run_dir FROM runs").fetchall()
    for run_id, stored in rows:
        new = stored_run_dir(root, locate_run_dir(root, stored))
        if new != stored:
            conn.execute("UPDATE runs SET run_dir = ? WHERE run_id = ?", (new, run_id))


def _input_checksums(conn: sqlite3.Connection, root: Path) -> None:
    """Migration 5: the checksums of a run's resolved inputs in one JSON column ``input_sha256_json`` (name ->
    sha256, the names of config.yaml's ``resolved_inputs``); the single column of migration 2 is copied into it
    under its input's name (``vocabulary``) and dropped."""
    columns = {row[1] for row in conn.execute("PRAGMA table_info(runs)")}
    if "input_sha256_json" not in columns:
        conn.execute("ALTER TABLE runs ADD COLUMN input_sha256_json TEXT NOT NULL DEFAULT '{}'")
    if "vocabulary_sha256" not in columns:
        return
    rows = conn.execute("SELECT run_id, vocabulary_sha256 FROM runs WHERE vocabulary_sha256 IS NOT NULL").fetchall()
    for run_id, sha256 in rows:
        conn.execute("UPDATE runs SET input_sha256_json = ? WHERE run_id = ?",
                     (json.dumps({"vocabulary": sha256}), run_id))
    try:
        conn.execute("ALTER TABLE runs DROP COLUMN vocabulary_sha256")
    except sqlite3.OperationalError:  # SQLite before 3.35 cannot drop a column: it stays, NULL in new rows, unread
        pass


def _calibration_column(conn: sqlite3.Connection, root: Path) -> None:
    """Migration 6: the ``calibration`` column (supplied, dataset, template or placeholder), filled from each row's
    metrics_json; NULL for runs of a harness that did not record it."""
    columns = {row[1] for row in conn.execute("PRAGMA table_info(runs)")}
    if "calibration" not in columns:
        conn.execute("ALTER TABLE runs ADD COLUMN calibration TEXT")
    for run_id, metrics_json in conn.execute("SELECT run_id, metrics_json FROM runs").fetchall():
        try:
            source = json.loads(metrics_json).get("calibration")
        except (json.JSONDecodeError, AttributeError):
            continue
        if isinstance(source, str):
            conn.execute("UPDATE runs SET calibration = ? WHERE run_id = ?", (source, run_id))


Migration = str | Callable[[sqlite3.Connection, Path], None]


RUNS_MIGRATIONS: tuple[Migration, ...] = (
    # 1: the runs table
    """
    CREATE TABLE runs (
        run_id TEXT PRIMARY KEY,
        key TEXT NOT NULL,
        system TEXT NOT NULL,
        version TEXT NOT NULL,
        dataset TEXT NOT NULL,
        backend TEXT NOT NULL,
        repeat INTEGER NOT NULL,
        params_hash TEXT NOT NULL,
        params_json TEXT NOT NULL,
        status TEXT NOT NULL,
        metrics_json TEXT NOT NULL,
        run_dir TEXT NOT NULL,
        created_at REAL NOT NULL,
        tracked_fraction REAL, n_frames INTEGER, n_tracked INTEGER, init_frame INTEGER, n_losses INTEGER,
        longest_tracked_fraction REAL, ate_sim3_rmse REAL, ate_coverage REAL, scale_drift_pct_per_100m REAL,
        runtime_s REAL, ms_per_frame_median REAL, peak_rss_mb REAL
    );
    CREATE INDEX runs_key ON runs(key);
    CREATE INDEX runs_system_dataset ON runs(system, dataset);
    """,
    # 2: the sha256 of the vocabulary a run used, NULL for systems without one (moved by migration 5)
    """
    ALTER TABLE runs ADD COLUMN vocabulary_sha256 TEXT;
    """,
    # 3: correct_fraction (harness.traj.correct), NULL for runs without a reference and for older runs
    _add_correct_fraction,
    # 4: run directories relative to the store's folder, so that a moved or copied folder finds its own runs
    _relative_run_dirs,
    # 5: the checksums of every resolved input of a run, by name, in one JSON column
    _input_checksums,
    # 6: where each run's calibration came from, so that runs on a placeholder can be found and left out
    _calibration_column,
)


class ResultsStore:
    """A results database at ``path`` (created with the current schema if absent).

    ``readonly=None`` opens a store that this process cannot write (the file or its directory is not writable, or
    the file system is read-only) read-only (SQLite ``mode=ro``), so it stays queryable; ``readonly=True`` always
    does, and never creates or migrates. ``check=True`` runs ``PRAGMA quick_check`` first. Every SQLite failure is
    raised as :class:`StoreError` naming the file.
    """

    def __init__(self, path: str | Path, timeout_s: float = 60.0, *, readonly: bool | None = False,
                 check: bool = False):  # fmt: skip
        self.path = Path(path)
        self.timeout_s = timeout_s
        if readonly is None:
            readonly = self.path.is_file() and not _writable(self.path)
        self.readonly = bool(readonly)
        if self.readonly and not self.path.is_file():
            raise StoreError("no results store", file=self.path, hint="run `harness run` first or pass --out")
        sidecars = [self.path.with_name(self.path.name + suffix) for suffix in ("-wal", "-shm")]
        absent = [p for p in sidecars if not p.exists()]
        try:
            if self.readonly:
                self._conn = _connect_readonly(self.path, timeout_s)
            else:
                try:
                    self.path.parent.mkdir(parents=True, exist_ok=True)
                except OSError as exc:
                    raise StoreError(f"cannot create the store's directory: {exc.strerror}",
                                     file=self.path.parent) from None
                self._conn = sqlite3.connect(self.path, timeout=timeout_s, isolation_level=None)
            self._conn.row_factory = sqlite3.Row
            self._conn.execute(f"PRAGMA busy_timeout = {int(timeout_s * 1000)}")
            if check:
                self.quick_check()
            if not self.readonly:
                self._retry(lambda: self._conn.execute("PRAGMA journal_mode = WAL"))
                self._conn.execute("PRAGMA synchronous = NORMAL")
                self.apply_migrations("runs", RUNS_MIGRATIONS)
            else:
                self._conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        except (sqlite3.Error, StoreError) as exc:
            conn = getattr(self, "_conn", None)
            if conn is not None:
                conn.close()
            for p in absent:  # leave an unusable store as it was found: no WAL files of ours beside it
                try:
                    p.unlink(missing_ok=True)
                except OSError:
                    pass
            raise (exc if isinstance(exc, StoreError) else _store_error(self.path, exc)) from None

    @property
    def root(self) -> Path:
        """The store's folder: run directories are stored relative to it."""
        return self.path.parent.resolve()

    def quick_check(self) -> None:
        """``PRAGMA quick_check``; raise :class:`StoreError` unless it answers ok."""
        try:
            rows = [r[0] for r in self._conn.execute("PRAGMA quick_check").fetchall()]
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None
        if rows != ["ok"]:
            raise StoreError(f"the results store is corrupt (quick_check: {rows[0]})", file=self.path,
                             hint=rebuild_hint(self.path.parent))  # fmt: skip

    @classmethod
    def under(cls, out_root: str | Path) -> ResultsStore:
        """The store ``out_root/runs.sqlite``."""
        return cls(Path(out_root) / STORE_NAME)

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- transactions and migrations ------------------------------------------------------------------------------

    def _retry(self, fn, attempts: int = 50):
        """Retry ``fn`` while the database is locked beyond the busy timeout (rare: WAL setup races)."""
        for i in range(attempts):
            try:
                return fn()
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) and "busy" not in str(exc) or i == attempts - 1:
                    raise
                time.sleep(0.05 * (i + 1))
        return None

    @contextmanager
    def transaction(self, mode: str = "IMMEDIATE") -> Iterator[sqlite3.Connection]:
        """One transaction (``BEGIN IMMEDIATE`` takes the write lock up front so concurrent writers queue)."""
        self._retry(lambda: self._conn.execute(f"BEGIN {mode}"))
        try:
            yield self._conn
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise
        self._conn.execute("COMMIT")

    def schema_version(self, component: str = "runs") -> int:
        row = self._conn.execute("SELECT version FROM schema_versions WHERE component = ?", (component,)).fetchone()
        return int(row[0]) if row else 0

    def apply_migrations(self, component: str, migrations: Sequence[Migration]) -> int:
        """Apply the migrations of ``component`` not yet applied (each an SQL script, or a function of the
        connection and the store's folder), in order, in one exclusive transaction; returns the resulting version.
        A database newer than the code raises ExperimentError."""
        with self.transaction("EXCLUSIVE") as conn:
            conn.execute("CREATE TABLE IF NOT EXISTS schema_versions (component TEXT PRIMARY KEY, version INTEGER)")
            row = conn.execute("SELECT version FROM schema_versions WHERE component = ?", (component,)).fetchone()
            current = int(row[0]) if row else 0
            if current > len(migrations):
                raise ExperimentError(
                    f"schema '{component}' is at version {current} but this harness knows {len(migrations)}",
                    file=self.path,
                    hint="upgrade the harness or use another output root",
                )
            for migration in migrations[current:]:
                if callable(migration):
                    migration(conn, self.root)
                    continue
                for statement in _split_sql(migration):
                    conn.execute(statement)
            conn.execute(
                "INSERT INTO schema_versions(component, version) VALUES(?, ?) "
                "ON CONFLICT(component) DO UPDATE SET version = excluded.version",
                (component, len(migrations)),
            )
        return len(migrations)

    # -- runs -----------------------------------------------------------------------------------------------------

    def add(self, record: RunRecord) -> None:
        """Insert (or replace, same run_id) one run in one transaction."""
        m = record.metrics
        cols = {
            "run_id": record.run_id,
            "key": record.key,
            "system": record.system,
            "version": record.version,
            "dataset": record.dataset,
            "backend": record.backend,
            "repeat": record.repeat,
            "params_hash": record.params_hash,
            "params_json": json.dumps(record.params, sort_keys=True, default=str),
            "status": record.status,
            "metrics_json": json.dumps(m, sort_keys=True, default=str),
            "run_dir": stored_run_dir(self.root, record.run_dir),
            "created_at": record.created_at,
            "input_sha256_json": json.dumps(record.input_sha256, sort_keys=True),
            "calibration": m.get("calibration") if isinstance(m.get("calibration"), str) else None,
        }
        for name in METRIC_COLUMNS:
            value = m.get(name)
            cols[name] = value if isinstance(value, (int, float)) and not isinstance(value, bool) else None
        names = ", ".join(cols)
        marks = ", ".join("?" for _ in cols)
        if self.readonly:
            raise StoreError("the results store is read-only here", file=self.path,
                             hint="choose a writable --out directory")  # fmt: skip
        try:
            with self.transaction() as conn:
                conn.execute(f"INSERT OR REPLACE INTO runs ({names}) VALUES ({marks})", tuple(cols.values()))
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None

    def run_ids(self) -> set[str]:
        """Every stored run id."""
        try:
            return {row[0] for row in self._conn.execute("SELECT run_id FROM runs").fetchall()}
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None

    def get(self, run_id: str) -> RunRecord | None:
        try:
            row = self._conn.execute("SELECT * FROM runs WHERE run_id = ?", (run_id,)).fetchone()
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None
        return _record(row, self.root) if row else None

    def get_by_key(self, key: str) -> RunRecord | None:
        """The most recent run with idempotency ``key``, or None."""
        try:
            row = self._conn.execute(
                "SELECT * FROM runs WHERE key = ? ORDER BY created_at DESC LIMIT 1", (key,)
            ).fetchone()
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None
        return _record(row, self.root) if row else None

    def query(
        self, system: str | None = None, dataset: str | None = None, status: str | None = None
    ) -> list[RunRecord]:
        """Runs matching every given filter, oldest first."""
        where, args = [], []
        for column, value in (("system", system), ("dataset", dataset), ("status", status)):
            if value is not None:
                where.append(f"{column} = ?")
                args.append(value)
        sql = "SELECT * FROM runs" + (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY created_at"
        try:
            return [_record(row, self.root) for row in self._conn.execute(sql, args).fetchall()]
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None

    def distinct(self, column: str) -> list[str]:
        """The distinct values of ``column`` (system, dataset or status) among the stored runs, sorted."""
        if column not in ("system", "dataset", "status"):
            raise ValueError(column)
        try:
            return sorted(r[0] for r in self._conn.execute(f"SELECT DISTINCT {column} FROM runs").fetchall())
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None

    def count(self) -> int:
        return int(self._conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])


def _connect_readonly(path: Path, timeout_s: float) -> sqlite3.Connection:
    """Open ``path`` with ``mode=ro``; when SQLite cannot even create the WAL index beside a read-only file (no -shm
    and a read-only directory), fall back to ``immutable=1`` (nobody can write it from here either)."""
    uri = path.resolve().as_uri()
    conn = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=timeout_s, isolation_level=None)
    try:
        conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError as exc:
        conn.close()
        if "unable to open" not in str(exc) and "readonly" not in str(exc).replace("-", "").replace(" ", ""):
            raise
    return sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=timeout_s, isolation_level=None)


def _store_error(path: Path, exc: sqlite3.Error) -> StoreError:
    """One line for a SQLite failure: what went wrong and how to recover."""
    text = str(exc)
    low = text.lower()
    if "not a database" in low or "malformed" in low or "corrupt" in low:
        return StoreError(f"the results store is corrupt or truncated ({text})", file=path,
                          hint=rebuild_hint(path.parent))
    if "readonly" in low.replace(" ", "") or "read-only" in low:
        return StoreError(f"the results store cannot be written ({text})", file=path,
                          hint="choose a writable --out directory")  # fmt: skip
    if "unable to open" in low:
        return StoreError(f"the results store cannot be opened ({text})", file=path,
                          hint=f"check that {path.parent} exists and is writable")  # fmt: skip
    if "disk" in low and "full" in low:
        return StoreError(f"no space left for the results store ({text})", file=path, hint="free disk space")
    if "locked" in low or "busy" in low:
        return StoreError(f"the results store stayed locked ({text})", file=path,
                          hint="retry when other writers finish")
    return StoreError(f"the results store cannot be used ({text})", file=path, hint=rebuild_hint(path.parent))



def _split_sql(script: str) -> list[str]:
    return [s.strip() for s in script.split(";") if s.strip()]


def _record(row: sqlite3.Row, root: Path) -> RunRecord:
    return RunRecord(
        run_id=row["run_id"],
        key=row["key"],
        run_dir=locate_run_dir(root, row["run_dir"]),
        status=row["status"],
        metrics=json.loads(row["metrics_json"]),
        params=json.loads(row["params_json"]),
        system=row["system"],
        version=row["version"],
        dataset=row["dataset"],
        backend=row["backend"],
        repeat=row["repeat"],
        params_hash=row["params_hash"],
        created_at=row["created_at"],
        input_sha256=json.loads(row["input_sha256_json"]),
    )


def records_csv(records: Sequence[RunRecord]) -> str:
    """The records as CSV: identity columns, one column per scalar metric (first-seen order; nested metrics
    left out), then status and run directory. Empty cells for missing values."""
    import csv
    import io

    metric_names: list[str] = []
    for r in records:
        for k, v in r.metrics.items():
            if k not in metric_names and k != "status" and not isinstance(v, (dict, list)):
                metric_names.append(k)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    head = ["run_id", "system", "version", "dataset", "backend", "repeat", "params_hash", "params_json"]
    writer.writerow(head + metric_names + ["status", "run_dir"])
    for r in records:
        cells = ["" if r.metrics.get(m) is None else str(r.metrics.get(m)) for m in metric_names]
        writer.writerow([r.run_id, r.system, r.version, r.dataset, r.backend, r.repeat, r.params_hash,
                         json.dumps(r.params, sort_keys=True), *cells, r.status, str(r.run_dir)])  # fmt: skip
    return buf.getvalue()
