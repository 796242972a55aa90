"""Rectifying a distorted camera (ROVER's T265 fisheye) to a pinhole with the same intrinsics."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.datasets.canonical import ImageListSource
from harness.datasets.rectify import rectified
from harness.datasets.sequence import Sequence
from runners.orbslam2 import to_orbslam2_settings


def test_rectify_fisheye_to_pinhole(tmp_path: Path) -> None:
    """A point seen by an equidistant camera lands, after rectification, where the pinhole with the same
    intrinsics sees it."""
    fish = Calibration(name="T265 left", width=160, height=120, fx=70.0, fy=70.0, cx=79.5, cy=59.5, fps=30.0,
                       distortion=DistortionModel.equidistant, distortion_coeffs=[-0.0075, 0.045, -0.043, 0.008])
    point = np.array([[[0.9, -0.6, 1.0]]])  # 3-D, camera frame, 47 degrees off axis
    uv, _ = cv2.fisheye.projectPoints(point, np.zeros(3), np.zeros(3), fish.K, np.asarray(fish.distortion_coeffs))
    img = np.zeros((120, 160), np.uint8)
    cv2.circle(img, (int(round(uv[0, 0, 0])), int(round(uv[0, 0, 1]))), 2, 255, -1)
    cv2.imwrite(str(tmp_path / "0.png"), img)
    seq = rectified(Sequence(ImageListSource(tmp_path, [tmp_path / "0.png"], np.zeros(1)), fish))
    out = next(iter(seq)).image
    ys, xs = np.nonzero(out > 64)
    want = fish.K @ point[0, 0] / point[0, 0, 2]
    assert abs(xs.mean() - want[0]) < 1.0 and abs(ys.mean() - want[1]) < 1.0
    assert abs(uv[0, 0, 0] - want[0]) > 3  # the fisheye moved it: the test would see a missing remap
    assert seq.calibration.distortion == DistortionModel.none and "rectified from equidistant" in seq.calibration.name
    assert "Camera.k1: 0.0" in to_orbslam2_settings(seq.calibration)  # now a system without fisheye takes it
