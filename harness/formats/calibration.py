"""Calibration files in any supported format: the harness's YAML (:mod:`harness.formats.calibration_yaml`), EuRoC
``sensor.yaml`` (:mod:`harness.formats.euroc_sensor`), KITTI ``calib.txt`` (:mod:`harness.formats.kitti_calib`),
DSO / TUM-mono ``camera.txt`` (:mod:`harness.formats.dso_camera`), OpenCV / ROS YAML
(:mod:`harness.formats.opencv_calib`); given or detected from the content. Each wrapped system's settings writer lives
beside its runner in ``runners/``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness.calibration import Calibration
from harness.errors import CalibrationError
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.dso_camera import from_dso_camera_txt
from harness.formats.euroc_sensor import from_euroc_sensor_yaml
from harness.formats.kitti_calib import from_kitti_calib
from harness.formats.opencv_calib import from_opencv_yaml


def load_calibration(path: str | Path, fmt: str | None = None, **kwargs: Any) -> Calibration:
    """Read a calibration in ``fmt`` (harness, euroc, kitti, dso_camera, opencv) or detected from its content."""
    path = Path(path)
    if fmt is None:
        fmt = _sniff(path)
    readers = {
        "harness": lambda: read_calibration_yaml(path),
        "euroc": lambda: from_euroc_sensor_yaml(path, **kwargs),
        "kitti": lambda: from_kitti_calib(path, **kwargs),
        "dso_camera": lambda: from_dso_camera_txt(path, **kwargs),
        "opencv": lambda: from_opencv_yaml(path, **kwargs),
    }
    if fmt not in readers:
        raise CalibrationError(f"unknown calibration format '{fmt}'", file=path, expected=", ".join(readers))
    return readers[fmt]()


def _sniff(path: Path) -> str:
    if not path.is_file():
        raise CalibrationError("calibration file not found", file=path)
    head = path.read_text(errors="replace")[:4000]
    if "P0:" in head:
        return "kitti"
    if "intrinsics:" in head and "resolution:" in head:
        return "euroc"
    if "camera_matrix" in head:
        return "opencv"
    if "fx:" in head and "width:" in head:
        return "harness"
    return "dso_camera"
