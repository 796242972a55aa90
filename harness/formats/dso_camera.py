"""DSO / TUM-mono ``camera.txt``: line 1 the model and intrinsics, line 2 the input size ``w h``, read into
:class:`harness.calibration.Calibration`, whose pixel convention puts the centre of the top-left pixel at (0, 0):
relative intrinsics (cx, cy < 1) are ``fx = fx_rel * width``, ``cx = cx_rel * width - 0.5`` (Undistort.cpp in
DSO). LSD-SLAM's calibration file is the same four lines without the model word.

The writer (:func:`dso_camera_text`) writes nothing but numbers and the format's own words, so nothing is escaped:
a word that is not one of the format's and a number that is not finite or not a positive size is refused
(:mod:`harness.formats.settings_values`); the calibration's name is not written (the format has no comment).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError
from harness.formats.settings_values import int_text, real_text, word_text
from harness.formats.text_table import is_float
from harness.formats.textfile import read_text_file

#: the model words of line 1 (DSO's Undistort.cpp); LSD-SLAM's file has none (its model follows from the count)
MODELS = ("Pinhole", "FOV", "RadTan", "EquiDistant", "KannalaBrandt")
#: line 3: how the output image is made (DSO and LSD-SLAM ``Undistort``)
CROPS = ("none", "crop", "full")


def dso_camera_text(model: str | None, values: Sequence[float], size: tuple[int, int], crop: str,
                    out_size: tuple[int, int]) -> str:
    """The four lines: ``[model] values...`` (an int value is written as an int, a real with a ``.``), the input
    ``w h``, ``crop`` (one of :data:`CROPS`) and the output ``w h``; ``model`` None for LSD-SLAM's file. A word not
    of the format, a non-finite value or a size below 1 is a :class:`~harness.errors.SettingsError`."""
    nums = [int_text(f"line 1 value {i + 1}", v) if isinstance(v, int) else real_text(f"line 1 value {i + 1}", v)
            for i, v in enumerate(values)]  # fmt: skip
    first = " ".join(([word_text("line 1 model", model, MODELS)] if model is not None else []) + nums)
    w, h = (int_text(f"line 2 {n}", v, 1) for n, v in zip(("width", "height"), size))
    ow, oh = (int_text(f"line 4 {n}", v, 1) for n, v in zip(("width", "height"), out_size))
    return f"{first}\n{w} {h}\n{word_text('line 3', crop, CROPS)}\n{ow} {oh}\n"


def from_dso_camera_txt(path: str | Path, fps: float | None = None, name: str = "") -> Calibration:
    """DSO / TUM-mono ``camera.txt`` (line 1 model + intrinsics, relative if cx, cy < 1; line 2 ``w h``).

    Models: ``[Pinhole] fx fy cx cy 0``, ``[FOV] fx fy cx cy omega``, ``[RadTan] fx fy cx cy k1 k2 p1 p2``,
    ``EquiDistant|KannalaBrandt fx fy cx cy k1 k2 k3 k4``. The calibration is for the input (distorted) images.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError("camera file not found", file=path)
    text = read_text_file(path, "calibration", CalibrationError, "a DSO camera.txt")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise CalibrationError(f"has {len(lines)} lines", file=path, expected="4 lines (model, in size, out, out size)")
    parts = lines[0].split()
    prefix = None
    if parts and not is_float(parts[0]):
        prefix, parts = parts[0], parts[1:]
    try:
        vals = [float(v) for v in parts]
        w, h = (int(float(v)) for v in lines[1].split()[:2])
    except ValueError:
        raise CalibrationError("intrinsics or size line is not numeric", file=path, field="line 1/2") from None
    n = len(vals)
    if prefix is None:
        prefix = {5: "FOV" if n == 5 and vals[4] != 0 else "Pinhole", 8: "RadTan"}.get(n)
        if n == 5 and vals[4] == 0:
            prefix = "Pinhole"
    expected_n = {"Pinhole": 5, "FOV": 5, "RadTan": 8, "EquiDistant": 8, "KannalaBrandt": 8}
    if prefix not in expected_n or n != expected_n[prefix]:
        raise CalibrationError(
            f"line 1 '{lines[0]}' is not a supported camera model",
            file=path,
            field="line 1",
            expected="Pinhole/FOV fx fy cx cy x, RadTan/EquiDistant/KannalaBrandt fx fy cx cy + 4 coefficients",
        )
    fx, fy, cx, cy = vals[:4]
    if cx < 1 and cy < 1:  # relative intrinsics (Undistort.cpp)
        fx, fy, cx, cy = fx * w, fy * h, cx * w - 0.5, cy * h - 0.5
    dist, coeffs = {
        "Pinhole": (DistortionModel.none, []),
        "FOV": (DistortionModel.fov, vals[4:5]),
        "RadTan": (DistortionModel.radtan, vals[4:8]),
        "EquiDistant": (DistortionModel.equidistant, vals[4:8]),
        "KannalaBrandt": (DistortionModel.equidistant, vals[4:8]),
    }[prefix]
    return Calibration.from_dict(
        dict(name=name or path.parent.name, width=w, height=h, fx=fx, fy=fy, cx=cx, cy=cy, distortion=dist,
             distortion_coeffs=coeffs, fps=fps),
        source=path,
    )
