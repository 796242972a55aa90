"""EuRoC / ASL camera ``sensor.yaml``: ``intrinsics`` [fu fv cu cv] (pixels), ``resolution``,
``distortion_model`` and ``distortion_coefficients``, ``rate_hz``, ``T_BS`` (body-from-camera, row-major 4x4), read
into :class:`harness.calibration.Calibration` (OpenCV pixel convention: the centre of the top-left pixel is (0, 0))."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError
from harness.formats.calib_fields import matrix, numbers, require
from harness.formats.opencv_yaml import load_yaml_tolerant

_EUROC_DISTORTION = {
    "radial-tangential": DistortionModel.radtan,
    "radtan": DistortionModel.radtan,
    "plumb_bob": DistortionModel.radtan,
    "equidistant": DistortionModel.equidistant,
    "fisheye": DistortionModel.equidistant,
    "none": DistortionModel.none,
}


def from_euroc_sensor_yaml(path: str | Path, name: str = "") -> Calibration:
    """EuRoC/ASL ``sensor.yaml``: intrinsics [fu fv cu cv], resolution, distortion, rate_hz, T_BS (body-from-cam)."""
    path = Path(path)
    data = load_yaml_tolerant(path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=path)
    model = str(data.get("camera_model", "pinhole"))
    if model != "pinhole":
        raise CalibrationError(
            f"camera_model '{model}' is not supported", file=path, field="camera_model", expected="pinhole"
        )
    intr = numbers(require(data, "intrinsics", path), path, "intrinsics", 4, "[fu, fv, cu, cv]")
    res = numbers(require(data, "resolution", path), path, "resolution", 2, "[width, height]")
    dist_name = str(data.get("distortion_model", "none"))
    if dist_name not in _EUROC_DISTORTION:
        raise CalibrationError(
            f"unknown distortion model '{dist_name}'",
            file=path,
            field="distortion_model",
            expected=", ".join(_EUROC_DISTORTION),
        )
    dist = _EUROC_DISTORTION[dist_name]
    coeffs = (numbers(data.get("distortion_coefficients", []), path, "distortion_coefficients").tolist()
              if dist != DistortionModel.none else [])
    T = matrix(data["T_BS"], path, "T_BS", (4, 4)).tolist() if "T_BS" in data else None
    try:
        return _euroc_calibration(data, path, name, intr, res, dist, coeffs, T)
    except CalibrationError as exc:  # name the file's own key
        if exc.field != "T_body_cam":
            raise
        raise CalibrationError(exc.message.replace("T_body_cam", "T_BS"), file=path, field="T_BS",
                               expected=exc.expected, hint=exc.hint) from None  # fmt: skip


def _euroc_calibration(data: dict, path: Path, name: str, intr: np.ndarray, res: np.ndarray,
                       dist: DistortionModel, coeffs: list[float], T: list[list[float]] | None) -> Calibration:
    return Calibration.from_dict(
        {
            "name": name or str(data.get("comment", "")) or path.parent.name,
            "width": int(res[0]),
            "height": int(res[1]),
            "fx": intr[0],
            "fy": intr[1],
            "cx": intr[2],
            "cy": intr[3],
            "distortion": dist.value,
            "distortion_coeffs": coeffs,
            "fps": float(data["rate_hz"]) if data.get("rate_hz") else None,
            "T_body_cam": T,
        },
        source=path,
    )
