"""Calibration importers (EuRoC, KITTI, TUM-mono/DSO, OpenCV/ROS YAML) and exporters to each system's own format.

Our schema (:class:`harness.calibration.Calibration`) uses the OpenCV pixel convention: the centre of the top-left
pixel is (0, 0). Formats with relative intrinsics (DSO/TUM-mono camera.txt, LSD-SLAM FOV, SVO ATAN) use
``fx = fx_rel * width``, ``cx = cx_rel * width - 0.5`` (Undistort.cpp in DSO); COLMAP puts the centre of the
top-left pixel at (0.5, 0.5), so its principal point is ours + 0.5.

Every exporter returns the file text (or the COLMAP model name and parameter list) and raises
:class:`CalibrationError` when the target system cannot represent the distortion model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError, validated

# -- number formatting --------------------------------------------------------------------------------------------


def _f(x: float) -> str:
    """A float as OpenCV's YAML parser reads back as a real (always a '.' or an exponent), shortest round trip."""
    s = repr(float(x))
    return s if any(c in s for c in ".en") else s + ".0"


# -- importers ----------------------------------------------------------------------------------------------------


def _matrix(value: Any, source: Path, field: str, shape: tuple[int, int]) -> np.ndarray:
    """A matrix written either as a flat list or as an OpenCV/ROS mapping {rows, cols, data}."""
    data = value.get("data") if isinstance(value, dict) else value
    try:
        arr = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationError("not a numeric matrix", file=source, field=field) from None
    if arr.size != shape[0] * shape[1]:
        raise CalibrationError(
            f"has {arr.size} values",
            file=source,
            field=field,
            expected=f"{shape[0]}x{shape[1]} = {shape[0] * shape[1]}",
        )
    return arr.reshape(shape)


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
    intr = np.asarray(_require(data, "intrinsics", path), dtype=float).reshape(-1)
    if intr.size != 4:
        raise CalibrationError(f"has {intr.size} values", file=path, field="intrinsics", expected="[fu, fv, cu, cv]")
    res = list(_require(data, "resolution", path))
    if len(res) != 2:
        raise CalibrationError(f"has {len(res)} values", file=path, field="resolution", expected="[width, height]")
    dist_name = str(data.get("distortion_model", "none"))
    if dist_name not in _EUROC_DISTORTION:
        raise CalibrationError(
            f"unknown distortion model '{dist_name}'",
            file=path,
            field="distortion_model",
            expected=", ".join(_EUROC_DISTORTION),
        )
    dist = _EUROC_DISTORTION[dist_name]
    coeffs = [float(c) for c in data.get("distortion_coefficients", [])] if dist != DistortionModel.none else []
    T = _matrix(data["T_BS"], path, "T_BS", (4, 4)).tolist() if "T_BS" in data else None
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
    """OpenCV calibration output (``camera_matrix``, ``distortion_coefficients``, ``image_width``/``image_height``)
    or a ROS ``camera_info`` YAML (the same keys plus ``distortion_model``); ``%YAML:1.0`` files are accepted."""
    from harness.datasets._common import load_yaml_tolerant

    path = Path(path)
    data = load_yaml_tolerant(path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=path)
    K = _matrix(_require(data, "camera_matrix", path), path, "camera_matrix", (3, 3))
    w = int(data.get("image_width", data.get("width", 0)) or 0)
    h = int(data.get("image_height", data.get("height", 0)) or 0)
    if w <= 0 or h <= 0:
        raise CalibrationError(
            "image size missing", file=path, field="image_width/image_height", expected="positive integers"
        )
    raw = data.get("distortion_coefficients", data.get("dist_coeffs"))
    coeffs = (
        np.zeros(0) if raw is None else np.asarray(raw.get("data") if isinstance(raw, dict) else raw, float).ravel()
    )
    model_name = str(data.get("distortion_model", "equidistant" if data.get("fisheye") else "plumb_bob"))
    if model_name not in _OPENCV_DIST or _OPENCV_DIST[model_name] is None:
        raise CalibrationError(
            f"distortion model '{model_name}' is not supported",
            file=path,
            field="distortion_model",
            expected="plumb_bob, equidistant",
        )
    dist = _OPENCV_DIST[model_name]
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
    """Read a calibration in ``fmt`` (harness, euroc, kitti, dso, opencv) or detected from its content."""
    path = Path(path)
    if fmt is None:
        fmt = _sniff(path)
    readers = {
        "harness": lambda: Calibration.load(path),
        "euroc": lambda: from_euroc_sensor_yaml(path, **kwargs),
        "kitti": lambda: from_kitti_calib(path, **kwargs),
        "dso": lambda: from_dso_camera_txt(path, **kwargs),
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
    return "dso"


# -- exporters ----------------------------------------------------------------------------------------------------


class OrbParams(BaseModel):
    """ORB extractor parameters shared by ORB-SLAM2 and ORB-SLAM3 settings files (their defaults)."""

    model_config = ConfigDict(extra="forbid")

    nFeatures: int = Field(1000, gt=0, description="Features per image (the paper needed 3000 in forests).")
    scaleFactor: float = Field(1.2, gt=1.0, description="Scale between pyramid levels.")
    nLevels: int = Field(8, gt=0, description="Pyramid levels.")
    iniThFAST: int = Field(20, gt=0, description="Initial FAST threshold.")
    minThFAST: int = Field(7, gt=0, description="FAST threshold when too few corners are found.")
    rgb: bool = Field(False, description="Camera.RGB: True if colour images are RGB, False for BGR (OpenCV).")


def _orb_params(orb: dict | OrbParams | None) -> OrbParams:
    if isinstance(orb, OrbParams):
        return orb
    return validated(OrbParams, orb or {}, prefix="ORB parameters: ", expected=", ".join(OrbParams.model_fields))


_VIEWER = (
    ("KeyFrameSize", 0.05),
    ("KeyFrameLineWidth", 1.0),
    ("GraphLineWidth", 0.9),
    ("PointSize", 2.0),
    ("CameraSize", 0.08),
    ("CameraLineWidth", 3.0),
    ("ViewpointX", 0.0),
    ("ViewpointY", -0.7),
    ("ViewpointZ", -1.8),
    ("ViewpointF", 500.0),
)


def _fps(cal: Calibration, system: str) -> float:
    if cal.fps is None:
        raise CalibrationError(
            f"{system} settings need the frame rate", field="fps", expected="fps: N in the calibration"
        )
    return cal.fps


def _orb_block(p: OrbParams) -> list[str]:
    return [
        f"ORBextractor.nFeatures: {p.nFeatures}",
        f"ORBextractor.scaleFactor: {_f(p.scaleFactor)}",
        f"ORBextractor.nLevels: {p.nLevels}",
        f"ORBextractor.iniThFAST: {p.iniThFAST}",
        f"ORBextractor.minThFAST: {p.minThFAST}",
        "",
    ] + [f"Viewer.{k}: {_f(v)}" for k, v in _VIEWER]


def _radtan_or_none(cal: Calibration, system: str) -> list[float]:
    if cal.distortion == DistortionModel.none:
        return [0.0, 0.0, 0.0, 0.0]
    if cal.distortion == DistortionModel.radtan:
        return list(cal.distortion_coeffs)
    raise CalibrationError(
        f"{system} supports pinhole with radial-tangential distortion only, not '{cal.distortion.value}'",
        field="distortion",
        expected="none or radtan; undistort the images first",
    )


def to_orbslam2_settings(cal: Calibration, orb: dict | OrbParams | None = None) -> str:
    """ORB-SLAM2 monocular settings (``%YAML:1.0``): Camera.fx..k3, fps, RGB, ORBextractor.*, Viewer.*."""
    p = _orb_params(orb)
    d = _radtan_or_none(cal, "ORB-SLAM2")
    lines = [
        "%YAML:1.0",
        f"# {cal.name or 'camera'}: {cal.width}x{cal.height} (generated by harness)",
        "",
        f"Camera.fx: {_f(cal.fx)}",
        f"Camera.fy: {_f(cal.fy)}",
        f"Camera.cx: {_f(cal.cx)}",
        f"Camera.cy: {_f(cal.cy)}",
        "",
        f"Camera.k1: {_f(d[0])}",
        f"Camera.k2: {_f(d[1])}",
        f"Camera.p1: {_f(d[2])}",
        f"Camera.p2: {_f(d[3])}",
    ]
    if len(d) == 5:
        lines.append(f"Camera.k3: {_f(d[4])}")
    lines += ["", f"Camera.fps: {_f(_fps(cal, 'ORB-SLAM2'))}", f"Camera.RGB: {int(p.rgb)}", ""]
    return "\n".join(lines + _orb_block(p)) + "\n"


def to_orbslam3_settings(
    cal: Calibration, orb: dict | OrbParams | None = None, new_size: tuple[int, int] | None = None
) -> str:
    """ORB-SLAM3 v1.0 monocular settings (``File.version: "1.0"``); PinHole (+radtan) or KannalaBrandt8.

    ``new_size`` (width, height) makes ORB-SLAM3 resize the images itself (Camera.newWidth/newHeight).
    """
    p = _orb_params(orb)
    if cal.distortion == DistortionModel.equidistant:
        cam_type, names, d = "KannalaBrandt8", ("k1", "k2", "k3", "k4"), list(cal.distortion_coeffs)
    else:
        d = _radtan_or_none(cal, "ORB-SLAM3")
        cam_type, names = "PinHole", ("k1", "k2", "p1", "p2", "k3")[: len(d)]
    lines = [
        "%YAML:1.0",
        f"# {cal.name or 'camera'}: {cal.width}x{cal.height} (generated by harness)",
        "",
        'File.version: "1.0"',
        "",
        f'Camera.type: "{cam_type}"',
        "",
        f"Camera1.fx: {_f(cal.fx)}",
        f"Camera1.fy: {_f(cal.fy)}",
        f"Camera1.cx: {_f(cal.cx)}",
        f"Camera1.cy: {_f(cal.cy)}",
        "",
    ]
    lines += [f"Camera1.{n}: {_f(v)}" for n, v in zip(names, d, strict=True)]
    lines += ["", f"Camera.width: {cal.width}", f"Camera.height: {cal.height}"]
    if new_size is not None:
        lines += [f"Camera.newWidth: {int(new_size[0])}", f"Camera.newHeight: {int(new_size[1])}"]
    lines += ["", f"Camera.fps: {int(round(_fps(cal, 'ORB-SLAM3')))}", f"Camera.RGB: {int(p.rgb)}", ""]
    return "\n".join(lines + _orb_block(p)) + "\n"


def to_dso_camera(cal: Calibration, out_size: tuple[int, int] | None = None) -> str:
    """DSO ``camera.txt`` with absolute pixel intrinsics; line 3 ``crop`` (undistort and crop) or ``none``.

    DSO's RadTan has no k3: a non-zero k3 is refused. ``out_size`` defaults to the input size.
    """
    k = f"{_f(cal.fx)} {_f(cal.fy)} {_f(cal.cx)} {_f(cal.cy)}"
    c = [_f(v) for v in cal.distortion_coeffs]
    if cal.distortion == DistortionModel.none:
        first = f"Pinhole {k} 0"
    elif cal.distortion == DistortionModel.fov:
        first = f"FOV {k} {c[0]}"
    elif cal.distortion == DistortionModel.equidistant:
        first = f"EquiDistant {k} {' '.join(c)}"
    else:
        if len(cal.distortion_coeffs) == 5 and cal.distortion_coeffs[4] != 0:
            raise CalibrationError(
                "DSO's RadTan model has no k3", field="distortion_coeffs", expected="k1 k2 p1 p2 (k3 = 0)"
            )
        first = f"RadTan {k} {' '.join(c[:4])}"
    ow, oh = out_size or (cal.width, cal.height)
    third = "none" if cal.distortion == DistortionModel.none and (ow, oh) == (cal.width, cal.height) else "crop"
    return f"{first}\n{cal.width} {cal.height}\n{third}\n{ow} {oh}\n"


def lsd_output_size(cal: Calibration) -> tuple[int, int]:
    """LSD-SLAM needs output sizes that are multiples of 16: the input size rounded down."""
    return cal.width // 16 * 16, cal.height // 16 * 16


def to_lsd_cfg(cal: Calibration, out_size: tuple[int, int] | None = None) -> str:
    """LSD-SLAM calib cfg: FOV/ATAN relative intrinsics (pinhole = omega 0) or OpenCV ``fx fy cx cy k1 k2 p1 p2``."""
    ow, oh = out_size or lsd_output_size(cal)
    if ow % 16 or oh % 16:
        raise CalibrationError(
            f"LSD-SLAM output size {ow}x{oh} is not a multiple of 16",
            field="out_size",
            expected="width and height divisible by 16",
        )
    if cal.distortion in (DistortionModel.none, DistortionModel.fov):
        omega = cal.distortion_coeffs[0] if cal.distortion == DistortionModel.fov else 0.0
        rel = _relative(cal)
        first = " ".join(_f(v) for v in (*rel, omega))
    elif cal.distortion == DistortionModel.radtan:
        if len(cal.distortion_coeffs) == 5 and cal.distortion_coeffs[4] != 0:
            raise CalibrationError(
                "LSD-SLAM's OpenCV model has no k3", field="distortion_coeffs", expected="k1 k2 p1 p2 (k3 = 0)"
            )
        first = " ".join(_f(v) for v in (cal.fx, cal.fy, cal.cx, cal.cy, *cal.distortion_coeffs[:4]))
    else:
        raise CalibrationError(
            "LSD-SLAM has no equidistant (fisheye) model", field="distortion", expected="none, fov or radtan"
        )
    third = "none" if cal.distortion == DistortionModel.none and (ow, oh) == (cal.width, cal.height) else "crop"
    return f"{first}\n{cal.width} {cal.height}\n{third}\n{ow} {oh}\n"


def _relative(cal: Calibration) -> tuple[float, float, float, float]:
    """(fx/w, fy/h, (cx+0.5)/w, (cy+0.5)/h): the PTAM/ATAN relative convention of LSD-SLAM, DSO and SVO."""
    return cal.fx / cal.width, cal.fy / cal.height, (cal.cx + 0.5) / cal.width, (cal.cy + 0.5) / cal.height


def to_svo_yaml(cal: Calibration) -> str:
    """SVO 1.0 camera parameters (vikit camera_loader): Pinhole with cam_d0..d3 = k1 k2 p1 p2, or ATAN (FOV)."""
    if cal.distortion == DistortionModel.fov:
        fx, fy, cx, cy = _relative(cal)
        lines = [
            "cam_model: ATAN",
            f"cam_width: {cal.width}",
            f"cam_height: {cal.height}",
            f"cam_fx: {_f(fx)}",
            f"cam_fy: {_f(fy)}",
            f"cam_cx: {_f(cx)}",
            f"cam_cy: {_f(cy)}",
            f"cam_d0: {_f(cal.distortion_coeffs[0])}",
        ]
        return "\n".join(lines) + "\n"
    d = _radtan_or_none(cal, "SVO 1.0")
    if len(d) == 5 and d[4] != 0:
        raise CalibrationError(
            "SVO 1.0's pinhole model has no k3", field="distortion_coeffs", expected="k1 k2 p1 p2 (k3 = 0)"
        )
    lines = [
        "cam_model: Pinhole",
        f"cam_width: {cal.width}",
        f"cam_height: {cal.height}",
        f"cam_fx: {_f(cal.fx)}",
        f"cam_fy: {_f(cal.fy)}",
        f"cam_cx: {_f(cal.cx)}",
        f"cam_cy: {_f(cal.cy)}",
    ]
    lines += [f"cam_d{i}: {_f(v)}" for i, v in enumerate(d[:4])]
    return "\n".join(lines) + "\n"


def to_svo_pro_calib(cal: Calibration, label: str = "cam0") -> str:
    """SVO Pro calibration YAML (kalibr-like ``cameras:`` list with intrinsics, distortion and T_B_C)."""
    dist_type, params = {
        DistortionModel.none: ("none", []),
        DistortionModel.radtan: ("radial-tangential", list(cal.distortion_coeffs[:4])),
        DistortionModel.equidistant: ("equidistant", list(cal.distortion_coeffs)),
        DistortionModel.fov: ("fisheye", list(cal.distortion_coeffs)),
    }[cal.distortion]
    if cal.distortion == DistortionModel.radtan and len(cal.distortion_coeffs) == 5 and cal.distortion_coeffs[4]:
        raise CalibrationError(
            "SVO Pro's radial-tangential model has no k3", field="distortion_coeffs", expected="k1 k2 p1 p2 (k3 = 0)"
        )
    T = cal.T_body_cam_matrix if cal.T_body_cam is not None else np.eye(4)
    t_rows = ",\n".join("             " + ", ".join(_f(v) for v in row) for row in T)
    lines = [
        f'label: "{cal.name or label}"',
        "id: 0",
        "cameras:",
        "- camera:",
        f"    label: {label}",
        "    id: 0",
        "    line-delay-nanoseconds: 0",
        f"    image_height: {cal.height}",
        f"    image_width: {cal.width}",
        "    type: pinhole",
        "    intrinsics:",
        "      cols: 1",
        "      rows: 4",
        f"      data: [{', '.join(_f(v) for v in (cal.fx, cal.fy, cal.cx, cal.cy))}]",
        "    distortion:",
        f"      type: {dist_type}",
        "      parameters:",
        "        cols: 1",
        f"        rows: {len(params)}",
        f"        data: [{', '.join(_f(v) for v in params)}]",
        "  T_B_C:",
        "    cols: 4",
        "    rows: 4",
        "    data: [" + t_rows.lstrip() + "]",
    ]
    return "\n".join(lines) + "\n"


def to_colmap(cal: Calibration) -> tuple[str, list[float]]:
    """COLMAP camera model name and parameters; the principal point is shifted by +0.5 px (COLMAP convention).

    none -> PINHOLE, radtan -> OPENCV (or FULL_OPENCV with k3), equidistant -> OPENCV_FISHEYE, fov -> FOV.
    """
    k = [cal.fx, cal.fy, cal.cx + 0.5, cal.cy + 0.5]
    c = list(cal.distortion_coeffs)
    if cal.distortion == DistortionModel.none:
        return "PINHOLE", k
    if cal.distortion == DistortionModel.radtan:
        if len(c) == 5 and c[4] != 0:
            return "FULL_OPENCV", k + c[:4] + [c[4], 0.0, 0.0, 0.0]
        return "OPENCV", k + c[:4]
    if cal.distortion == DistortionModel.equidistant:
        return "OPENCV_FISHEYE", k + c
    return "FOV", k + c


def to_colmap_cameras_txt(cal: Calibration, camera_id: int = 1) -> str:
    """A COLMAP ``cameras.txt`` with one camera."""
    model, params = to_colmap(cal)
    return (
        "# Camera list with one line of data per camera:\n"
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        "# Number of cameras: 1\n"
        f"{camera_id} {model} {cal.width} {cal.height} {' '.join(repr(float(v)) for v in params)}\n"
    )


EXPORTERS = {
    "orbslam2": to_orbslam2_settings,
    "orbslam3": to_orbslam3_settings,
    "dso": to_dso_camera,
    "lsd_slam": to_lsd_cfg,
    "svo": to_svo_yaml,
    "svo_pro": to_svo_pro_calib,
    "colmap": to_colmap_cameras_txt,
}
