"""Calibration importers (EuRoC, KITTI, TUM-mono/DSO, OpenCV/ROS YAML); each system's settings exporter lives
beside its runner in ``runners/``.

Our schema (:class:`harness.calibration.Calibration`) uses the OpenCV pixel convention: the centre of the top-left
pixel is (0, 0). Formats with relative intrinsics (DSO/TUM-mono camera.txt, LSD-SLAM FOV, SVO ATAN) use
``fx = fx_rel * width``, ``cx = cx_rel * width - 0.5`` (Undistort.cpp in DSO); COLMAP puts the centre of the
top-left pixel at (0.5, 0.5), so its principal point is ours + 0.5.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError

# -- importers ----------------------------------------------------------------------------------------------------


def _numbers(value: Any, source: Path, field: str, size: int | None = None, expected: str = "") -> np.ndarray:
    """The numbers of a list, or of the ``data`` of an OpenCV/ROS mapping {rows, cols, data}, as a flat float array
    (``size`` of them when given; ``expected`` describes them in the error)."""
    data = value.get("data") if isinstance(value, dict) else value
    try:
        arr = np.asarray(data, dtype=float).ravel()
    except (TypeError, ValueError):
        raise CalibrationError("not numeric", file=source, field=field, expected=expected or "numbers") from None
    if size is not None and arr.size != size:
        raise CalibrationError(f"has {arr.size} values", file=source, field=field, expected=expected or str(size))
    return arr


def _matrix(value: Any, source: Path, field: str, shape: tuple[int, int]) -> np.ndarray:
    """A matrix written either as a flat list or as an OpenCV/ROS mapping {rows, cols, data}."""
    n = shape[0] * shape[1]
    return _numbers(value, source, field, n, f"{shape[0]}x{shape[1]} = {n} numbers").reshape(shape)


def _require(data: dict, key: str, source: Path) -> Any:
    if key not in data:
        raise CalibrationError("missing", file=source, field=key)
    return data[key]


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
    from harness.datasets._common import load_yaml_tolerant

    path = Path(path)
    data = load_yaml_tolerant(path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=path)
    model = str(data.get("camera_model", "pinhole"))
    if model != "pinhole":
        raise CalibrationError(
            f"camera_model '{model}' is not supported", file=path, field="camera_model", expected="pinhole"
        )
    intr = _numbers(_require(data, "intrinsics", path), path, "intrinsics", 4, "[fu, fv, cu, cv]")
    res = _numbers(_require(data, "resolution", path), path, "resolution", 2, "[width, height]")
    dist_name = str(data.get("distortion_model", "none"))
    if dist_name not in _EUROC_DISTORTION:
        raise CalibrationError(
            f"unknown distortion model '{dist_name}'",
            file=path,
            field="distortion_model",
            expected=", ".join(_EUROC_DISTORTION),
        )
    dist = _EUROC_DISTORTION[dist_name]
    coeffs = (_numbers(data.get("distortion_coefficients", []), path, "distortion_coefficients").tolist()
              if dist != DistortionModel.none else [])
    T = _matrix(data["T_BS"], path, "T_BS", (4, 4)).tolist() if "T_BS" in data else None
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


def read_kitti_projections(path: str | Path) -> dict[str, np.ndarray]:
    """KITTI ``calib.txt``: ``P0: 12 floats`` ... lines as 3x4 (or other) row-major matrices keyed by name."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError("calibration file not found", file=path, expected="KITTI calib.txt with P0..P3")
    out: dict[str, np.ndarray] = {}
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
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


def from_dso_camera_txt(path: str | Path, fps: float | None = None, name: str = "") -> Calibration:
    """DSO / TUM-mono ``camera.txt`` (line 1 model + intrinsics, relative if cx, cy < 1; line 2 ``w h``).

    Models: ``[Pinhole] fx fy cx cy 0``, ``[FOV] fx fy cx cy omega``, ``[RadTan] fx fy cx cy k1 k2 p1 p2``,
    ``EquiDistant|KannalaBrandt fx fy cx cy k1 k2 k3 k4``. The calibration is for the input (distorted) images.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError("camera file not found", file=path)
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    if len(lines) < 2:
        raise CalibrationError(f"has {len(lines)} lines", file=path, expected="4 lines (model, in size, out, out size)")
    parts = lines[0].split()
    prefix = None
    if parts and not _is_number(parts[0]):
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


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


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
    from harness.datasets._common import load_yaml_tolerant

    path = Path(path)
    data = load_yaml_tolerant(path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=path)
    K = _matrix(_require(data, "camera_matrix", path), path, "camera_matrix", (3, 3))
    size = [data.get("image_width", data.get("width")) or 0, data.get("image_height", data.get("height")) or 0]
    w, h = (int(v) for v in _numbers(size, path, "image_width/image_height", 2, "positive integers"))
    if w <= 0 or h <= 0:
        raise CalibrationError(
            "image size missing", file=path, field="image_width/image_height", expected="positive integers"
        )
    raw = data.get("distortion_coefficients", data.get("dist_coeffs"))
    coeffs = np.zeros(0) if raw is None else _numbers(raw, path, "distortion_coefficients")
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


def load_calibration(path: str | Path, fmt: str | None = None, **kwargs: Any) -> Calibration:
    """Read a calibration in ``fmt`` (harness, euroc, kitti, dso_camera, opencv) or detected from its content."""
    path = Path(path)
    if fmt is None:
        fmt = _sniff(path)
    readers = {
        "harness": lambda: Calibration.load(path),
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
