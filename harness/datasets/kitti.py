"""KITTI odometry: ``sequences/NN/{image_0/%06d.png, times.txt, calib.txt}``, poses in ``poses/NN.txt``.

Poses are 12 numbers a line (row-major 3x4 [R|t] of cam0 in the first cam0 frame), i.e. already world-from-camera
for image_0; for image_2 the ground truth is given for cam0 and is left as it is (documented).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from harness.datasets._common import ReaderOptions, as_dataset_error, list_images, parse_options, resolve_calibration
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError, TrajectoryError
from harness.formats.kitti import read_kitti
from harness.formats.kitti_calib import from_kitti_calib
from harness.formats.times import read_times
from harness.types.trajectory import Trajectory

FORMAT = "kitti"


class KittiOptions(ReaderOptions):
    camera: Literal["image_0", "image_1", "image_2", "image_3"] = "image_0"
    """Image folder: image_0/1 grey left/right, image_2/3 colour left/right."""
    poses: Path | None = None
    """Ground-truth poses file (default ../../poses/NN.txt or poses.txt beside the sequence)."""


def detect(path: Path) -> bool:
    return (
        path.is_dir()
        and (path / "calib.txt").is_file()
        and (path / "times.txt").is_file()
        and any((path / f"image_{i}").is_dir() for i in range(4))
    )


def read_kitti_ground_truth(path: Path, timestamps_s: np.ndarray) -> Trajectory:
    """The sequence's poses file (:func:`harness.formats.kitti.read_kitti`) at its frames' timestamps (one pose per
    frame), errors as :class:`DatasetError` naming the file."""
    try:
        traj = read_kitti(path)
    except TrajectoryError as exc:
        raise as_dataset_error(exc, path) from None
    if len(traj) != len(timestamps_s):
        raise DatasetError(
            f"{len(traj)} poses but {len(timestamps_s)} frames in times.txt", file=path, expected="one pose per frame"
        )
    return traj.with_timestamps(timestamps_s)


def _find_poses(path: Path) -> Path | None:
    for cand in (path.parent.parent / "poses" / f"{path.name}.txt", path / "poses.txt", path / f"{path.name}.txt"):
        if cand.is_file():
            return cand
    return None


def open_kitti(path: Path, **options: Any) -> Sequence:
    opts = parse_options(KittiOptions, options, FORMAT)
    img_dir = path / opts.camera
    files = list_images(img_dir)
    if not files:
        raise DatasetError("no images found", file=img_dir, expected="%06d.png")
    t = read_times(path / "times.txt")
    if len(t) != len(files):
        raise DatasetError(
            f"{len(t)} timestamps but {len(files)} images in {opts.camera}",
            file=path / "times.txt",
            expected="one line per image",
        )
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        w, h = image_size(files[0])
        cal = from_kitti_calib(
            path / "calib.txt", w, h, camera="P" + opts.camera[-1], name=f"KITTI {path.name} {opts.camera}"
        )
    poses = opts.poses or _find_poses(path)
    gt = read_kitti_ground_truth(poses, t) if poses is not None else None
    return Sequence(ImageListSource(img_dir, files, t), cal, name=f"kitti_{path.name}", ground_truth=gt)
