"""The nightly history in the results database: each night the nightly ran, its runs by arm and scene, its band
checks per scene and its verdicts over scenes as judged that night (tables ``nights``, ``night_runs``,
``night_checks``, ``night_verdicts`` of the ``experiments`` schema component, :mod:`.baselines`), written by
:func:`record_night` and read back by :func:`load_history`. A night recorded before scenes reads as one scene per
arm, its dataset's folder name, and its verdicts are its checks' (the verdict over one scene,
:func:`harness.experiments.nightly.scenes.arm_verdicts`, is that scene's).

A night is named by its sweep folder under the nightly root (``20261224T021700Z``); its runs' metrics are read
from the store's ``runs`` table by run id, so the history needs only ``runs.sqlite``, not the nights' folders.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from harness.experiments.nightly.baselines import BandCheck, NightlyRun, ensure_schema, legacy_scene
from harness.experiments.nightly.scenes import FAILING, ArmVerdict, arm_verdicts


@dataclass(frozen=True)
class Night:
    """One night: ``name`` (its sweep folder), Unix time, the baseline ids it was compared with (None on the first
    night) and saved as (None unless ``--update-baseline``), its report relative to the nightly root (or None)."""

    name: str
    experiment: str
    baseline: str
    created_at: float
    compared_with: int | None
    saved_as: int | None
    report: str | None
    n_errors: int
    runs: tuple[NightlyRun, ...] = ()
    checks: tuple[BandCheck, ...] = ()  # one per (arm, scene, metric)
    arm_verdicts: tuple[ArmVerdict, ...] = ()  # one per (arm, metric), over its scenes

    def verdicts(self, verdict: str) -> list[BandCheck]:
        """The scenes' band checks with ``verdict``."""
        return [c for c in self.checks if c.verdict == verdict]

    def judged(self, verdict: str) -> list[ArmVerdict]:
        """The (arm, metric) verdicts over scenes equal to ``verdict``."""
        return [v for v in self.arm_verdicts if v.verdict == verdict]

    @property
    def regressed(self) -> bool:
        """Whether an arm regressed over its scenes that night."""
        return any(v.verdict in FAILING for v in self.arm_verdicts)

    def scenes(self, arm_id: str) -> list[str]:
        """The scenes ``arm_id`` ran on or was checked on that night, in order of first appearance."""
        seen: dict[str, None] = {}
        for scene in [r.scene for r in self.runs if r.arm_id == arm_id] + [
            c.scene for c in self.checks if c.arm_id == arm_id
        ]:
            seen.setdefault(scene, None)
        return list(seen)


@dataclass
class History:
    """Every recorded night of one nightly root, oldest first."""

    nights: list[Night] = field(default_factory=list)

    def arms(self) -> list[str]:
        """Every arm any night ran or checked, in order of first appearance."""
        seen: dict[str, None] = {}
        for night in self.nights:
            for arm in [r.arm_id for r in night.runs] + [c.arm_id for c in night.checks]:
                seen.setdefault(arm, None)
        return list(seen)

    def metrics(self, arm_id: str) -> list[str]:
        """The metrics checked for ``arm_id`` on any night, in the order the nightly checks them."""
        seen: dict[str, None] = {}
        for night in self.nights:
            for c in night.checks:
                if c.arm_id == arm_id and c.metric != "*":
                    seen.setdefault(c.metric, None)
        return list(seen)


def _null(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _nan(value: Any) -> float:
    return math.nan if value is None else float(value)


def record_night(
    store: Any,
    night: str,
    *,
    experiment: str,
    baseline: str,
    runs: list[NightlyRun],
    checks: list[BandCheck],
    verdicts: list[ArmVerdict] | None = None,
    compared_with: int | None,
    saved_as: int | None,
    report: str | None,
    n_errors: int,
) -> None:
    """Save one night (replacing a night of the same name): its runs (their metrics stay in the store's ``runs``
    table), its per-scene band checks and its verdicts over scenes (default: those of ``checks``)."""
    ensure_schema(store)
    if verdicts is None:
        verdicts = arm_verdicts(checks)
    with store.transaction() as conn:
        for table in ("night_verdicts", "night_checks", "night_runs", "nights"):
            conn.execute(f"DELETE FROM {table} WHERE night = ?", (night,))
        conn.execute(
            "INSERT INTO nights(night, experiment, baseline, created_at, compared_with, saved_as, report, n_errors) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (night, experiment, baseline, time.time(), compared_with, saved_as, report, n_errors),
        )
        conn.executemany(
            "INSERT INTO night_runs(night, arm_id, repeat, run_id, scene) VALUES (?, ?, ?, ?, ?)",
            [(night, r.arm_id, r.repeat, r.run_id, legacy_scene(r.arm_id, r.scene)) for r in runs],
        )
        conn.executemany(
            "INSERT INTO night_checks(night, arm_id, metric, direction, n_baseline, n_current, baseline_median, "
            "current_median, low, high, verdict, scene) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [(night, c.arm_id, c.metric, c.direction, c.n_baseline, c.n_current, _null(c.baseline_median),
              _null(c.current_median), _null(c.low), _null(c.high), c.verdict, legacy_scene(c.arm_id, c.scene))
             for c in checks],
        )  # fmt: skip
        conn.executemany(
            "INSERT INTO night_verdicts(night, arm_id, metric, direction, n_scenes, n_regressed, n_missing, "
            "n_improved, verdict) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [(night, v.arm_id, v.metric, v.direction, v.n_scenes, v.n_regressed, v.n_missing, v.n_improved,
              v.verdict) for v in verdicts],
        )  # fmt: skip


def load_history(store: Any) -> History:
    """Every recorded night in ``store`` (a ResultsStore), oldest first, with its runs (those still in the store's
    ``runs`` table) and checks."""
    ensure_schema(store)
    with store.transaction("DEFERRED") as conn:
        rows = conn.execute("SELECT * FROM nights ORDER BY created_at, night").fetchall()
        run_rows = conn.execute("SELECT * FROM night_runs ORDER BY arm_id, rowid").fetchall()
        check_rows = conn.execute("SELECT * FROM night_checks ORDER BY rowid").fetchall()
        verdict_rows = conn.execute("SELECT * FROM night_verdicts ORDER BY rowid").fetchall()
    runs_by: dict[str, list[NightlyRun]] = {}
    for r in run_rows:
        record = store.get(r["run_id"])
        if record is None:
            continue
        status = str(getattr(record.status, "value", record.status))
        runs_by.setdefault(r["night"], []).append(
            NightlyRun(r["arm_id"], int(r["repeat"]), r["run_id"], status, dict(record.metrics),
                       legacy_scene(r["arm_id"], r["scene"])))
    checks_by: dict[str, list[BandCheck]] = {}
    for c in check_rows:
        checks_by.setdefault(c["night"], []).append(BandCheck(
            c["arm_id"], c["metric"], c["direction"], int(c["n_baseline"]), int(c["n_current"]),
            _nan(c["baseline_median"]), _nan(c["current_median"]), _nan(c["low"]), _nan(c["high"]), c["verdict"],
            legacy_scene(c["arm_id"], c["scene"])))
    verdicts_by: dict[str, list[ArmVerdict]] = {}
    for v in verdict_rows:
        verdicts_by.setdefault(v["night"], []).append(ArmVerdict(
            v["arm_id"], v["metric"], v["direction"], int(v["n_scenes"]), int(v["n_regressed"]),
            int(v["n_missing"]), int(v["n_improved"]), v["verdict"]))
    nights = [
        Night(name=r["night"], experiment=r["experiment"], baseline=r["baseline"], created_at=float(r["created_at"]),
              compared_with=r["compared_with"], saved_as=r["saved_as"], report=r["report"],
              n_errors=int(r["n_errors"]), runs=tuple(runs_by.get(r["night"], ())),
              checks=tuple(checks_by.get(r["night"], ())),
              arm_verdicts=tuple(verdicts_by.get(r["night"]) or arm_verdicts(checks_by.get(r["night"], ()))))
        for r in rows
    ]  # fmt: skip
    return History(nights)
