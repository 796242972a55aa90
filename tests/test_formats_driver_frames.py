"""harness.formats.driver_frames: the driver contract's per-frame file, written and read back in tmp_path."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.errors import BadOutputError, TrajectoryError
from harness.formats.driver_frames import (
    DRIVER_HEADER,
    DriverFramesWriter,
    FrameState,
    matrix_from_quat_xyzw,
    quat_xyzw_from_matrix,
    read_driver_frames,
    read_frames_table,
    write_frames_table,
)
from harness.types.frames import FrameTable

REPO = Path(__file__).resolve().parents[1]


def test_imports_with_numpy_only() -> None:
    code = ("import sys, harness.formats.driver_frames; "
            "print(sorted(m for m in ('pydantic', 'scipy', 'cv2') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_quaternion_helpers_match_scipy() -> None:
    rots = Rotation.random(200, random_state=3)
    for r in rots:
        q = quat_xyzw_from_matrix(r.as_matrix())
        ref = r.as_quat()
        assert q[3] >= 0 and np.allclose(q, ref if ref[3] >= 0 else -ref, atol=1e-12)
        assert np.allclose(matrix_from_quat_xyzw(ref * 3.0), r.as_matrix(), atol=1e-12)  # normalised first


def test_writer_records_and_table_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "driver_frames.csv"
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix()
    pose[:3, 3] = [1.0, -2.0, 0.5]
    with DriverFramesWriter(path) as w:
        w.write(0, 0.0, FrameState.not_initialised, 0, 0, 1.5, None)
        w.write(1, 0.05, "ok", 0, 120, 2.25, pose)
        w.write(2, 0.1, FrameState.lost, 0, 3, float("nan"), np.full((4, 4), np.nan))  # non-finite: no pose
        w.write(3, 0.15, FrameState.ok, 1, 80, 3.0, pose)
    lines = path.read_text().splitlines()
    assert lines[0] == DRIVER_HEADER and lines[1].endswith(",1.500,,,,,,,")
    recs = read_driver_frames(path)
    assert [r.index for r in recs] == [0, 1, 2, 3] and [r.segment for r in recs] == [0, 0, 0, 1]
    assert [r.tracked for r in recs] == [False, True, False, True]
    assert recs[1].n_tracked_points == 120 and recs[1].process_ms == 2.25 and np.isnan(recs[2].process_ms)
    assert recs[1].pose_world_from_cam is not None
    assert np.allclose(recs[1].pose_world_from_cam, pose, atol=1e-8)
    table = read_frames_table(path)
    assert table.valid.tolist() == [False, True, False, True]
    assert table.state.tolist() == ["not_initialised", "ok", "lost", "ok"]
    again = write_frames_table(tmp_path / "again.csv", table)
    assert again.read_text() == path.read_text()  # the same text: one row format for both writers


def test_table_writer_leaves_unknown_points_empty(tmp_path: Path) -> None:
    table = FrameTable(np.arange(2), np.array([0.0, 0.1]), np.array(["ok", "ok"], dtype=object), np.zeros(2),
                       np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))  # n_tracked_points, process_ms unknown
    path = write_frames_table(tmp_path / "d.csv", table)
    assert path.read_text().splitlines()[1] == "0,0.000000000,ok,0,,nan,0,0,0,0,0,0,1"
    recs = read_driver_frames(path)
    assert recs[0].n_tracked_points == 0 and np.isnan(recs[0].process_ms)


def _body(tmp_path: Path, rows: list[str], header: str = DRIVER_HEADER) -> Path:
    path = tmp_path / "driver_frames.csv"
    path.write_text(header + "\n" + "".join(r + "\n" for r in rows))
    return path


GOOD = "0,0.0,ok,0,10,1.0,0,0,0,0,0,0,1"


def test_malformed_files_raise_bad_output_naming_the_line(tmp_path: Path) -> None:
    with pytest.raises(BadOutputError, match="the system wrote no per-frame output"):
        read_driver_frames(tmp_path / "absent.csv")
    with pytest.raises(BadOutputError, match="field 'header': wrong header"):
        read_driver_frames(_body(tmp_path, [GOOD], header="index,timestamp"))
    with pytest.raises(BadOutputError, match=r"line 3: 5 columns \(expected 13"):
        read_driver_frames(_body(tmp_path, [GOOD, "1,0.1,ok,0,1"]))
    with pytest.raises(BadOutputError, match="line 2: unknown state 'fine'"):
        read_driver_frames(_body(tmp_path, ["0,0.0,fine,0,10,1.0,,,,,,,"]))
    with pytest.raises(BadOutputError, match="line 2: invalid pose"):
        read_driver_frames(_body(tmp_path, ["0,0.0,ok,0,10,1.0,0,0,0,0,0,0,2"]))
    with pytest.raises(BadOutputError, match="line 2: invalid literal"):
        read_driver_frames(_body(tmp_path, ["x,0.0,ok,0,10,1.0,,,,,,,"]))
    with pytest.raises(BadOutputError, match=r"timestamps not increasing at frame 1 \(0.0 then 0.0\)"):
        read_driver_frames(_body(tmp_path, [GOOD, "1,0.0,ok,0,10,1.0,0,0,0,0,0,0,1"]))


def test_truncated_last_line_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "driver_frames.csv"
    path.write_text(DRIVER_HEADER + "\n" + GOOD + "\n" + "1,0.1,ok,0,1")  # the process died mid-row
    assert [r.index for r in read_driver_frames(path)] == [0]


def test_table_reader_errors_are_trajectory_errors(tmp_path: Path) -> None:
    png = tmp_path / "frames.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(32))
    with pytest.raises(TrajectoryError, match="is a binary file"):
        read_frames_table(png)
    with pytest.raises(TrajectoryError, match="line 2: unknown state"):
        read_frames_table(_body(tmp_path, ["0,0.0,fine,0,10,1.0,,,,,,,"]))
