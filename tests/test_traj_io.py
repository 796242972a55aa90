"""Trajectory readers/writers round trips through tmp_path, and every bad-input error names the file and the fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _traj_fixtures import monocular_estimate, trail

from harness.errors import TrajectoryError
from harness.formats.driver_frames import read_frames_table, write_frames_table
from harness.formats.euroc import read_euroc_csv, write_euroc_csv
from harness.formats.kitti import read_kitti, write_kitti
from harness.formats.trajectory import detect_format, read_trajectory
from harness.formats.tum import read_tum, write_tum
from harness.traj.api import evaluate_trajectory
from harness.types.frames import FrameTable


def test_tum_round_trip_is_bit_exact(tmp_path: Path) -> None:
    ref = trail(500, t0=1311868164.363181)
    write_tum(tmp_path / "a.tum", ref)
    back = read_tum(tmp_path / "a.tum")
    assert np.array_equal(back.timestamps_s, ref.timestamps_s)
    assert np.array_equal(back.positions, ref.positions) and np.array_equal(back.quat_xyzw, ref.quat_xyzw)
    assert detect_format(tmp_path / "a.tum") == "tum"


def test_kitti_round_trip_with_times(tmp_path: Path) -> None:
    ref = trail(300)
    write_kitti(tmp_path / "p.txt", ref, tmp_path / "times.txt")
    back = read_kitti(tmp_path / "p.txt", tmp_path / "times.txt")
    assert np.array_equal(back.timestamps_s, ref.timestamps_s)
    assert np.allclose(back.positions, ref.positions, atol=1e-12)
    assert np.allclose(back.rotation_matrices(), ref.rotation_matrices(), atol=1e-12)
    assert np.array_equal(read_kitti(tmp_path / "p.txt").timestamps_s, np.arange(300.0))
    assert detect_format(tmp_path / "p.txt") == "kitti"


def test_euroc_round_trip_ns_and_w_first(tmp_path: Path) -> None:
    ref = trail(200, t0=1403715524.907143168)
    write_euroc_csv(tmp_path / "data.csv", ref)
    first = (tmp_path / "data.csv").read_text().splitlines()[1].split(",")
    assert first[0].isdigit() and float(first[4]) == pytest.approx(ref.quat_xyzw[0, 3])
    back = read_euroc_csv(tmp_path / "data.csv")
    assert np.allclose(back.timestamps_s, ref.timestamps_s, atol=1e-6)
    assert np.array_equal(back.positions, ref.positions) and np.array_equal(back.quat_xyzw, ref.quat_xyzw)
    assert read_trajectory(tmp_path / "data.csv").positions.shape == (200, 3)


def test_frames_csv_round_trip(tmp_path: Path) -> None:
    n = 6
    pos = np.arange(18.0).reshape(6, 3)
    quat = np.tile([0, 0, 0, 1.0], (6, 1))
    pos[[0, 3]] = np.nan
    quat[[0, 3]] = np.nan
    table = FrameTable(np.arange(n), np.arange(n) * 0.05, np.array(["not_initialised", "ok", "ok", "lost", "ok", "ok"],
                       dtype=object), np.array([0, 0, 0, 0, 1, 1]), pos, quat, np.arange(n) * 10.0, np.full(n, 3.5))
    write_frames_table(tmp_path / "driver_frames.csv", table)
    text = (tmp_path / "driver_frames.csv").read_text().splitlines()
    assert text[0] == "index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,qz,qw"
    assert text[1].endswith(",,,,,,,")
    back = read_frames_table(tmp_path / "driver_frames.csv")
    assert back.valid.tolist() == [False, True, True, False, True, True]
    assert back.state.tolist() == table.state.tolist() and back.segment.tolist() == [0, 0, 0, 0, 1, 1]
    assert np.array_equal(back.positions[back.valid], pos[table.valid])
    assert len(back.trajectory()) == 4


# ---------------------------------------------------------------- errors


def _write(path: Path, rows: list[str]) -> Path:
    path.write_text("\n".join(rows) + "\n")
    return path


def test_nan_pose_names_file_and_pose(tmp_path: Path) -> None:
    p = _write(tmp_path / "est.txt", ["0 0 0 0 0 0 0 1", "1 nan 0 0 0 0 0 1", "2 0 0 0 0 0 0 1"])
    with pytest.raises(TrajectoryError) as e:
        read_tum(p)
    assert "est.txt" in str(e.value) and "pose 1" in str(e.value) and "position" in str(e.value)


def test_unsorted_timestamps_error(tmp_path: Path) -> None:
    p = _write(tmp_path / "est.txt", ["0 0 0 0 0 0 0 1", "2 0 0 0 0 0 0 1", "1 0 0 0 0 0 0 1"])
    with pytest.raises(TrajectoryError, match=r"est\.txt.*decreasing timestamps.*sort the file"):
        read_tum(p)


def test_duplicate_timestamps_strict_error_lenient_evo_behaviour(tmp_path: Path) -> None:
    p = _write(tmp_path / "est.txt", ["0 0 0 0 0 0 0 1", "1 0 0 0 0 0 0 1", "1 1 0 0 0 0 0 1"])
    with pytest.raises(TrajectoryError, match=r"est\.txt.*duplicate timestamps at poses 1 and 2"):
        read_tum(p)
    assert len(read_tum(p, allow_duplicates=True)) == 3  # evo's behaviour, on request


def test_wrong_column_count_and_garbage(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match=r"bad\.txt.*7 values.*--ref-format"):
        read_tum(_write(tmp_path / "bad.txt", ["0 0 0 0 0 0 1", "1 0 0 0 0 0 1"]))
    with pytest.raises(TrajectoryError, match=r"junk\.txt.*line 2: 'x' is not a number"):
        read_tum(_write(tmp_path / "junk.txt", ["0 0 0 0 0 0 0 1", "x y z 0 0 0 0 1"]))
    with pytest.raises(TrajectoryError, match="does not exist"):
        read_tum(tmp_path / "missing.txt")
    with pytest.raises(TrajectoryError, match="contains no poses"):
        read_tum(_write(tmp_path / "empty.txt", ["# only a comment"]))


def test_kitti_times_count_mismatch(tmp_path: Path) -> None:
    write_kitti(tmp_path / "p.txt", trail(10))
    _write(tmp_path / "t.txt", ["0", "1"])
    with pytest.raises(TrajectoryError, match=r"p\.txt.*2 timestamps.*10 poses"):
        read_kitti(tmp_path / "p.txt", tmp_path / "t.txt")


def test_fewer_than_three_matches_suggests_t_max_diff(tmp_path: Path) -> None:
    ref = trail(100)
    est = monocular_estimate(ref).subset(slice(0, 2))
    with pytest.raises(TrajectoryError) as e:
        evaluate_trajectory(ref, est, ref_name="gt.tum", est_name="est.tum")
    msg = str(e.value)
    assert "only 2 poses" in msg and "est.tum" in msg and "--t-max-diff" in msg


def test_no_time_overlap_names_both_files() -> None:
    ref = trail(100)
    est = monocular_estimate(ref).shifted(1e4)
    with pytest.raises(TrajectoryError) as e:
        evaluate_trajectory(ref, est, ref_name="gt.tum", est_name="est.tum")
    msg = str(e.value)
    assert "no matching timestamps" in msg and "gt.tum" in msg and "est.tum" in msg and "--t-offset" in msg
    ok = evaluate_trajectory(ref, est, t_offset=-1e4)
    assert ok.n_matched == 100


def test_cli_error_is_one_line_with_exit_code(tmp_path: Path) -> None:
    import subprocess
    import sys

    write_tum(tmp_path / "gt.tum", trail(50))
    _write(tmp_path / "est.tum", ["0 0 0 0 0 0 0 1", "1 nan 0 0 0 0 0 1"])
    p = subprocess.run([sys.executable, "-m", "harness", "eval", "traj", str(tmp_path / "gt.tum"),
                        str(tmp_path / "est.tum")], capture_output=True, text=True, check=False)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "est.tum" in p.stderr and "non-finite position" in p.stderr
