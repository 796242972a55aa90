"""Fault matrix, sweeps: real `harness sweep` processes of ORB-SLAM3 with a real pool worker SIGKILLed (as the
out-of-memory killer does), a sweep SIGKILLed mid-run, and two sweeps started on one folder."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from harness.errors import ExperimentError
from harness.experiments.sweep.run import run_sweep
from harness.run.safety import rebuild_store
from tests._orphans import session_processes, session_token

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
SYSTEM = "runners.orbslam3_child"


def _experiment(path: Path, name: str, dataset: Path, repeats: int) -> Path:
    data = {"name": name, "systems": ["orbslam3"], "datasets": [str(dataset)], "repeats": repeats,
            "input": {"head": 40}, "timeout_s": 600, "memory_limit_mb": 2048, "appearance": False,
            "params": {"n_features": 1000}}  # fmt: skip
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _sweep(exp: Path, out: Path, workers: int) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "harness", "sweep", str(exp), "--out", str(out), "-j", str(workers), "-q"]
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _systems() -> dict[int, str]:
    return {pid: cmd for pid, cmd in session_processes(session_token()).items() if SYSTEM in cmd}


def _first_system(timeout_s: float = 120.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if found := _systems():
            return min(found)
        time.sleep(0.05)
    raise AssertionError("no ORB-SLAM3 process started")


def _parent(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def _rows(db: Path) -> list[tuple[str, str, str]]:
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT key, status, metrics_json FROM runs ORDER BY created_at").fetchall()


def test_sweep_survives_a_killed_pool_worker(seq_dir: Path, vocab: Path, tmp_path: Path) -> None:
    """SIGKILL one pool worker of `harness sweep -j 2` while its ORB-SLAM3 runs: that system dies within 2 s, its
    run is stored as crashed with the reason, the other runs finish on a rebuilt pool, one row per key, no
    traceback, and the sweep exits 0."""
    exp = _experiment(tmp_path / "exp.yaml", "dead_worker", seq_dir, repeats=3)
    out = tmp_path / "sweep"
    proc = _sweep(exp, out, workers=2)
    try:
        system = _first_system()
        worker = _parent(system)
        t0 = time.monotonic()
        subprocess.run(["kill", "-KILL", str(worker)], check=True)
        while system in _systems() and time.monotonic() - t0 < 5:
            time.sleep(0.02)
        assert system not in _systems() and time.monotonic() - t0 < 2.0
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr and "BrokenProcessPool" not in stderr
    rows = _rows(out / "runs.sqlite")
    assert len(rows) == 3 and len({key for key, _, _ in rows}) == 3
    crashed = [r for r in rows if r[1] == "crashed"]
    assert len(crashed) == 1 and "pool worker running it died (killed by SIGKILL" in crashed[0][2], (rows, stderr)
    assert "3 run" in stdout and not list(out.glob("runs/*/*/.*.partial"))
    assert not list((out / ".running").iterdir())
    for name in ("runs.sqlite", "runs.sqlite-wal", "runs.sqlite-shm"):  # the crashed run's folder reads back
        (out / name).unlink(missing_ok=True)
    rebuilt = rebuild_store(out)
    assert len(rebuilt.added) == 3 and not rebuilt.skipped
    assert sorted(status for _, status, _ in _rows(out / "runs.sqlite")) == sorted(s for _, s, _ in rows)


def test_killed_sweep_leaves_nothing_running_and_the_next_reclaims(seq_dir: Path, vocab: Path,
                                                                    tmp_path: Path) -> None:
    """SIGKILL of the sweep and its pool worker at once (`kill -9 -PGID`, no process left to clean up): the
    worker's ORB-SLAM3 is gone within 2 s (its parent-death signal and its guard), and the unfinished `.partial`
    folder (with its copy of the input) is reclaimed by the next sweep, which runs the run once."""
    exp = _experiment(tmp_path / "exp.yaml", "killed_sweep", seq_dir, repeats=1)
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "harness", "sweep", str(exp), "--out", str(out), "-j", "1", "-q"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    try:
        system = _first_system()
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker (the system has a session of its own)
        while system in _systems() and time.monotonic() - t0 < 5:
            time.sleep(0.02)
        assert system not in _systems() and time.monotonic() - t0 < 2.0
    finally:
        proc.kill()
        proc.wait()
    partials = list(out.glob("runs/*/*/.*.partial"))
    assert len(partials) == 1
    time.sleep(1.0)
    result = run_sweep(exp, out, workers=0)
    assert result.executed == 1 and not partials[0].exists()
    assert len(_rows(out / "runs.sqlite")) == 1


def test_killed_sweep_worker_cleans_up_after_its_sweep(seq_dir: Path, vocab: Path, tmp_path: Path) -> None:
    """SIGKILL of the sweep process alone: its pool worker notices, kills its ORB-SLAM3 and removes the run's
    unfinished folder before it exits."""
    exp = _experiment(tmp_path / "exp.yaml", "killed_sweep_only", seq_dir, repeats=1)
    out = tmp_path / "sweep"
    proc = _sweep(exp, out, workers=1)
    try:
        system = _first_system()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        while system in _systems() and time.monotonic() - t0 < 5:
            time.sleep(0.02)
        assert system not in _systems() and time.monotonic() - t0 < 2.0
    finally:
        proc.kill()
        proc.communicate()
    deadline = time.monotonic() + 5
    while list(out.glob("runs/*/*/.*.partial")) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not list(out.glob("runs/*/*/.*.partial"))


def test_second_sweep_on_one_folder_is_refused(seq_dir: Path, vocab: Path, tmp_path: Path) -> None:
    """While one sweep runs in a folder, a second one on it is refused in one line (never two rows for a key)."""
    exp = _experiment(tmp_path / "exp.yaml", "two_sweeps", seq_dir, repeats=1)
    out = tmp_path / "sweep"
    first = _sweep(exp, out, workers=1)
    try:
        _first_system()
        second = subprocess.run([sys.executable, "-m", "harness", "sweep", str(exp), "--out", str(out), "-q"],
                                cwd=REPO, capture_output=True, text=True, timeout=60)  # fmt: skip
        lines = [line for line in second.stderr.splitlines() if line.strip()]
        assert second.returncode == 2 and len(lines) == 1, second.stderr
        assert "another sweep is running in this folder" in lines[0] and str(first.pid) in lines[0]
        with pytest.raises(ExperimentError, match="another sweep is running"):
            run_sweep(exp, out, workers=0)
        stdout, stderr = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 0, stderr
    rows = _rows(out / "runs.sqlite")
    assert len(rows) == 1
    again = run_sweep(exp, out, workers=0)  # the lock is released with its sweep
    assert again.skipped == 1 and again.executed == 0


def test_ctrl_c_of_a_sweep(seq_dir: Path, vocab: Path, tmp_path: Path) -> None:
    """SIGINT to `harness sweep` (a terminal's Ctrl-C) while a run is on a pool worker: the system is gone within
    2 s, one line is printed, exit 130, no unfinished run folder and no row of an unfinished run."""
    exp = _experiment(tmp_path / "exp.yaml", "ctrl_c", seq_dir, repeats=2)
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "harness", "sweep", str(exp), "--out", str(out), "-j", "1", "-q"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    try:
        system = _first_system()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        while system in _systems() and time.monotonic() - t0 < 5:
            time.sleep(0.02)
        assert system not in _systems() and time.monotonic() - t0 < 2.0
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert proc.returncode == 130 and len(lines) == 1 and lines[0].startswith("interrupted by SIGINT"), stderr
    assert not list(out.glob("runs/*/*/.*.partial")) and not list(out.glob("runs/*/*/*"))
