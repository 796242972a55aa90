"""A camera_info JSON as FoMo ships it (``calib/<camera>.json``): ``k`` (or ``K``) the 3x3 intrinsics row-major
(pixels), ``d`` (or ``D``) plumb-bob distortion coefficients, optional ``width`` / ``height``; read into
:class:`harness.calibration.Calibration` (OpenCV pixel convention)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.calibration import Calibration
from harness.errors import CalibrationError, DatasetError
from harness.formats.jsonio import load_json_text
from harness.formats.textfile import read_text_file


def read_camera_info_json(file: Path, width: int, height: int, fps: float | None, name: str) -> Calibration:
    """A camera_info JSON (``k``: 3x3 row-major, ``d``: plumb-bob coefficients) for ``width`` x ``height``."""
    if not file.is_file():
        raise DatasetError("camera calibration not found", file=file, expected="camera_info JSON with k and d",
                           hint="fetch the recording's calib/ folder, or pass calibration=FILE")
    text = read_text_file(file, "calibration", CalibrationError, "a camera_info JSON")
    info = load_json_text(text, file, CalibrationError)
    try:
        k = np.asarray(info.get("k", info.get("K")), dtype=np.float64).reshape(3, 3)
        d = [float(v) for v in info.get("d", info.get("D")) or []]
    except (TypeError, ValueError, AttributeError):
        raise CalibrationError("not a camera_info JSON", file=file, field="k",
                               expected="k: 9 numbers (3x3 row-major), d: distortion coefficients") from None
    w, h = int(info.get("width") or width), int(info.get("height") or height)
    cal = Calibration.from_dict(
        {"name": name, "width": w, "height": h, "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
         "distortion": "radtan" if any(d) else "none", "distortion_coeffs": (d[:5] if len(d) >= 5 and d[4]
                                                                             else d[:4]) if any(d) else [],
         "fps": fps}, source=file)
    return cal.resized(width, height) if (w, h) != (width, height) else cal
