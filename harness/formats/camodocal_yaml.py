"""camodocal / VINS camera YAML of the ``PINHOLE`` model (BotanicGarden's ``calib/camera_intrinsics/dalsa_*.yaml``):
``model_type``, ``image_width`` / ``image_height``, ``projection_parameters`` (fx fy cx cy, pixels) and
``distortion_parameters`` (k1 k2 p1 p2, radial-tangential), read into :class:`harness.calibration.Calibration`."""

from __future__ import annotations

from pathlib import Path

from harness.calibration import Calibration
from harness.errors import CalibrationError
from harness.formats.opencv_yaml import load_yaml_tolerant


def camodocal_pinhole(file: Path, width: int, height: int, fps: float | None, name: str) -> Calibration:
    """A camodocal/VINS ``PINHOLE`` YAML scaled to ``width`` x ``height``."""
    data = load_yaml_tolerant(file)
    if not isinstance(data, dict) or str(data.get("model_type", "")).upper() != "PINHOLE":
        raise CalibrationError("not a camodocal PINHOLE calibration", file=file, field="model_type",
                               expected="PINHOLE")
    try:
        d, p = data["distortion_parameters"], data["projection_parameters"]
        k = [float(d[c]) for c in ("k1", "k2", "p1", "p2")]
        fx, fy, cx, cy = (float(p[c]) for c in ("fx", "fy", "cx", "cy"))
        w, h = int(data["image_width"]), int(data["image_height"])
    except (KeyError, TypeError, ValueError):
        raise CalibrationError("incomplete", file=file, field="projection_parameters/distortion_parameters",
                               expected="fx fy cx cy, k1 k2 p1 p2, image_width, image_height") from None
    cal = Calibration.from_dict({"name": name, "width": w, "height": h, "fx": fx, "fy": fy, "cx": cx, "cy": cy,
                                 "distortion": "radtan" if any(k) else "none",
                                 "distortion_coeffs": k if any(k) else [], "fps": fps}, source=file)
    return cal.resized(width, height) if (w, h) != (width, height) else cal
