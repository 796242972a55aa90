"""BotanicGarden (Shanghai botanic garden: woods, riversides, narrow paths): the raw image archives unpacked into
one folder per sequence (``1005_00/``) with one folder per camera named by its serial (grey stereo ``c4a3a4`` left,
``c4a3a8`` right; RGB stereo ``c54d7a`` left, ``c54d79`` right), TIFF images named by index, and one timestamp list
per camera kind, one time a line in seconds (``<seq>_time_gray.txt``, ``<seq>_time_color.txt``; beside the camera
folders or one level up).

Calibration (the dataset repository's ``calib/``, searched beside and above the sequence):
``camera_intrinsics/dalsa_<gray0|gray1|rgb0|rgb1>[_down].yaml`` (camodocal ``PINHOLE``: ``k1 k2 p1 p2``,
``fx fy cx cy`` for 1920x1200, ``_down`` for the 960x600 frames; any other size is scaled) and
``extrinsics/calib_chain.yaml`` (OpenCV matrices ``T_a_b`` = frame b in frame a coordinates). The published chain
lists ``T_xsens_rgb0`` twice (the second is RGB1), so the RGB cameras are placed through ``T_rgb0_vlp16`` and
``T_rgb0_rgb1`` and the grey ones through ``T_xsens_gray0``, ``T_xsens_vlp16`` and ``T_gray0_gray1``.

Ground truth: a TUM file of world-from-VLP16 poses (``gt_frame='vlp16'``, as published; 'xsens' and 'camera' are
accepted for converted files), brought to the camera: ``T_world_cam = T_world_vlp16 @ T_vlp16_cam``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from harness.datasets._common import ReaderOptions, parse_options, read_tum_ground_truth, resolve_calibration
from harness.datasets._multicam import choose_camera, find_first, images_in, match_count, matrix4
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError
from harness.formats.camodocal_yaml import camodocal_pinhole
from harness.formats.opencv_yaml import load_yaml_tolerant
from harness.formats.times import check_timestamps, read_time_list
from harness.types.trajectory import Trajectory

FORMAT = "botanic_garden"


class _Cam(NamedTuple):
    serial: str
    kind: str  # gray | color
    intrinsics: str


CAMERAS: dict[str, _Cam] = {
    "gray_left": _Cam("c4a3a4", "gray", "dalsa_gray0"),
    "gray_right": _Cam("c4a3a8", "gray", "dalsa_gray1"),
    "rgb_left": _Cam("c54d7a", "color", "dalsa_rgb0"),
    "rgb_right": _Cam("c54d79", "color", "dalsa_rgb1"),
}
DEFAULT_CAMERA = "gray_left"


class BotanicGardenOptions(ReaderOptions):
    camera: str | None = None
    """Camera: gray_left (default), gray_right, rgb_left, rgb_right."""
    ground_truth: Path | None = None
    """TUM ground-truth file (default: the *GT*/*gt* .txt beside or above the sequence)."""
    gt_frame: Literal["vlp16", "xsens", "camera"] = "vlp16"
    """Frame the ground-truth poses track: the VLP16 lidar (as published), the Xsens IMU, or the camera."""


def _time_list(path: Path, kind: str) -> Path | None:
    words = ("time_gray",) if kind == "gray" else ("time_color", "time_rgb")
    for folder in (path, path.parent, path.parent / "used_stamps"):
        if folder.is_dir():
            for w in words:
                hits = sorted(folder.glob(f"{path.name}*{w}*.txt")) or sorted(folder.glob(f"*{w}*.txt"))
                if hits:
                    return hits[0]
    return None


def available(path: Path) -> dict[str, Path]:
    return {n: path / c.serial for n, c in CAMERAS.items() if (path / c.serial).is_dir()}


def detect(path: Path) -> bool:
    return path.is_dir() and any(_time_list(path, CAMERAS[n].kind) for n in available(path))


def _calib_dirs(path: Path) -> list[Path]:
    return [b / "calib" for b in (path, path.parent, path.parent.parent)] + [path, path.parent]


def find_intrinsics(path: Path, cam: _Cam, width: int) -> Path | None:
    names = [f"{cam.intrinsics}_down.yaml", f"{cam.intrinsics}.yaml"]
    if width > 1000:
        names.reverse()
    return find_first([d / sub / n for d in _calib_dirs(path) for sub in ("camera_intrinsics", "") for n in names])


#: the key the published calib_chain.yaml gives twice (the second is RGB1); never read, so its repeat is allowed
REPEATED_KEY = frozenset({"T_xsens_rgb0"})


def read_chain(chain: Path) -> Any:
    """``calib_chain.yaml``, its one known repeated key allowed (any other key given twice is refused)."""
    return load_yaml_tolerant(chain, REPEATED_KEY)


def vlp16_from_camera(chain: Path, camera: str) -> np.ndarray:
    """4x4 VLP16-from-camera transform from ``calib_chain.yaml`` (module docstring)."""
    data = read_chain(chain)
    if not isinstance(data, dict):
        raise DatasetError("not a mapping of transforms", file=chain, expected="T_a_b: 4x4 OpenCV matrices")
    if camera.startswith("gray"):
        t = np.linalg.inv(matrix4(data, "T_xsens_vlp16", chain)) @ matrix4(data, "T_xsens_gray0", chain)
        return t @ matrix4(data, "T_gray0_gray1", chain) if camera == "gray_right" else t
    t = np.linalg.inv(matrix4(data, "T_rgb0_vlp16", chain))
    return t @ matrix4(data, "T_rgb0_rgb1", chain) if camera == "rgb_right" else t


def ground_truth_in_camera(gt: Trajectory, gt_file: Path, path: Path, camera: str, frame: str) -> Trajectory:
    if frame == "camera":
        return gt
    chain = find_first([d / sub / "calib_chain.yaml" for d in _calib_dirs(path) for sub in ("extrinsics", "")])
    if chain is None:
        raise DatasetError(f"ground truth tracks the {frame} frame but the camera extrinsics are not found",
                           file=gt_file, field="gt_frame", expected="calib/extrinsics/calib_chain.yaml beside or "
                           "above the sequence", hint="copy the dataset repository's calib/ folder, or, for camera "
                           "poses, open it from Python with open_sequence(path, gt_frame='camera')")
    t_cam = vlp16_from_camera(chain, camera)
    if frame == "xsens":
        t_cam = matrix4(read_chain(chain), "T_xsens_vlp16", chain) @ t_cam
    return Trajectory.from_matrices(gt.timestamps_s, gt.matrices() @ t_cam)


def _find_gt(path: Path) -> Path | None:
    for folder in (path, path.parent):
        for pattern in (f"{path.name}*GT*.txt", f"{path.name}*gt*.txt", "*GT*.txt", "groundtruth*.txt"):
            hits = sorted(p for p in folder.glob(pattern) if "time" not in p.name)
            if hits:
                return hits[0]
    return None


def open_botanic_garden(path: Path, **options: Any) -> Sequence:
    opts = parse_options(BotanicGardenOptions, options, FORMAT)
    cams = available(path)
    if not cams:
        raise DatasetError("no camera folder named by serial", file=path,
                           expected="c4a3a4/, c4a3a8/ (grey) or c54d7a/, c54d79/ (RGB)")
    camera = choose_camera(cams, opts.camera, DEFAULT_CAMERA, path)
    cam, folder = CAMERAS[camera], cams[camera]
    listing = _time_list(path, cam.kind)
    if listing is None:
        raise DatasetError(f"timestamp list of the {cam.kind} cameras not found",
                           file=path / f"{path.name}_time_{cam.kind}.txt",
                           expected="one timestamp (seconds) per image, beside the camera folders or one level up")
    t = check_timestamps(read_time_list(listing), listing)
    files = images_in(folder)
    match_count(files, len(t), folder, listing)
    fps = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        w, h = image_size(files[0])
        file = find_intrinsics(path, cam, w)
        if file is None:
            raise DatasetError("camera intrinsics not found", file=path / "calib" / "camera_intrinsics" /
                               f"{cam.intrinsics}.yaml", expected="the dataset repository's calib/ folder beside or "
                               "above the sequence", hint="or pass calibration=FILE")
        cal = camodocal_pinhole(file, w, h, fps, f"BotanicGarden {camera} ({file.name})")
    gt_file = opts.ground_truth or _find_gt(path)
    gt = None
    if gt_file is not None:
        gt = ground_truth_in_camera(read_tum_ground_truth(gt_file), gt_file, path, camera, opts.gt_frame)
    return Sequence(ImageListSource(folder, files, t, listed_in=listing), cal, name=path.name, ground_truth=gt,
                    camera=camera, cameras=tuple(cams))
