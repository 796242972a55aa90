"""harness.formats.run_frames: a run directory's frames.csv written and read back (poses joined from
trajectory.tum), and its readers in the experiments going through it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _traj_fixtures import trail

from harness.errors import ExperimentError, TrajectoryError
from harness.formats.run_frames import read_run_frames, write_run_frames
from harness.formats.tum import write_tum
from harness.run.schema import FRAME_COLUMNS, FRAMES, TRAJECTORY
from harness.types.frames import FrameTable

N = 8


def _run_dir(tmp_path: Path) -> tuple[Path, FrameTable, dict[str, np.ndarray]]:
    ref = trail(N, t0=1403636579.7636)
    valid = np.array([False, True, True, True, False, True, True, False])
    pos, quat = ref.positions.copy(), ref.quat_xyzw.copy()
    pos[~valid], quat[~valid] = np.nan, np.nan
    state = np.where(valid, "ok", "lost").astype(object)
    state[0], state[-1] = "not_initialised", "not_processed"
    table = FrameTable(np.arange(N) + 30, ref.timestamps_s, state, np.array([-1, 0, 0, 0, 0, 1, 1, -1]), pos, quat,
                       np.arange(N) * 10, np.where(valid, 2.5, np.nan))
    stats = {"luminance": np.linspace(0.2, 0.9, N), "sift_matches": np.full(N, np.nan)}
    stats["luminance"][3] = np.nan
    run = tmp_path / "run"
    run.mkdir()
    write_run_frames(run / FRAMES, table, stats)
    write_tum(run / TRAJECTORY, table.trajectory(), header=False)
    return run, table, stats


def test_round_trip_joins_the_poses(tmp_path: Path) -> None:
    run, table, stats = _run_dir(tmp_path)
    lines = (run / FRAMES).read_text().splitlines()
    assert lines[0] == ",".join((*FRAME_COLUMNS, "luminance", "sift_matches")) and len(lines) == N + 1
    assert lines[1] == f"30,{table.timestamps_s[0]:.9f},not_initialised,0,0,,-1,0.2,"
    back = read_run_frames(run)
    assert back.index.tolist() == table.index.tolist() and back.state.tolist() == table.state.tolist()
    assert back.segment.tolist() == table.segment.tolist()
    assert np.array_equal(back.timestamps_s, np.round(table.timestamps_s, 9))
    assert back.valid.tolist() == table.valid.tolist()
    assert back.reported_valid is not None and back.reported_valid.tolist() == table.valid.tolist()
    assert np.array_equal(back.positions[back.valid], table.positions[table.valid])  # %.17g trajectory.tum
    assert np.array_equal(back.n_tracked_points, np.arange(N) * 10.0)
    assert np.allclose(back.process_ms, table.process_ms, equal_nan=True)
    assert list(back.extra) == ["luminance", "sift_matches"]
    assert np.allclose(back.extra["luminance"], stats["luminance"], atol=5e-7, equal_nan=True)  # %.6g
    assert np.isnan(back.extra["sift_matches"]).all()
    no_poses = read_run_frames(run, poses=False)
    assert not no_poses.valid.any() and no_poses.reported_valid is not None and no_poses.reported_valid.sum() == 5


def test_pose_valid_wins_over_a_stray_trajectory_match(tmp_path: Path) -> None:
    run, table, _ = _run_dir(tmp_path)
    text = (run / FRAMES).read_text().splitlines()
    cells = text[2].split(",")
    cells[3] = "0"  # frame 1 says it has no pose although trajectory.tum has one at its time
    text[2] = ",".join(cells)
    (run / FRAMES).write_text("\n".join(text) + "\n")
    assert read_run_frames(run).valid.tolist()[:3] == [False, False, True]
    (run / TRAJECTORY).write_text("")  # an empty trajectory: no poses, no error
    assert not read_run_frames(run).valid.any()


def test_errors_name_the_file_and_column(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match=r"frames\.csv: frames\.csv is missing"):
        read_run_frames(tmp_path)
    (tmp_path / FRAMES).write_text("index,state\n0,ok\n")
    with pytest.raises(TrajectoryError, match="field 'timestamp': column 'timestamp' is missing"):
        read_run_frames(tmp_path)


def test_loss_model_reads_through_it(tmp_path: Path) -> None:
    from harness.experiments.failure_map.loss_model import read_run_table

    run, table, _ = _run_dir(tmp_path)
    rt = read_run_table(run)
    assert rt.run_id == "run" and rt.tracked.tolist() == table.valid.tolist()
    assert list(rt.stats) == ["n_tracked_points", "process_ms", "luminance", "sift_matches"]
    with pytest.raises(ExperimentError, match="frames.csv is missing"):
        read_run_table(tmp_path / "nowhere")
    (run / FRAMES).write_text("index,timestamp,state\n0,0.0,ok\n")
    with pytest.raises(ExperimentError, match="column 'pose_valid' is missing"):
        read_run_table(run)
