"""harness.formats.tum: the one TUM reader (strict and lenient modes) and writer, on files written in tmp_path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _traj_fixtures import trail

from harness.errors import TrajectoryError
from harness.formats.tum import read_tum, write_tum

ROW = "0 1 2 3 0 0 0 1"


def _write(path: Path, rows: list[str]) -> Path:
    path.write_text("\n".join(rows) + "\n")
    return path


def test_round_trip_is_bit_exact_with_and_without_header(tmp_path: Path) -> None:
    ref = trail(200, t0=1311868164.363181)
    for header in (True, False):
        path = write_tum(tmp_path / f"h{header}.tum", ref, header=header)
        lines = path.read_text().splitlines()
        assert lines[0].startswith("# timestamp tx ty tz qx qy qz qw") == header
        assert len(lines) == 200 + header
        back = read_tum(path)
        assert np.array_equal(back.timestamps_s, ref.timestamps_s)
        assert np.array_equal(back.positions, ref.positions) and np.array_equal(back.quat_xyzw, ref.quat_xyzw)


def test_strict_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match=r"seven\.txt.*rows have 7 values.*8 values per line"):
        read_tum(_write(tmp_path / "seven.txt", ["0 0 0 0 0 0 1"]))
    with pytest.raises(TrajectoryError, match=r"junk\.txt.*line 2: 'x' is not a number"):
        read_tum(_write(tmp_path / "junk.txt", [ROW, "x y z 0 0 0 0 1"]))
    with pytest.raises(TrajectoryError, match="file does not exist"):
        read_tum(tmp_path / "missing.txt")
    with pytest.raises(TrajectoryError, match="contains no poses"):
        read_tum(_write(tmp_path / "empty.txt", ["# a comment only"]))
    with pytest.raises(TrajectoryError, match=r"scaled\.txt.*1 of 2 quaternions are not unit \(first: line 2"):
        read_tum(_write(tmp_path / "scaled.txt", [ROW, "1 0 0 0 0 0 0 2"]))
    with pytest.raises(TrajectoryError, match="decreasing timestamps"):
        read_tum(_write(tmp_path / "back.txt", ["1 0 0 0 0 0 0 1", ROW]))
    dup = _write(tmp_path / "dup.txt", [ROW, ROW])
    with pytest.raises(TrajectoryError, match="duplicate timestamps"):
        read_tum(dup)
    assert len(read_tum(dup, allow_duplicates=True)) == 2
    png = tmp_path / "image.tum"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    with pytest.raises(TrajectoryError, match="is a binary file"):
        read_tum(png)


def test_commas_and_frame_id_options(tmp_path: Path) -> None:
    comma = _write(tmp_path / "gt.csv", ["0,1,2,3,0,0,0,1", "1, 2, 3, 4, 0, 0, 0, 1"])
    with pytest.raises(TrajectoryError, match="line 1: '0,1,2,3,0,0,0,1' is not a number"):
        read_tum(comma)
    assert read_tum(comma, commas=True).positions.tolist() == [[1, 2, 3], [2, 3, 4]]
    ids = _write(tmp_path / "ids.txt", ["7 0 1 2 3 0 0 0 1", "8 1 2 3 4 0 0 0 1"])
    with pytest.raises(TrajectoryError, match="rows have 9 values"):
        read_tum(ids)
    assert read_tum(ids, frame_id=True).timestamps_s.tolist() == [0.0, 1.0]


def test_lenient_mode_for_native_system_output(tmp_path: Path) -> None:
    assert read_tum(tmp_path / "absent.txt", lenient=True) is None
    assert read_tum(_write(tmp_path / "empty.txt", ["# no poses"]), lenient=True) is None
    rows = ["2 2 0 0 0 0 0 2", "1 1 0 0 0 0 0 1", "2 9 9 9 0 0 0 1", "1.5 1.5 0 0 0 0 1 0"]
    traj = read_tum(_write(tmp_path / "native.txt", rows), lenient=True)
    assert traj is not None
    assert traj.timestamps_s.tolist() == [1.0, 1.5, 2.0]  # sorted, the repeated time 2 kept once (first row)
    assert traj.positions[:, 0].tolist() == [1.0, 1.5, 2.0]
    assert np.allclose(np.linalg.norm(traj.quat_xyzw, axis=1), 1.0)  # the scaled quaternion is normalised
    with pytest.raises(TrajectoryError, match=r"bad\.txt.*line 2: not numbers"):
        read_tum(_write(tmp_path / "bad.txt", [ROW, "1 a 0 0 0 0 0 1"]), lenient=True)
    with pytest.raises(TrajectoryError, match=r"short\.txt.*line 1: 3 values.*8 finite values"):
        read_tum(_write(tmp_path / "short.txt", ["1 2 3"]), lenient=True)
    with pytest.raises(TrajectoryError, match=r"nan\.txt.*line 1: 8 values"):
        read_tum(_write(tmp_path / "nan.txt", ["0 nan 0 0 0 0 0 1"]), lenient=True)
    with pytest.raises(TrajectoryError, match=r"line 1: 3 values.*8 or 9 values"):
        read_tum(_write(tmp_path / "svo.txt", ["1 2 3"]), lenient=True, frame_id=True)
    svo = read_tum(_write(tmp_path / "svo_pro.txt", ["4 " + ROW, "1 2 0 0 0 0 0 1"]), lenient=True, frame_id=True)
    assert svo is not None and svo.timestamps_s.tolist() == [0.0, 1.0]  # 9 values: id dropped; 8 values kept
