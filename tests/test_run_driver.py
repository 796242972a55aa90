"""The driver output contract: writer/reader round trip, a row cut short by a crash, PLY round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.errors import BadOutputError
from harness.formats.driver_frames import DriverFramesWriter, FrameState, quat_xyzw_from_matrix, read_driver_frames
from harness.formats.ply import read_ply, write_ply


def test_round_trip_and_truncated_last_row(tmp_path: Path) -> None:
    path = tmp_path / "driver_frames.csv"
    poses = Rotation.random(3, random_state=0).as_matrix()
    with DriverFramesWriter(path) as w:
        for i in range(3):
            m = np.eye(4)
            m[:3, :3], m[:3, 3] = poses[i], [i, 2 * i, -i]
            w.write(i, 10.0 + i, "ok", 0, 50 + i, 12.5, m)
        w.write(3, 13.0, FrameState.lost, 1, 0, 3.0, None)
    with open(path, "a") as fh:
        fh.write("4,14.0,ok,1,7,2.0,1.0,2")  # the process died mid-row
    recs = read_driver_frames(path)
    assert [r.index for r in recs] == [0, 1, 2, 3] and recs[3].pose_world_from_cam is None
    assert np.allclose(recs[2].pose_world_from_cam[:3, :3], poses[2], atol=1e-7)
    assert recs[2].pose_world_from_cam[0, 3] == 2 and recs[3].segment == 1 and recs[1].tracked


def test_malformed_rows_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "driver_frames.csv"
    with DriverFramesWriter(path) as w:
        w.write(0, 1.0, "ok", 0, 5, 1.0, np.eye(4))
    text = path.read_text()
    path.write_text(text + "1,2.0,flying,0,5,1.0,,,,,,,\n")
    with pytest.raises(BadOutputError, match="line 3: unknown state 'flying'"):
        read_driver_frames(path)
    path.write_text(text + "1,2.0,ok,0,5,1.0,0,0,0,0,0,0,0\n")  # zero quaternion
    with pytest.raises(BadOutputError, match="invalid pose"):
        read_driver_frames(path)
    path.write_text(text + "1,0.5,ok,0,5,1.0,,,,,,,\n")
    with pytest.raises(BadOutputError, match="not increasing"):
        read_driver_frames(path)


def test_quaternion_from_matrix_matches_scipy() -> None:
    for q in Rotation.random(500, random_state=1).as_quat():
        q = q if q[3] >= 0 else -q
        assert np.allclose(quat_xyzw_from_matrix(Rotation.from_quat(q).as_matrix()), q, atol=1e-9)


def test_ply_binary_and_ascii(tmp_path: Path) -> None:
    pts = np.random.default_rng(0).normal(size=(100, 3))
    rgb = np.random.default_rng(1).integers(0, 256, (100, 3), dtype=np.uint8)
    p, c = read_ply(write_ply(tmp_path / "a.ply", pts, rgb))
    assert np.allclose(p, pts, atol=1e-6) and np.array_equal(c, rgb)
    ascii_ply = tmp_path / "b.ply"
    ascii_ply.write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                         "property float z\nend_header\n1 2 3\n4 5 6\n")  # fmt: skip
    p, c = read_ply(ascii_ply)
    assert p.tolist() == [[1, 2, 3], [4, 5, 6]] and c is None
