"""Lockstep pacing makes a run's verdict independent of the machine's load: the same run alone and on an
overcommitted machine (the small-scale form of tests/benchmarks/bench_pacing_load.py, whose load is two CPU-bound
processes beside the run), for ORB-SLAM3 and ORB-SLAM2 at 3000 features and DSO, the systems whose realtime results
a busy machine changed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from harness.run.api import InputOptions, RunSpec, execute_run

pytestmark = pytest.mark.slow

#: 320x240: the 3000-feature runs do all their mapping in lockstep, which at 640x480 costs minutes
SIZE = (320, 240)


def hogs_to_overcommit() -> int:
    """Busy loops that, with the run and the suite's other workers (pytest-xdist's, each counted as busy), make one
    CPU-bound process more than the machine has cores: at least one."""
    others = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) - 1
    return max(1, (os.cpu_count() or 1) - others)


@contextmanager
def cpu_hogs(n: int) -> Iterator[None]:
    """``n`` busy-looping processes for the duration of the block (killed and reaped after it)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True:\n    pass\n"]) for _ in range(n)]
    try:
        time.sleep(1.0)
        yield
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def _same_verdict_quiet_and_loaded(spec: RunSpec, tmp_path: Path) -> None:
    quiet = execute_run(spec.model_copy(update={"out_root": tmp_path / "quiet"}))
    with cpu_hogs(hogs_to_overcommit()):
        loaded = execute_run(spec.model_copy(update={"out_root": tmp_path / "loaded"}))
    q, lo = quiet.metrics, loaded.metrics
    summary = (f"quiet {quiet.status} tracked {q['tracked_fraction']:.3f} ({q['runtime_s']:.0f} s, load "
               f"{q['load_average']:.1f}); loaded {loaded.status} tracked {lo['tracked_fraction']:.3f} "
               f"({lo['runtime_s']:.0f} s, load {lo['load_average']:.1f})")
    assert quiet.status == loaded.status == "ok", summary
    assert abs(q["tracked_fraction"] - lo["tracked_fraction"]) <= 0.03, summary
    assert q["pacing"] == lo["pacing"] == {"mode": "lockstep"}
    assert not [n for n in lo["score_notes"] if n.startswith("realtime")]  # lockstep runs never get the warning


def test_orbslam3_at_3000_features_same_verdict_quiet_and_loaded(tmp_path: Path) -> None:
    # 40 frames: ORB-SLAM3 initialises on the second or third, and the loaded run takes four times the quiet one's
    spec = RunSpec(system="orbslam3", dataset="synthetic_trail", params={"n_features": 3000}, appearance=False,
                   input=InputOptions(head=40, resize=SIZE), timeout_s=900, out_root=tmp_path)  # fmt: skip
    _same_verdict_quiet_and_loaded(spec, tmp_path)


@pytest.mark.docker
@pytest.mark.parametrize(("system", "params"), [("orbslam2", {"n_features": 3000}), ("dso", {})])
def test_classic_systems_same_verdict_quiet_and_loaded(classic_image, tmp_path: Path, system: str,
                                                       params: dict) -> None:  # fmt: skip
    classic_image(system)
    spec = RunSpec(system=system, dataset="synthetic_trail", params=params, backend="docker", appearance=False,
                   input=InputOptions(head=60, resize=SIZE), timeout_s=900, out_root=tmp_path)  # fmt: skip
    _same_verdict_quiet_and_loaded(spec, tmp_path)


def test_a_realtime_run_short_of_cpu_says_so(tmp_path: Path) -> None:
    """Played at 20 times real time, ORB-SLAM3 cannot keep the clock: the run is recorded as realtime and carries
    the note that its result measures the machine."""
    spec = RunSpec(system="orbslam3", dataset="synthetic_trail", input=InputOptions(head=40), appearance=False,
                   params={"pacing": "realtime", "playback_speed": 20}, timeout_s=600, out_root=tmp_path)  # fmt: skip
    rec = execute_run(spec)
    m = rec.metrics
    assert m["pacing"] == {"mode": "realtime", "playback_speed": 20.0, "idle_ratio": 0.0}
    notes = [n for n in m["score_notes"] if n.startswith("realtime run short of CPU")]
    assert notes and "frame interval of 3.3 ms" in notes[0], m["score_notes"]
    config = (Path(rec.run_dir) / "config.yaml").read_text()
    assert "mode: realtime" in config
