"""ROVER (garden, park, campus; every season, day to night): one sequence folder per recording,
``<sensor>/<images>/<t>.png`` with a per-camera TUM-style list (``t path`` a line, seconds, each camera on its own
clock), the calibration in a separate ``calibration/`` folder, position-only ground truth from a Leica total
station (prism position, 2-5 Hz).

Published forms accepted (which one was found is in the calibration name):

- sensor folders ``intelrealsense_D435i`` / ``intelrealsense_T265`` / ``picam`` (the dataset's page) or
  ``realsense_D435i`` / ``realsense_T265`` / ``pi_cam`` (other loaders);
- ground truth ``groundtruth.txt`` or ``ground_truth.txt`` beside the sensors, or ``groundtruth/groundtruth.csv``:
  ``t x y z [qx qy qz qw]`` (spaces or commas), metres in the total station's frame; any quaternion is a
  placeholder: the prism has no orientation;
- calibration ``calib_<picam|d435i|t265>.yaml`` or ``<sensor folder>.yaml`` with ``Cam_Intrinsics`` (or
  ``CamLeft_Intrinsics`` / ``CamRight_Intrinsics``): ``intrinsics [fx fy cx cy]``, ``distortion_coeffs``, an optional
  ``distortion_model`` and ``resolution``; ``IMU-To-Cam*`` (camera-from-IMU, 16 numbers) becomes ``T_body_cam``.
  Without ``distortion_model`` the T265 and the Pi camera are equidistant, the D435i radial-tangential.

The positions are sampled at the image times (linear, gaps over 1 s left out): the prism is not the camera, so an
ATE includes the lever arm between them (a few centimetres on this platform).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from harness.calibration import Calibration
from harness.datasets._common import ReaderOptions, parse_options, resolve_calibration
from harness.datasets._multicam import (
    choose_camera,
    files_for_list,
    find_first,
    matrix4,
    positions_at,
)
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import CalibrationError, DatasetError
from harness.formats.image_list import read_image_list
from harness.formats.opencv_yaml import load_yaml_tolerant
from harness.formats.stamped_positions import read_stamped_positions
from harness.formats.times import check_timestamps
from harness.types.trajectory import Trajectory

FORMAT = "rover"
DEFAULT_CAMERA = "d435i"


class _Cam(NamedTuple):
    sensor_dirs: tuple[str, ...]
    images: str
    listing: str
    calib_stem: str
    key: str
    extrinsic: str
    default_model: str


CAMERAS: dict[str, _Cam] = {
    "d435i": _Cam(("intelrealsense_D435i", "realsense_D435i"), "rgb", "rgb.txt", "d435i", "Cam_Intrinsics",
                  "IMU-To-Cam", "radtan"),
    "picam": _Cam(("picam", "pi_cam"), "rgb", "rgb.txt", "picam", "Cam_Intrinsics", "IMU-To-Cam", "equidistant"),
    "t265_left": _Cam(("intelrealsense_T265", "realsense_T265"), "cam_left", "cam_left.txt", "t265",
                      "CamLeft_Intrinsics", "IMU-To-CamLeft", "equidistant"),
    "t265_right": _Cam(("intelrealsense_T265", "realsense_T265"), "cam_right", "cam_right.txt", "t265",
                       "CamRight_Intrinsics", "IMU-To-CamRight", "equidistant"),
}
GROUND_TRUTH = ("groundtruth.txt", "ground_truth.txt", "groundtruth/groundtruth.csv", "groundtruth/groundtruth.txt")
_MODELS = {"equidistant": "equidistant", "equi": "equidistant", "equid4": "equidistant", "fisheye": "equidistant",
           "kannala_brandt": "equidistant", "radtan": "radtan", "radial-tangential": "radtan", "radtan4": "radtan",
           "plumb_bob": "radtan", "pinhole-radtan": "radtan", "pinhole-equi": "equidistant"}


class RoverOptions(ReaderOptions):
    camera: str | None = None
    """Camera: d435i (RGB, default), picam, t265_left, t265_right (fisheye)."""
    ground_truth: Path | None = None
    """Position file to use instead of the one found beside the sensors."""


def _sensor_dir(path: Path, cam: _Cam) -> Path | None:
    return next((path / d for d in cam.sensor_dirs if (path / d / cam.listing).is_file()), None)


def available(path: Path) -> dict[str, Path]:
    """Camera name -> its sensor folder, for the cameras present in the sequence folder ``path``."""
    found = {name: _sensor_dir(path, cam) for name, cam in CAMERAS.items()}
    return {k: v for k, v in found.items() if v is not None}


def detect(path: Path) -> bool:
    return path.is_dir() and bool(available(path))


def find_calibration(path: Path, cam: _Cam, sensor_dir: Path) -> Path | None:
    names = [f"calib_{cam.calib_stem}.yaml", f"{sensor_dir.name}.yaml", *(f"{d}.yaml" for d in cam.sensor_dirs)]
    dirs = [b / sub for b in (path, path.parent, path.parent.parent) for sub in ("calibration", "Calibration", "")]
    return find_first([d / n for d in dirs for n in names])


def rover_calibration(file: Path, camera: str, width: int, height: int, fps: float | None) -> Calibration:
    """One camera of a ROVER calibration YAML (module docstring) for ``width`` x ``height`` images."""
    cam = CAMERAS[camera]
    data = load_yaml_tolerant(file)
    block = data.get(cam.key) if isinstance(data, dict) else None
    if not isinstance(block, dict):
        raise CalibrationError("camera block missing", file=file, field=cam.key,
                               expected="intrinsics [fx, fy, cx, cy] and distortion_coeffs")
    try:
        fx, fy, cx, cy = (float(v) for v in block["intrinsics"])
        coeffs = [float(v) for v in block.get("distortion_coeffs", [])]
    except (KeyError, TypeError, ValueError):
        raise CalibrationError("not four numbers", file=file, field=f"{cam.key}.intrinsics",
                               expected="[fx, fy, cx, cy]") from None
    stated = str(block.get("distortion_model", "")).lower()
    if stated and stated not in _MODELS:
        raise CalibrationError(f"unknown distortion model '{stated}'", file=file,
                               field=f"{cam.key}.distortion_model", expected=", ".join(sorted(_MODELS)))
    model = _MODELS[stated] if stated else cam.default_model
    if not any(coeffs):
        model, coeffs = "none", []
    res = block.get("resolution")
    if res is not None and [int(v) for v in res] != [width, height]:
        scale = Calibration(width=int(res[0]), height=int(res[1]), fx=fx, fy=fy, cx=cx, cy=cy)
        fx, fy, cx, cy = (getattr(scale.resized(width, height), k) for k in ("fx", "fy", "cx", "cy"))
    T = None
    if isinstance(data, dict) and cam.extrinsic in data:
        T = np.linalg.inv(matrix4(data, cam.extrinsic, file)).tolist()
    how = f"{model}, as stated in the file" if stated else f"{model}, the file states no model"
    return Calibration.from_dict(
        {"name": f"ROVER {camera} ({how}: {file.name})", "width": width, "height": height, "fx": fx, "fy": fy,
         "cx": cx, "cy": cy, "distortion": model, "distortion_coeffs": coeffs, "fps": fps, "T_body_cam": T},
        source=file)


def read_rover_ground_truth(file: Path, image_times_s: np.ndarray) -> Trajectory:
    """Prism positions (``t x y z ...``, metres) sampled at the image times, marked position-only."""
    pos_t, xyz = read_stamped_positions(file)
    gt = positions_at(image_times_s, pos_t, xyz)
    if len(gt) < 2:
        raise DatasetError(f"only {len(gt)} image times fall inside the ground truth ({pos_t[0]:.3f}.."
                           f"{pos_t[-1]:.3f} s)", file=file, expected="positions on the cameras' clock (seconds)")
    return gt


def open_rover(path: Path, **options: Any) -> Sequence:
    opts = parse_options(RoverOptions, options, FORMAT)
    cams = available(path)
    if not cams:
        raise DatasetError("no ROVER camera folder with its list", file=path,
                           expected="intelrealsense_D435i/rgb.txt, picam/rgb.txt or intelrealsense_T265/cam_left.txt")
    camera = choose_camera(cams, opts.camera, DEFAULT_CAMERA, path)
    cam, sensor = CAMERAS[camera], cams[camera]
    listing = sensor / cam.listing
    t, names = read_image_list(listing)
    t = check_timestamps(t, listing)
    files = files_for_list(sensor / cam.images, names, listing)
    fps = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        file = find_calibration(path, cam, sensor)
        if file is None:
            raise DatasetError("calibration not found", file=path / "calibration" / f"calib_{cam.calib_stem}.yaml",
                               expected=f"calib_{cam.calib_stem}.yaml or {sensor.name}.yaml in calibration/ beside "
                               "or above the sequence", hint="extract ROVER's calibration archive, or pass "
                               "calibration=FILE")
        cal = rover_calibration(file, camera, *image_size(files[0]), fps)
    gt_file = opts.ground_truth or find_first([path / g for g in GROUND_TRUTH])
    gt = read_rover_ground_truth(gt_file, t) if gt_file is not None else None
    return Sequence(ImageListSource(sensor / cam.images, files, t, listed_in=listing), cal, name=path.name,
                    ground_truth=gt, camera=camera, cameras=tuple(cams))
