"""Real sweeps of orbslam3 (pyorbslam3) on a short synthetic forest clip: a Dask LocalCluster, resume after
SIGKILL, the report of the sweep, and retry of failed runs."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from _experiments_fixtures import clip_dataset, harness_env, stored_rows, write_experiment

from harness.errors import ExperimentError
from harness.experiments.sweep.run import SweepEvent, run_sweep
from harness.experiments.sweep.sweepdir import load_sweep_runs, read_plan

pytestmark = pytest.mark.slow
#: Frames of the clip a sweep here runs: enough for ORB-SLAM3 to initialise and track; what is tested is the sweep
SHORT = 40


@pytest.fixture(scope="module")
def dataset() -> str:
    return clip_dataset()


@pytest.fixture(scope="module")
def dask_sweep(tmp_path_factory: pytest.TempPathFactory, dataset: str) -> tuple[Path, Path, list[SweepEvent]]:
    """Two arms (1000 and 3000 features) x 2 repeats of the clip's first 40 frames on a 2-worker LocalCluster
    (processes, 1 thread each)."""
    from distributed import LocalCluster

    root = tmp_path_factory.mktemp("dask-sweep")
    exp = write_experiment(root / "exp.yaml", "dask_pair", dataset, grid={"n_features": [1000, 3000]}, repeats=2,
                           frames=SHORT)  # fmt: skip
    events: list[SweepEvent] = []
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        result = run_sweep(exp, root / "sweep", scheduler=cluster.scheduler_address, progress=events.append)
        assert result.planned == 4 and result.executed == 4 and result.skipped == 0 and not result.errors
    return exp, root / "sweep", events


def test_dask_sweep_stores_every_run_once(dask_sweep: tuple[Path, Path, list[SweepEvent]]) -> None:
    _, sweep_dir, events = dask_sweep
    rows = stored_rows(sweep_dir / "runs.sqlite")
    assert len(rows) == 4 and len({key for _, key, _ in rows}) == 4
    runs = load_sweep_runs(sweep_dir)
    assert all(r.record is not None for r in runs)
    assert Counter(r.plan.arm_id for r in runs) == {
        "orbslam3/trail_clip80/n_features=1000": 2,
        "orbslam3/trail_clip80/n_features=3000": 2,
    }
    for r in runs:  # a real orbslam3 run: it tracked most of the clip and wrote its frames
        assert r.record.system == "orbslam3" and r.record.params["n_features"] in (1000, 3000)
        assert r.record.metrics["n_frames"] == SHORT
        assert Path(r.record.run_dir, "frames.csv").is_file()
    assert sum(r.record.status == "ok" for r in runs) >= 3
    done = [e for e in events if e.kind == "done"]
    assert len(done) == 4 and done[-1].finished == 4 and sum(done[-1].counts.values()) == 4
    assert (sweep_dir / "experiment.yaml").is_file() and len(read_plan(sweep_dir)) == 4


def test_rerun_skips_finished_runs(dask_sweep: tuple[Path, Path, list[SweepEvent]]) -> None:
    exp, sweep_dir, _ = dask_sweep
    before = stored_rows(sweep_dir / "runs.sqlite")
    again = run_sweep(exp, sweep_dir, workers=1)
    assert again.skipped == 4 and again.executed == 0
    assert stored_rows(sweep_dir / "runs.sqlite") == before
    with pytest.raises(ExperimentError, match="already stored"):
        run_sweep(exp, sweep_dir, workers=1, resume=False)


def test_report_of_the_sweep(dask_sweep: tuple[Path, Path, list[SweepEvent]], tmp_path: Path) -> None:
    from harness.experiments.report.build import write_report

    _, sweep_dir, _ = dask_sweep
    result = write_report(sweep_dir, tmp_path / "report")
    html = result.html.read_text()
    md = result.markdown.read_text()
    for text in (html, md):
        assert "n_features=1000" in text and "n_features=3000" in text
        assert "tracked_fraction" in text and "Mann-Whitney" in text
    names = {p.name for p in result.figures}
    assert "box_tracked_fraction.png" in names
    assert "traj_trail_clip80.png" in names
    assert sum(n.startswith("timeline_") for n in names) == 4
    for p in result.figures:
        assert p.stat().st_size > 5000 and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"figures/{p.name}" in html and f"figures/{p.name}" in md


def test_resume_after_sigkill(tmp_path: Path, dataset: str) -> None:
    """Kill the sweep process (and its workers) with SIGKILL once the first run is stored; the rerun keeps every
    finished run, redoes only the rest, and stores nothing twice."""
    exp = write_experiment(tmp_path / "exp.yaml", "kill_resume", dataset, params={"n_features": 1000}, repeats=3,
                           frames=SHORT)  # fmt: skip
    sweep_dir = tmp_path / "sweep"
    db = sweep_dir / "runs.sqlite"
    cmd = [sys.executable, "-m", "harness", "sweep", str(exp), "--out", str(sweep_dir), "--workers", "1", "-q"]
    proc = subprocess.Popen(cmd, env=harness_env(), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if db.is_file() and _count(db) >= 1:
                break
            time.sleep(0.2)
        assert proc.poll() is None, f"sweep ended before it could be killed: {proc.stderr.read().decode()[-2000:]}"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its pool worker and system processes
        proc.wait(timeout=30)
    survived = stored_rows(db)
    assert 1 <= len(survived) < 3
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    result = run_sweep(exp, sweep_dir, workers=1)
    assert result.skipped == len(survived) and result.executed == 3 - len(survived)
    rows = stored_rows(db)
    assert len(rows) == 3 and len({key for _, key, _ in rows}) == 3
    assert set(survived) <= set(rows)  # the finished runs were not redone


def _count(db: Path) -> int:
    try:
        with sqlite3.connect(db, timeout=1) as conn:
            return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except sqlite3.Error:
        return 0


def test_retry_failed_redoes_only_failures(tmp_path: Path, dataset: str) -> None:
    """A timeout is an infrastructure failure: a plain rerun keeps it, --retry-failed redoes it (the limit is not
    part of the key, so a longer one lets the same run finish)."""
    def experiment(timeout_s: float) -> Path:
        return write_experiment(tmp_path / "exp.yaml", "retry", dataset, params={"n_features": 1000}, repeats=1,
                                frames=SHORT, timeout_s=timeout_s)

    sweep_dir = tmp_path / "sweep"
    first = run_sweep(experiment(0.3), sweep_dir, workers=0)
    assert first.counts == {"timeout": 1}
    plain = run_sweep(experiment(120), sweep_dir, workers=0)
    assert plain.skipped == 1 and plain.executed == 0
    retried = run_sweep(experiment(120), sweep_dir, workers=0, retry_failed=True)
    assert retried.executed == 1 and retried.counts == {"ok": 1}
    again = run_sweep(experiment(120), sweep_dir, workers=0, retry_failed=True)
    assert again.executed == 0  # ok is never retried
    rows = stored_rows(sweep_dir / "runs.sqlite")
    assert [status for _, _, status in rows] == ["timeout", "ok"] and len({k for _, k, _ in rows}) == 1
    assert load_sweep_runs(sweep_dir)[0].record.status == "ok"  # the newest row is the run's result
