"""The run folder's one home (:mod:`harness.run.folder`): a folder written by it round-trips through its typed
readers, the sweep's crashed record is written by the same module and reads back (and validates) like a real run
of a real child process, and a run's frames are parsed once per process, then again after either file is
rewritten."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from harness.run.api import RunSpec, execute_run
from harness.run.crashed import write_crashed_run
from harness.run.folder import RunFolder, frames_cache_info, validate_run_dir
from harness.run.model import RunRecord
from harness.run.safety import record_from_run_dir
from harness.run.schema import REQUIRED_FILES, RunMetrics
from harness.types.trajectory import Trajectory
from runners import registry
from tests._run_fixtures import TEST_RUNNERS, write_tiny_sequence


@pytest.fixture(scope="module")
def oracle_run(tmp_path_factory: pytest.TempPathFactory) -> RunRecord:
    """One real run of the test oracle (a child process) on 30 generated frames."""
    tmp = tmp_path_factory.mktemp("folder")
    tiny = write_tiny_sequence(tmp / "tiny", n=30)
    with pytest.MonkeyPatch.context() as mp:
        for cls in TEST_RUNNERS:
            mp.setitem(registry.SYSTEMS, cls.name, cls)
        return execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp / "runs", appearance=False))


def test_a_folder_written_by_the_module_round_trips(oracle_run: RunRecord, tmp_path: Path) -> None:
    """The typed parts of a real run, written into a new folder, read back equal and byte for byte the same;
    appearance columns, keyframes, coloured points and the log's system sections come back too."""
    from harness.run.contract import ExecOutcome, SystemOutput

    src = RunFolder(oracle_run.run_dir)
    config, metrics, frames = src.config(), src.metrics(), src.frames()
    assert metrics.status.value == "ok" and len(frames) == 30 and int(frames.valid.sum()) == 27
    dst = RunFolder(tmp_path / "copy")
    dst.path.mkdir()
    brightness = np.linspace(0.1, 0.9, len(frames))
    dst.write_frames(frames, {"brightness": brightness})
    points = np.random.default_rng(0).normal(size=(40, 3))
    colours = np.full((40, 3), 200, dtype=np.uint8)
    traj = frames.trajectory()
    keyframes = Trajectory(traj.timestamps_s[::5], traj.positions[::5], traj.quat_xyzw[::5])
    dst.write_outputs(frames, SystemOutput(frames=[], keyframes=keyframes, points=points, colours=colours))
    dst.write_metrics(metrics)
    dst.write_config(config)
    (tmp_path / "out.log").write_text("the system's line\n")
    (tmp_path / "err.log").write_text("")
    dst.write_log(["run copy"], ExecOutcome(0, None, False, False, 1.0, 10.0, tmp_path / "out.log",
                                            tmp_path / "err.log"), ["status ok"])  # fmt: skip
    assert dst.config_path.read_bytes() == src.config_path.read_bytes()
    assert dst.metrics_path.read_bytes() == src.metrics_path.read_bytes()
    assert dst.trajectory_path.read_bytes() == src.trajectory_path.read_bytes()
    assert dst.config() == config and dst.metrics() == metrics
    back = dst.frames()
    np.testing.assert_array_equal(back.positions, frames.positions)
    np.testing.assert_array_equal(back.state, frames.state)
    np.testing.assert_allclose(back.extra["brightness"], brightness, rtol=1e-5)
    read_points = dst.points()
    assert read_points is not None and read_points[1] is not None
    np.testing.assert_allclose(read_points[0], points, rtol=1e-6)
    np.testing.assert_array_equal(read_points[1], colours)
    back_keyframes = dst.keyframes()
    assert back_keyframes is not None and src.keyframes() is None
    np.testing.assert_allclose(back_keyframes.positions, keyframes.positions, atol=1e-6)
    np.testing.assert_allclose(dst.trajectory().positions, traj.positions, atol=1e-6)
    assert dst.system_output() == "the system's line\n" + "\n"  # stdout, stderr
    assert dst.dataset_path() == config.dataset.path and src.points() is None
    validate_run_dir(dst.path)


def test_the_crashed_record_is_a_run_folder_like_any_other(oracle_run: RunRecord, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The sweep's dead-worker record (written by harness.run.crashed through RunFolder) has every required file,
    validates against the schema, and reads back through the store's rebuild reader as the real run does."""
    for cls in TEST_RUNNERS:
        monkeypatch.setitem(registry.SYSTEMS, cls.name, cls)
    normal = RunFolder(oracle_run.run_dir)
    spec = RunSpec.model_validate(normal.config().spec).model_copy(update={"out_root": tmp_path / "runs"})
    rec = write_crashed_run(spec, oracle_run.key, oracle_run.repeat, "the pool worker running it died")
    crashed = RunFolder(rec.run_dir)
    assert {p.name for p in crashed.path.iterdir()} == set(REQUIRED_FILES)
    for folder in (normal, crashed):
        config, metrics = validate_run_dir(folder.path)
        assert isinstance(metrics, RunMetrics) and config.system.name == "test_oracle"
    config, metrics = crashed.validate()
    assert metrics.status.value == "crashed" and metrics.failure == "the pool worker running it died"
    assert config.run.key == oracle_run.key and config.spec["params"] == normal.config().spec["params"]
    assert len(crashed.frames()) == 0 and len(crashed.trajectory()) == 0 and crashed.system_output() == ""
    assert "status crashed: the pool worker running it died" in crashed.log_path.read_text()
    back, real = record_from_run_dir(crashed.path), record_from_run_dir(normal.path)
    assert (back.run_id, back.key, back.status, back.metrics) == (rec.run_id, rec.key, "crashed", rec.metrics)
    assert (back.params_hash, back.system, back.dataset) == (real.params_hash, real.system, real.dataset)
    assert real.status == "ok" and real.metrics == oracle_run.metrics


def test_frames_are_parsed_once_and_again_after_a_rewrite(oracle_run: RunRecord, tmp_path: Path) -> None:
    """Two readers of one run share one parsed, read-only table; rewriting frames.csv or trajectory.tum is seen."""
    src = RunFolder(oracle_run.run_dir)
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    frames = src.frames()
    folder.write_frames(frames, None)
    folder.write_outputs(frames, None)
    before = frames_cache_info()
    first = folder.frames()
    assert RunFolder(Path(os.path.relpath(folder.path))).frames() is first  # the same folder by another path
    after = frames_cache_info()
    assert (after.parses - before.parses, after.hits - before.hits) == (1, 1)
    with pytest.raises(ValueError, match="read-only"):
        first.positions[0] = 0.0
    assert folder.frames(poses=False) is not first and not np.isfinite(folder.frames(poses=False).positions).any()
    short = src.frames()
    keep = np.arange(len(short)) < 10
    folder.write_frames(type(short)(short.index[keep], short.timestamps_s[keep], short.state[keep],
                                    short.segment[keep], short.positions[keep], short.quat_xyzw[keep]), None)
    rewritten = folder.frames()
    assert rewritten is not first and len(rewritten) == 10
    folder.trajectory_path.write_text("")  # a rewritten trajectory alone is seen too: no poses now
    assert not folder.frames().valid.any() and rewritten.valid.any()
    assert frames_cache_info().parses - before.parses == 4
