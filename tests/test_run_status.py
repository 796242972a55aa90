"""Status classification on real child processes: ok, lost, crashed (signal, exit code), timeout, oom, bad_output,
plus the run directory schema on every outcome."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.errors import ConfigError, RunnerError
from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.schema import validate_run_dir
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
