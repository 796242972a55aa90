"""Nightly baselines in the results database (the ``experiments`` component of the run store's versioned schema,
:mod:`harness.run.store`).

Tables, created through ``ResultsStore.apply_migrations("experiments", MIGRATIONS)``:

- ``baselines``: one row per saved baseline (name, experiment, time, harness version, system versions); a name
  may be saved several times, the newest row is the baseline of that name, older ones stay as history.
- ``baseline_runs``: the repeats a baseline was made of (arm, repeat, run id, status, metrics as JSON), so that
  its bands can be recomputed with other settings later.
- ``nights``, ``night_runs``, ``night_checks``: every night the nightly ran (its sweep folder's name, the baseline
  it was compared with, its report), the runs it was made of by arm and scene, and each band check of a scene
  exactly as judged that night: the history page's data (:mod:`.history`);
- ``night_verdicts``: each night's verdict of every (arm, metric) over its scenes (:mod:`.scenes`).

The replicate is a scene: runs, baseline runs and band checks carry the scene they ran on (``seed3``, or the
dataset's folder name). Rows written before scenes (version 2 of the component) have an empty scene, read as the
arm's dataset folder name (:func:`legacy_scene`), the label a plan of that time gets
(:class:`harness.experiments.sweep.sweepdir.PlanEntry`).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from harness.errors import ExperimentError

MIGRATIONS: tuple[str, ...] = (
    # 1: baselines and the runs they were made of
    """
    CREATE TABLE baselines (
        baseline_id INTEGER PRIMARY KEY AUTOINCREMENT,
        name TEXT NOT NULL,
        experiment TEXT NOT NULL,
        created_at REAL NOT NULL,
        harness_version TEXT NOT NULL,
        system_versions_json TEXT NOT NULL,
        sweep_dir TEXT NOT NULL
    );
    CREATE INDEX baselines_name ON baselines(name, created_at);
    CREATE TABLE baseline_runs (
        baseline_id INTEGER NOT NULL REFERENCES baselines(baseline_id),
        arm_id TEXT NOT NULL,
        repeat INTEGER NOT NULL,
        run_id TEXT NOT NULL,
        status TEXT NOT NULL,
        metrics_json TEXT NOT NULL
    );
    CREATE INDEX baseline_runs_id ON baseline_runs(baseline_id, arm_id);
    """,
    # 2: the nights, their runs by arm and their band checks (the nightly history)
    """
    CREATE TABLE nights (
        night TEXT PRIMARY KEY,
        experiment TEXT NOT NULL,
        baseline TEXT NOT NULL,
        created_at REAL NOT NULL,
        compared_with INTEGER REFERENCES baselines(baseline_id),
        saved_as INTEGER REFERENCES baselines(baseline_id),
        report TEXT,
        n_errors INTEGER NOT NULL
    );
    CREATE TABLE night_runs (
        night TEXT NOT NULL REFERENCES nights(night),
        arm_id TEXT NOT NULL,
        repeat INTEGER NOT NULL,
        run_id TEXT NOT NULL
    );
    CREATE INDEX night_runs_night ON night_runs(night);
    CREATE TABLE night_checks (
        night TEXT NOT NULL REFERENCES nights(night),
        arm_id TEXT NOT NULL,
        metric TEXT NOT NULL,
        direction TEXT NOT NULL,
        n_baseline INTEGER NOT NULL,
        n_current INTEGER NOT NULL,
        baseline_median REAL,
        current_median REAL,
        low REAL,
        high REAL,
        verdict TEXT NOT NULL
    );
    CREATE INDEX night_checks_night ON night_checks(night);
    """,
    # 3: the scene of every baseline run, night run and band check ('' in older rows: legacy_scene), and the
    # nights' verdicts over scenes
    """
    ALTER TABLE baseline_runs ADD COLUMN scene TEXT NOT NULL DEFAULT '';
    ALTER TABLE night_runs ADD COLUMN scene TEXT NOT NULL DEFAULT '';
    ALTER TABLE night_checks ADD COLUMN scene TEXT NOT NULL DEFAULT '';
    CREATE TABLE night_verdicts (
        night TEXT NOT NULL REFERENCES nights(night),
        arm_id TEXT NOT NULL,
        metric TEXT NOT NULL,
        direction TEXT NOT NULL,
        n_scenes INTEGER NOT NULL,
        n_regressed INTEGER NOT NULL,
        n_missing INTEGER NOT NULL,
        n_improved INTEGER NOT NULL,
        verdict TEXT NOT NULL
    );
    CREATE INDEX night_verdicts_night ON night_verdicts(night);
    """,
)


def legacy_scene(arm_id: str, scene: str = "") -> str:
    """``scene``, or for a row written before scenes (empty) the arm's dataset folder name (``a/trail_clip80/b``
    -> ``trail_clip80``): such an arm ran on one dataset, its only scene."""
    if scene:
        return scene
    parts = arm_id.split("/")
    return parts[1] if len(parts) >= 3 else arm_id


@dataclass(frozen=True)
class NightlyRun:
    """One run of a baseline or of a night: its arm, repeat, status, metrics and the scene it ran on."""

    arm_id: str
    repeat: int
    run_id: str
    status: str
    metrics: dict[str, Any]
    scene: str = ""


@dataclass(frozen=True)
class BandCheck:
    """One band check of one scene of an arm on a night (a row of its nightly table): the scene's runs against the
    same scene's baseline band; NaN where the night or the baseline had no value."""

    arm_id: str
    metric: str
    direction: str
    n_baseline: int
    n_current: int
    baseline_median: float
    current_median: float
    low: float
    high: float
    verdict: str
    scene: str = ""


@dataclass(frozen=True)
class Baseline:
    baseline_id: int
    name: str
    experiment: str
    created_at: float
    harness_version: str
    system_versions: dict[str, str]
    sweep_dir: str
    runs: tuple[NightlyRun, ...]


def ensure_schema(store: Any) -> None:
    """Create or migrate the experiments tables of ``store`` (a harness.run.store.ResultsStore)."""
    store.apply_migrations("experiments", MIGRATIONS)


def save_baseline(
    store: Any,
    name: str,
    experiment: str,
    runs: list[NightlyRun],
    system_versions: dict[str, str],
    sweep_dir: str,
) -> int:
    """Save a baseline and its runs in one transaction; returns its id."""
    from harness import __version__

    if not runs:
        raise ExperimentError(f"baseline '{name}' would have no finished runs", field="baseline")
    ensure_schema(store)
    with store.transaction() as conn:
        cur = conn.execute(
            "INSERT INTO baselines(name, experiment, created_at, harness_version, system_versions_json, sweep_dir) "
            "VALUES (?, ?, ?, ?, ?, ?)",
            (name, experiment, time.time(), __version__, json.dumps(system_versions, sort_keys=True), sweep_dir),
        )
        baseline_id = int(cur.lastrowid)
        conn.executemany(
            "INSERT INTO baseline_runs(baseline_id, arm_id, repeat, run_id, status, metrics_json, scene) "
            "VALUES (?, ?, ?, ?, ?, ?, ?)",
            [
                (baseline_id, r.arm_id, r.repeat, r.run_id, r.status,
                 json.dumps(r.metrics, sort_keys=True, default=str), legacy_scene(r.arm_id, r.scene))
                for r in runs
            ],
        )
    return baseline_id


def load_baseline(store: Any, name: str) -> Baseline | None:
    """The newest baseline called ``name``, or None."""
    ensure_schema(store)
    with store.transaction("DEFERRED") as conn:
        return _load(conn, name)


def _load(conn: Any, name: str) -> Baseline | None:
    row = conn.execute(
        "SELECT * FROM baselines WHERE name = ? ORDER BY created_at DESC, baseline_id DESC LIMIT 1", (name,)
    ).fetchone()
    if row is None:
        return None
    runs = tuple(
        NightlyRun(r["arm_id"], int(r["repeat"]), r["run_id"], r["status"], json.loads(r["metrics_json"]),
                   legacy_scene(r["arm_id"], r["scene"]))
        for r in conn.execute(
            "SELECT * FROM baseline_runs WHERE baseline_id = ? ORDER BY arm_id, scene, repeat", (row["baseline_id"],)
        )
    )
    return Baseline(
        baseline_id=int(row["baseline_id"]),
        name=row["name"],
        experiment=row["experiment"],
        created_at=float(row["created_at"]),
        harness_version=row["harness_version"],
        system_versions=json.loads(row["system_versions_json"]),
        sweep_dir=row["sweep_dir"],
        runs=runs,
    )


def list_baselines(store: Any) -> list[tuple[str, float, int]]:
    """(name, created_at, number of runs) of the newest baseline of every name."""
    ensure_schema(store)
    with store.transaction("DEFERRED") as conn:
        rows = conn.execute(
            "SELECT b.name, MAX(b.created_at) AS t, "
            "(SELECT COUNT(*) FROM baseline_runs r WHERE r.baseline_id = MAX(b.baseline_id)) AS n "
            "FROM baselines b GROUP BY b.name ORDER BY b.name"
        ).fetchall()
    return [(r[0], float(r[1]), int(r[2])) for r in rows]
