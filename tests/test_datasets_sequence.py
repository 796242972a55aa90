"""Sequence operations on generated and real frames: resample, skip, time range, crop, resize, grey."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from _datasets_fixtures import H, W, mean_index, write_image_folder, write_video

from harness.calibration import Calibration
from harness.catalog.named import open_sequence


@pytest.fixture()
def seq(tmp_path: Path):
    path = write_video(tmp_path / "v.avi", n=20, fps=20.0, fourcc="MJPG")
    cal = Calibration(name="c", width=W, height=H, fx=60.0, fy=62.0, cx=31.5, cy=23.5, fps=20.0)
    return open_sequence(path, calibration=cal)


def test_skip_head_time_range(seq) -> None:
    assert [f.index for f in seq.skip(17)] == [17, 18, 19]
    assert list(seq.skip(5).head(2).source_indices) == [5, 6]
    sub = seq.time_range(0.2, 0.4)
    assert list(sub.source_indices) == [4, 5, 6, 7, 8]
    assert list(seq.skip(10).time_range(0.0, 0.1).source_indices) == [10, 11]  # relative to the selection
    assert list(seq.time_range(0.9, None, relative=False).source_indices) == list(range(18, 20))
    assert sub.duration_s == pytest.approx(0.2)


def test_resample(seq) -> None:
    half = seq.resample(10.0)
    assert list(half.source_indices) == list(range(0, 20, 2))
    assert half.fps == pytest.approx(10.0)
    assert list(seq.resample(40.0).source_indices) == list(range(20))  # slower source keeps every frame
    assert [mean_index(f.image) for f in seq.resample(5.0)] == [0, 4, 8, 12, 16]


def test_resample_irregular_timestamps(tmp_path: Path) -> None:
    write_image_folder(tmp_path / "f", n=6)
    (tmp_path / "f" / "times.txt").write_text("0.0\n0.09\n0.21\n0.30\n0.42\n0.5\n")
    s = open_sequence(tmp_path / "f").resample(5.0)  # grid 0, 0.2, 0.4 -> nearest 0.0, 0.21, 0.42
    assert list(s.source_indices) == [0, 2, 4]


def test_crop_shifts_principal_point(seq) -> None:
    top = seq.crop("top-half")
    cal = top.calibration
    assert (cal.width, cal.height, cal.cx, cal.cy, cal.fx) == (W, H // 2, 31.5, 23.5, 60.0)
    img = next(iter(top)).image
    full = next(iter(seq)).image
    assert img.shape[:2] == (H // 2, W) and np.array_equal(img, full[: H // 2])
    box = seq.crop((8, 4, 32, 24))
    assert (box.calibration.cx, box.calibration.cy) == (23.5, 19.5)
    assert np.array_equal(next(iter(box)).image, full[4:28, 8:40])
    bottom = seq.crop("bottom-half").calibration
    assert bottom.cy == 23.5 - (H - H // 2)


def test_resize_scales_calibration(seq) -> None:
    small = seq.resize(32, 24)
    cal = small.calibration
    assert (cal.width, cal.height) == (32, 24)
    assert cal.fx == pytest.approx(30.0) and cal.fy == pytest.approx(31.0)
    assert cal.cx == pytest.approx((31.5 + 0.5) * 0.5 - 0.5) and cal.cy == pytest.approx(11.5)
    assert next(iter(small)).image.shape[:2] == (24, 32)
    assert seq.calibration.width == W  # the original is untouched


def test_crop_then_resize_and_grey(seq) -> None:
    s = seq.crop("top-half").resize(32, 12).grey()
    f = next(iter(s))
    assert f.image.shape == (12, 32) and f.image.dtype == np.uint8
    assert s.calibration.height == 12 and s.calibration.cy == pytest.approx((23.5 + 0.5) * 0.5 - 0.5)


def test_grey_on_real_frames_and_lazy(shared_dir: Path) -> None:
    seq = open_sequence(shared_dir / "data" / "euroc_v101_micro")
    it = iter(seq.grey().resize(376, 240))
    first = next(it)
    assert first.image.shape == (240, 376)
    ref = cv2.resize(
        cv2.imread(str(shared_dir / "data/euroc_v101_micro/mav0/cam0/data/1403715273262142976.png"), 0),
        (376, 240),
        interpolation=cv2.INTER_AREA,
    )
    assert np.array_equal(first.image, ref)
    assert seq.resample(10).skip(1).head(3).timestamps_s == pytest.approx(seq.timestamps_s[[2, 4, 6]])
