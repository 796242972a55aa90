"""FinnForest (boreal forest, Finland; summer and winter loops), the rectified image release: one folder per
sequence (``S01_13Hz/``) holding ``images_cam2_sr<serial>/000000.png`` (left) and ``images_cam3_sr<serial>/``
(right), rectified; ``timestampSecNanoSec_S01.txt`` (``sec nsec`` a line) and ``times_S01.txt`` (seconds a line),
one line per image; ``GT_S01.txt``, one pose per image matched by index: 12 numbers a line (tabs or spaces),
the row-major 3x4 ``[R|t]`` of the left camera in the first pose's frame (world-from-camera, metres, KITTI's
convention); ``stereoParam_cam23.YAML``, the rectified stereo calibration.

The calibration's left/right intrinsics are read from the first key found of ``P1``/``P2`` (rectified 3x4
projections), ``K1``/``K2``, ``M1``/``M2``, ``cameraMatrix1``/``cameraMatrix2``, ``IntrinsicMatrix1``/
``IntrinsicMatrix2`` (MATLAB's transposed form, recognised by its last row); the key used is in the calibration
name. The images are rectified: no distortion. Exact ``sec nsec`` times are preferred over the seconds list.
A loader published with a feature-matching study inverts the poses (reads them as camera-from-world):
``gt_camera_from_world=True`` does the same.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from harness.calibration import Calibration
from harness.datasets._common import ReaderOptions, parse_options, resolve_calibration
from harness.datasets._multicam import choose_camera, images_in, match_count
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import CalibrationError, DatasetError
from harness.formats.index_poses import read_index_poses
from harness.formats.opencv_yaml import load_yaml_tolerant
from harness.formats.times import check_timestamps, read_time_list
from harness.types.trajectory import Trajectory

FORMAT = "finnforest"
CAMERA_DIR = re.compile(r"^images_cam(\d)(_sr\w+)?$")
DEFAULT_CAMERA = "cam2"
LEFT_KEYS = ("P1", "K1", "M1", "cameraMatrix1", "CameraMatrix1", "IntrinsicMatrix1")


class FinnForestOptions(ReaderOptions):
    camera: str | None = None
    """Camera: cam2 (left, default) or cam3 (right)."""
    ground_truth: Path | None = None
    """Index-matched 3x4 pose file to use instead of GT_*.txt."""
    gt_camera_from_world: bool = False
    """Read the 3x4 poses as camera-from-world and invert them (one published loader reads them so)."""


def available(path: Path) -> dict[str, Path]:
    found = {}
    for p in sorted(path.iterdir()) if path.is_dir() else []:
        m = CAMERA_DIR.match(p.name)
        if m and p.is_dir():
            found[f"cam{m.group(1)}"] = p
    return found


def _one(path: Path, pattern: str) -> Path | None:
    hits = sorted(path.glob(pattern))
    return hits[0] if hits else None


def detect(path: Path) -> bool:
    return path.is_dir() and bool(available(path)) and (
        _one(path, "timestampSecNanoSec_*.txt") is not None or _one(path, "times_*.txt") is not None)


def _intrinsics(data: dict, keys: tuple[str, ...], file: Path) -> tuple[np.ndarray, str]:
    for key in keys:
        if key in data:
            raw = data[key].get("data") if isinstance(data[key], dict) else data[key]
            arr = np.asarray(raw, dtype=np.float64).reshape(-1)
            m = arr.reshape(3, 4)[:, :3] if arr.size == 12 else arr.reshape(3, 3)
            if abs(m[2, 2] - 1) < 1e-9 and (m[2, 0] or m[2, 1]) and not (m[0, 2] or m[1, 2]):
                m = m.T  # MATLAB stores the transposed intrinsic matrix
            return m, key
    raise CalibrationError("no camera matrix", file=file, field=keys[0], expected="one of: " + ", ".join(keys))


def finnforest_calibration(file: Path, camera: str, width: int, height: int, fps: float | None) -> Calibration:
    """One camera of ``stereoParam_cam23.YAML``: the left (first) or right (second) rectified camera."""
    data = load_yaml_tolerant(file)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping", file=file)
    right = camera in ("cam3", "cam1")
    keys = tuple(k[:-1] + "2" for k in LEFT_KEYS) if right else LEFT_KEYS
    k, key = _intrinsics(data, keys, file)
    return Calibration.from_dict({"name": f"FinnForest {camera} (rectified, {key} of {file.name})", "width": width,
                                  "height": height, "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
                                  "fps": fps}, source=file)


def read_ground_truth(file: Path, timestamps_s: np.ndarray, inverse: bool = False) -> Trajectory:
    """12 numbers a line, one pose per image in image order -> world-from-camera at the image times (the lines
    inverted first when ``inverse``: camera-from-world)."""
    m = read_index_poses(file)
    if len(m) != len(timestamps_s):
        raise DatasetError(f"{len(m)} poses but {len(timestamps_s)} images", file=file,
                           expected="one pose per image, matched by index")
    return Trajectory.from_matrices(timestamps_s, np.linalg.inv(m) if inverse else m)


def open_finnforest(path: Path, **options: Any) -> Sequence:
    opts = parse_options(FinnForestOptions, options, FORMAT)
    cams = available(path)
    if not cams:
        raise DatasetError("no camera folder", file=path, expected="images_cam2_sr<serial>/")
    camera = choose_camera(cams, opts.camera, DEFAULT_CAMERA, path)
    folder = cams[camera]
    listing = _one(path, "timestampSecNanoSec_*.txt") or _one(path, "times_*.txt")
    if listing is None:
        raise DatasetError("timestamp list not found", file=path / f"times_{path.name.split('_')[0]}.txt",
                           expected="timestampSecNanoSec_<seq>.txt or times_<seq>.txt, one line per image")
    t = check_timestamps(read_time_list(listing), listing)
    files = images_in(folder)
    match_count(files, len(t), folder, listing)
    fps = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        cal_file = _one(path, "stereoParam*.YAML") or _one(path, "stereoParam*.yaml")
        if cal_file is None:
            raise DatasetError("stereo calibration not found", file=path / "stereoParam_cam23.YAML",
                               expected="the sequence's stereoParam_*.YAML", hint="or pass calibration=FILE")
        cal = finnforest_calibration(cal_file, camera, *image_size(files[0]), fps)
    gt_file = opts.ground_truth or _one(path, "GT_*.txt")
    gt = read_ground_truth(gt_file, t, opts.gt_camera_from_world) if gt_file is not None else None
    return Sequence(ImageListSource(folder, files, t, listed_in=listing), cal, name=path.name, ground_truth=gt,
                    camera=camera, cameras=tuple(cams))
