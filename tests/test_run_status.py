"""Status classification on real child processes: ok, lost, late_init, crashed (signal, exit code), timeout, oom,
bad_output, plus the run directory schema on every outcome; the lost / late_init rule on generated frame tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.errors import ConfigError, RunnerError
from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.contract import SYSTEM_OUTCOMES, ExecOutcome, RunStatus
from harness.run.folder import validate_run_dir
from harness.run.status import classify
from harness.traj.tracking import tracking_stats
from runners import registry
from tests._run_fixtures import TEST_RUNNERS, write_tiny_sequence


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=30)


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    for cls in TEST_RUNNERS:
        monkeypatch.setitem(registry.SYSTEMS, cls.name, cls)


def _run(system: str, tiny: Path, out: Path, **kw) -> object:
    spec = RunSpec(system=system, dataset=str(tiny), out_root=out, appearance=False, **kw)
    return execute_run(spec)


def test_ok_run_scores_and_validates(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_oracle", tiny, tmp_path)
    assert rec.status == "ok"
    m = rec.metrics
    assert m["n_frames"] == 30 and m["n_tracked"] == 27 and m["init_frame"] == 3
    assert m["ate_sim3_rmse"] == pytest.approx(0.0, abs=1e-6)  # the oracle is the GT at half scale: Sim(3) undoes it
    assert m["ate_coverage"] == pytest.approx(0.9)
    config, metrics = validate_run_dir(rec.run_dir)
    assert config.system.name == "test_oracle" and metrics.status.value == "ok"
    assert config.dataset.materialised is False  # an unmodified canonical dir is read in place
    assert (rec.run_dir / "trajectory.tum").read_text().count("\n") == 27


def test_lost_below_threshold(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_oracle", tiny, tmp_path, params={"tracked_from": 0.0, "tracked_until": 0.3})
    assert rec.status == "lost" and rec.metrics["tracked_fraction"] == pytest.approx(0.3)
    assert rec.metrics["n_losses"] == 1
    rec2 = _run("test_oracle", tiny, tmp_path, params={"tracked_from": 0.0, "tracked_until": 0.3}, lost_below=0.2)
    assert rec2.status == "ok"


def test_late_start_that_tracks_to_the_end_is_late_init(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_oracle", tiny, tmp_path, params={"tracked_from": 0.6})
    m = rec.metrics
    assert rec.status == "late_init" and m["init_frame"] == 18 and m["n_losses"] == 0
    assert m["failure"] == ("initialised late, at frame 18 of 30, then tracked every frame to the end: 40.0% of "
                            "frames, below the 50% threshold")
    _, metrics = validate_run_dir(rec.run_dir)
    assert metrics.status is RunStatus.late_init
    # the same start, then tracking stops before the end: lost
    lost = _run("test_oracle", tiny, tmp_path, params={"tracked_from": 0.6, "tracked_until": 0.9})
    assert lost.status == "lost" and lost.metrics["n_losses"] == 1


_CLEAN_EXIT = ExecOutcome(exit_code=0, signal=None, timed_out=False, oom=False, wall_s=1.0, peak_rss_mb=10.0,
                          stdout_path=Path("stdout.txt"), stderr_path=Path("stderr.txt"))


def _classify_table(valid: list[int], segment: list[int] | None = None, lost_below: float = 0.5) -> RunStatus:
    """The status of a clean exit whose frame table has these pose validity flags (and segment ids)."""
    t = tracking_stats(np.asarray(valid, dtype=bool), None if segment is None else np.asarray(segment))
    return classify(_CLEAN_EXIT, None, t.n_tracked, t.n_frames, lost_below, n_losses=t.n_losses)[0]


def test_lost_and_late_init_on_frame_tables() -> None:
    park = [0] * 28 + [1] * 21  # the park clip: initialised at frame 28 of 49, never lost track
    assert _classify_table(park) is RunStatus.late_init
    assert _classify_table(park, lost_below=0.4) is RunStatus.ok  # above the threshold the start does not matter
    assert _classify_table([1] * 21 + [0] * 28) is RunStatus.lost  # tracked from the start, lost for good
    assert _classify_table([0] * 28 + [1] * 10 + [0] + [1] * 10) is RunStatus.lost  # late, and one gap
    # late, then a reset into a new map without a visible gap: tracking stopped, so lost
    assert _classify_table(park, [0] * 38 + [1] * 11) is RunStatus.lost
    assert _classify_table([0] * 49) is RunStatus.not_initialised
    # without the loss count (an older caller) a short run stays lost
    assert classify(_CLEAN_EXIT, None, 21, 49, 0.5)[0] is RunStatus.lost
    assert "late_init" in SYSTEM_OUTCOMES  # an outcome of the system, never retried as a harness failure


def test_not_initialised(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_oracle", tiny, tmp_path, params={"tracked_from": 1.0})
    assert rec.status == "not_initialised" and rec.metrics["init_frame"] is None
    validate_run_dir(rec.run_dir)


def test_segfault_is_crashed_and_keeps_frames(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_segfault", tiny, tmp_path)
    assert rec.status == "crashed" and rec.metrics["signal"] == 11
    rows = (rec.run_dir / "frames.csv").read_text().splitlines()[1:]
    assert [r.split(",")[2] for r in rows[:4]] == ["not_initialised", "not_initialised", "not_initialised", "not_processed"]
    validate_run_dir(rec.run_dir)


def test_exit_code_is_crashed(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_exit3", tiny, tmp_path)
    assert rec.status == "crashed" and rec.metrics["exit_code"] == 3
    assert rec.metrics["n_tracked"] == 27  # everything written before the exit is kept


def test_hang_is_timeout(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_hang", tiny, tmp_path, timeout_s=1.5)
    assert rec.status == "timeout"
    assert 1.5 <= rec.metrics["runtime_s"] < 6
    # the limit and the time the stop took are told apart (the kill grace is not part of the limit)
    assert rec.metrics["failure"].startswith("wall-clock limit of 1.5 s reached; stopping the system took ")
    assert f"(it ended at {rec.metrics['runtime_s']:.1f} s)" in rec.metrics["failure"]
    validate_run_dir(rec.run_dir)


def test_memory_hog_is_oom(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_memhog", tiny, tmp_path, memory_limit_mb=300)
    assert rec.status == "oom"
    assert rec.metrics["signal"] == 9 and rec.metrics["peak_rss_mb"] > 250


def test_allocation_failure_is_oom(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_allocfail", tiny, tmp_path)
    assert rec.status == "oom" and rec.metrics["exit_code"] == 1


def test_malformed_output_is_bad_output(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_malformed", tiny, tmp_path)
    assert rec.status == "bad_output"
    assert "columns" in rec.metrics["failure"] and "driver_frames.csv" in rec.metrics["failure"]
    validate_run_dir(rec.run_dir)


def test_missing_output_is_bad_output(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_silent", tiny, tmp_path)
    assert rec.status == "bad_output" and "no per-frame output" in rec.metrics["failure"]
    assert "did nothing" in (rec.run_dir / "log.txt").read_text()


def test_transformed_input_is_materialised(tiny: Path, tmp_path: Path) -> None:
    rec = _run("test_oracle", tiny, tmp_path, input=InputOptions(skip=5, head=20))
    config, metrics = validate_run_dir(rec.run_dir)
    assert config.dataset.materialised and metrics.n_frames == 20
    first = (rec.run_dir / "frames.csv").read_text().splitlines()[1]
    assert first.startswith("5,")  # frames.csv keeps the source frame index
    assert not (rec.run_dir / "work" / "input").exists()  # materialised images are removed after the run


def test_bad_params_and_system_are_refused(tiny: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="n_featurs"):
        _run("orbslam3", tiny, tmp_path, params={"n_featurs": 10})
    with pytest.raises(RunnerError, match="orbslam3"):
        _run("orbslam4", tiny, tmp_path)
    with pytest.raises(RunnerError, match="docker"):
        _run("test_oracle", tiny, tmp_path, backend="docker")


def test_store_row_matches_metrics(tiny: Path, tmp_path: Path) -> None:
    from harness.run.store import ResultsStore

    rec = _run("test_oracle", tiny, tmp_path)
    with ResultsStore.under(tmp_path) as store:
        got = store.get_by_key(rec.key)
    assert got is not None and got.run_id == rec.run_id
    assert got.metrics == json.loads((rec.run_dir / "metrics.json").read_text())
