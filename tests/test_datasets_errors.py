"""Each bad input is a specific error naming the file, the field and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest
from _datasets_fixtures import H, W, write_bag, write_image_folder, write_kitti, write_tum_mono, write_video

from harness.calibration import Calibration
from harness.catalog.named import open_sequence
from harness.errors import CalibrationError, ConfigError, DatasetError, FrameReadError


def test_corrupt_video(tmp_path: Path) -> None:
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"garbage" * 200)
    with pytest.raises(DatasetError, match="video cannot be opened") as exc:
        open_sequence(bad)
    assert exc.value.file == str(bad) and not isinstance(exc.value, FrameReadError)
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    with pytest.raises(DatasetError, match="broken|cannot be opened|no decodable"):
        open_sequence(empty)


def test_truncated_video_frames_are_unreadable(tmp_path: Path) -> None:
    """A stream that ends early: the missing frames are FrameReadErrors, skippable only when allowed."""
    path = write_video(tmp_path / "v.avi", n=8, fourcc="MJPG")
    seq = open_sequence(path)
    from harness.datasets.video import VideoSource

    short = write_video(tmp_path / "short.avi", n=3, fourcc="MJPG")
    src = seq.source
    assert isinstance(src, VideoSource)
    src.path = short  # the file was replaced by a shorter one after the timestamp pass
    with pytest.raises(FrameReadError, match="frame 3"):
        list(seq)
    stats: dict[str, int] = {}
    frames = list(seq.allow_unreadable().frames(stats))
    assert len(frames) == 3 and stats["skipped"] == 5


def test_unreadable_image(tmp_path: Path) -> None:
    write_image_folder(tmp_path / "f", n=4, names="ns")
    victim = sorted((tmp_path / "f").iterdir())[2]
    victim.write_bytes(b"not a png")
    seq = open_sequence(tmp_path / "f")
    with pytest.raises(FrameReadError, match="cannot be read") as exc:
        list(seq)
    assert exc.value.file == str(victim)
    stats: dict[str, int] = {}
    kept = [f.index for f in seq.allow_unreadable().frames(stats)]
    assert kept == [0, 1, 3] and stats == {"skipped": 1}


def test_missing_times_file(tmp_path: Path) -> None:
    write_image_folder(tmp_path / "f", n=3)
    with pytest.raises(DatasetError, match="times file not found") as exc:
        open_sequence(tmp_path / "f")
    assert exc.value.field == "times" and "--fps N" in exc.value.hint
    seq_dir = write_kitti(tmp_path / "k")
    (seq_dir / "times.txt").unlink()
    with pytest.raises(DatasetError):
        open_sequence(seq_dir, format="kitti")
    with pytest.raises(DatasetError, match="times file not found"):
        open_sequence(tmp_path / "f", times=tmp_path / "nope.txt")


@pytest.mark.parametrize("times,kind", [("0.0\n0.1\n0.1\n", "duplicate"), ("0.0\n0.2\n0.1\n", "non-monotonic")])
def test_bad_timestamps(tmp_path: Path, times: str, kind: str) -> None:
    write_image_folder(tmp_path / "f", n=3)
    (tmp_path / "f" / "times.txt").write_text(times)
    with pytest.raises(DatasetError, match=f"{kind} timestamps at frames 1 and 2") as exc:
        open_sequence(tmp_path / "f")
    assert (
        exc.value.file == str(tmp_path / "f" / "times.txt") and exc.value.expected == "strictly increasing timestamps"
    )


def test_times_count_mismatch(tmp_path: Path) -> None:
    root = write_tum_mono(tmp_path / "s", n=4)
    (root / "times.txt").write_text("00000 1.0 1\n00001 1.1 1\n")
    with pytest.raises(DatasetError, match="4 images in images.zip but 2 timestamps"):
        open_sequence(root)


def test_size_mismatch_names_both_sizes(tmp_path: Path) -> None:
    path = write_video(tmp_path / "v.mp4", n=3)
    cal = Calibration(width=752, height=480, fx=400, fy=400, cx=375.5, cy=239.5)
    seq = open_sequence(path, calibration=cal)
    with pytest.raises(CalibrationError, match=f"image is {W}x{H} but the calibration is for 752x480") as exc:
        next(iter(seq))
    assert exc.value.file == str(path)


def test_unknown_dataset_lists_valid_names() -> None:
    with pytest.raises(DatasetError, match="unknown dataset 'forestt'") as exc:
        open_sequence("forestt")
    for name in ("sfu_forest", "euroc", "synthetic_trail", "kitti"):
        assert name in exc.value.expected


def test_unrecognised_layout_and_missing_path(tmp_path: Path) -> None:
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(DatasetError, match="layout not recognised") as exc:
        open_sequence(tmp_path / "x.txt")
    assert "euroc: mav0/cam0" in exc.value.expected
    with pytest.raises(DatasetError, match="path not found"):
        open_sequence(tmp_path / "missing")


def test_unknown_reader_option(tmp_path: Path) -> None:
    path = write_video(tmp_path / "v.mp4", n=2)
    with pytest.raises(ConfigError, match="format 'video'") as exc:
        open_sequence(path, topik="/x")
    assert exc.value.field == "topik" and "fps" in exc.value.expected


def test_rosbag_errors(tmp_path: Path) -> None:
    path = write_bag(tmp_path / "x.bag", ros2=False, n=2)
    with pytest.raises(DatasetError, match="'/nope' is not an image topic") as exc:
        open_sequence(path, topic="/nope")
    assert exc.value.expected == "/cam0/image_raw"
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    with pytest.raises(DatasetError, match="cannot read the bag"):
        open_sequence(bad)


def test_kitti_pose_count_mismatch(tmp_path: Path) -> None:
    seq_dir = write_kitti(tmp_path)
    (tmp_path / "poses" / "04.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n")
    with pytest.raises(DatasetError, match="1 poses but 5 frames"):
        open_sequence(seq_dir)


def test_gps_csv_without_latitude(tmp_path: Path) -> None:
    from _datasets_fixtures import write_sfu

    root = write_sfu(tmp_path / "dry-a", n=2)
    (root / "navsat_fix-dry-a.csv").write_text("timestamp,foo,bar\n1,2,3\n")
    from harness.errors import TrajectoryError

    with pytest.raises(TrajectoryError, match="column not found") as exc:  # the GPS reader of harness.formats.navsat_csv
        open_sequence(root)
    assert exc.value.field == "latitude" and "navsat_fix-dry-a.csv" in str(exc.value)


def test_crop_outside_image(tmp_path: Path) -> None:
    path = write_video(tmp_path / "v.mp4", n=2)
    with pytest.raises(CalibrationError, match="outside"):
        open_sequence(path).crop((0, 0, W + 1, H))
    with pytest.raises(DatasetError, match="unknown crop"):
        open_sequence(path).crop("left-half")


def test_video_corrupt_mid_stream_is_reported(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """Zeroing one MJPEG frame ends the stream there: the frames before it are usable and a warning says so."""
    path = write_video(tmp_path / "v.avi", n=8, fourcc="MJPG")
    data = bytearray(path.read_bytes())
    soi = [i for i in range(len(data) - 1) if data[i] == 0xFF and data[i + 1] == 0xD8]
    data[soi[4] : soi[4] + 600] = b"\x00" * 600
    path.write_bytes(bytes(data))
    with caplog.at_level("WARNING", logger="harness.datasets.video"):
        seq = open_sequence(path)
    assert len(seq) == 4 and len(list(seq)) == 4
    assert "ends after 4 frames but the container announces 8" in caplog.text


def test_rosbag_unset_header_stamps(tmp_path: Path) -> None:
    path = write_bag(tmp_path / "bag2", ros2=True, n=3, zero_stamps=True)  # a driver that never fills the stamp
    with pytest.raises(DatasetError, match="unset") as exc:
        open_sequence(path)
    assert "timestamps='record'" in exc.value.hint
    assert len(open_sequence(path, timestamps="record")) == 3


def test_folder_of_videos_asks_for_one(tmp_path: Path) -> None:
    for name in ("flight1.mp4", "flight2.mp4"):
        write_video(tmp_path / name, n=2)
    with pytest.raises(DatasetError, match="folder holds 2 videos \\(flight1.mp4, flight2.mp4\\)"):
        open_sequence(tmp_path)
