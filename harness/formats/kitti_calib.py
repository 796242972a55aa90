"""KITTI odometry ``calib.txt``: ``P0: 12 floats`` ... lines, the 3x4 row-major projection of each rectified
camera (pixels; no distortion), read into :class:`harness.calibration.Calibration` (OpenCV pixel convention: the
centre of the top-left pixel is (0, 0))."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.calibration import Calibration
from harness.errors import CalibrationError
from harness.formats.textfile import read_text_file


def read_kitti_projections(path: str | Path) -> dict[str, np.ndarray]:
    """KITTI ``calib.txt``: ``P0: 12 floats`` ... lines as 3x4 (or other) row-major matrices keyed by name."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError("calibration file not found", file=path, expected="KITTI calib.txt with P0..P3")
    out: dict[str, np.ndarray] = {}
    text = read_text_file(path, "calibration", CalibrationError, "KITTI calib.txt with P0..P3")
    for lineno, line in enumerate(text.splitlines(), 1):
        if ":" not in line:
            continue
        key, _, rest = line.partition(":")
        try:
            out[key.strip()] = np.asarray([float(v) for v in rest.split()])
        except ValueError:
            raise CalibrationError(f"line {lineno} is not numeric", file=path, field=key.strip()) from None
    return out


def from_kitti_calib(
    path: str | Path, width: int, height: int, camera: str = "P0", fps: float | None = 10.0, name: str = ""
) -> Calibration:
    """Intrinsics of one rectified KITTI camera from the ``P0``..``P3`` projection (no distortion: rectified)."""
    path = Path(path)
    mats = read_kitti_projections(path)
    if camera not in mats:
        raise CalibrationError("missing", file=path, field=camera, expected=f"a line '{camera}: 12 floats'")
    P = mats[camera]
    if P.size != 12:
        raise CalibrationError(f"has {P.size} values", file=path, field=camera, expected="12 (3x4 row-major)")
    P = P.reshape(3, 4)
    return Calibration.from_dict(
        dict(name=name or f"KITTI {path.parent.name} {camera}", width=width, height=height, fx=P[0, 0], fy=P[1, 1],
             cx=P[0, 2], cy=P[1, 2], fps=fps),
        source=path,
    )
