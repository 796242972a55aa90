"""OpenCV calibration output and ROS ``camera_info`` YAML (``camera_matrix``, ``distortion_coefficients``,
``image_width``/``image_height``; ``%YAML:1.0`` files with ``!!opencv-matrix`` accepted), read into
:class:`harness.calibration.Calibration` (the same pixel convention: the centre of the top-left pixel is (0, 0))."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError
from harness.formats.calib_fields import matrix, numbers, require
from harness.formats.opencv_yaml import load_yaml_tolerant

_OPENCV_DIST = {
    "plumb_bob": DistortionModel.radtan,
    "radtan": DistortionModel.radtan,
    "rational_polynomial": None,
    "equidistant": DistortionModel.equidistant,
    "fisheye": DistortionModel.equidistant,
}


def from_opencv_yaml(path: str | Path, name: str = "") -> Calibration:
    """OpenCV calibration output (``camera_matrix``, ``distortion_coefficients``, ``image_width``/``image_height``;
    ``fisheye_model: 1`` or ``fisheye: true`` for the equidistant model) or a ROS ``camera_info`` YAML (the same
    keys plus ``distortion_model``); ``%YAML:1.0`` files with ``!!opencv-matrix`` are accepted."""
    path = Path(path)
    data = load_yaml_tolerant(path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=path)
    K = matrix(require(data, "camera_matrix", path), path, "camera_matrix", (3, 3))
    size = [data.get("image_width", data.get("width")) or 0, data.get("image_height", data.get("height")) or 0]
    w, h = (int(v) for v in numbers(size, path, "image_width/image_height", 2, "positive integers"))
    if w <= 0 or h <= 0:
        raise CalibrationError(
            "image size missing", file=path, field="image_width/image_height", expected="positive integers"
        )
    raw = data.get("distortion_coefficients", data.get("dist_coeffs"))
    coeffs = np.zeros(0) if raw is None else numbers(raw, path, "distortion_coefficients")
    fisheye = data.get("fisheye") or data.get("fisheye_model")  # the latter from OpenCV's camera_calibration sample
    model_name = str(data.get("distortion_model", "equidistant" if fisheye else "plumb_bob"))
    dist = _OPENCV_DIST.get(model_name)
    if dist is None:
        raise CalibrationError(
            f"distortion model '{model_name}' is not supported",
            file=path,
            field="distortion_model",
            expected="plumb_bob, equidistant",
        )
    if not np.any(coeffs):
        dist, coeffs = DistortionModel.none, np.zeros(0)
    elif dist == DistortionModel.radtan:
        if len(coeffs) > 5 and np.any(coeffs[5:]):
            raise CalibrationError(
                f"{len(coeffs)} non-zero coefficients",
                file=path,
                field="distortion_coefficients",
                expected="k1 k2 p1 p2 [k3]",
            )
        coeffs = coeffs[:5] if len(coeffs) >= 5 and coeffs[4] != 0 else coeffs[:4]
    fps = data.get("fps")
    return Calibration.from_dict(
        {
            "name": name or path.stem,
            "width": w,
            "height": h,
            "fx": K[0, 0],
            "fy": K[1, 1],
            "cx": K[0, 2],
            "cy": K[1, 2],
            "distortion": dist.value,
            "distortion_coeffs": [float(c) for c in coeffs],
            "fps": float(fps) if fps else None,
        },
        source=path,
    )
