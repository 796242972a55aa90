"""EuRoC MAV / ASL layout: ``mav0/cam0/{data.csv, data/<ns>.png, sensor.yaml}``, ground truth in the body frame.

The ground truth (``mav0/state_groundtruth_estimate0/data.csv``: ns, p_RS_R xyz, q_RS wxyz, ..., or a TUM file
given as ``ground_truth=`` or found beside ``mav0`` as ``*gt*.txt`` / ``*groundtruth*.txt``) is world-from-body;
it is converted to world-from-camera with ``T_BS`` (body-from-camera) from sensor.yaml:
``T_world_cam = T_world_body @ T_BS``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from harness.calibration import Calibration
from harness.datasets._common import (
    ReaderOptions,
    as_dataset_error,
    parse_options,
    read_tum_ground_truth,
    resolve_calibration,
)
from harness.datasets.canonical import ImageListSource
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError, TrajectoryError
from harness.formats.euroc import read_camera_csv, read_euroc_csv
from harness.formats.euroc_sensor import from_euroc_sensor_yaml
from harness.formats.times import check_timestamps, ns_to_s
from harness.types.trajectory import Trajectory

FORMAT = "euroc"


class EurocOptions(ReaderOptions):
    camera: str = "cam0"
    """Camera folder under mav0 (cam0 = left)."""
    ground_truth: Path | None = None
    """TUM file of world-from-body poses to use instead of state_groundtruth_estimate0."""


def find_mav0(path: Path) -> Path | None:
    """The ``mav0`` folder for a sequence root, ``mav0`` itself, or a camera folder inside it."""
    for cand in (path / "mav0", path, path.parent):
        if cand.name == "mav0" and cand.is_dir() and any((cand / c / "data.csv").is_file() for c in ("cam0", "cam1")):
            return cand
    return None


def detect(path: Path) -> bool:
    return path.is_dir() and find_mav0(path) is not None


def read_euroc_ground_truth(path: Path) -> Trajectory:
    """``state_groundtruth_estimate0/data.csv`` (:func:`harness.formats.euroc.read_euroc_csv`, repeated timestamps
    kept as evo does): world-from-body poses, errors as :class:`DatasetError` naming the file."""
    try:
        return read_euroc_csv(path, allow_duplicates=True)
    except TrajectoryError as exc:
        raise as_dataset_error(exc, path) from None


def body_to_camera(traj_world_body: Trajectory, T_body_cam: np.ndarray) -> Trajectory:
    """world-from-body poses -> world-from-camera: T_world_cam = T_world_body @ T_body_cam."""
    m = traj_world_body.matrices() @ T_body_cam
    return Trajectory.from_matrices(traj_world_body.timestamps_s, m)


def _find_tum_gt(mav0: Path) -> Path | None:
    root = mav0.parent
    cands = sorted(p for p in root.glob("*.txt") if "gt" in p.stem.lower() or "groundtruth" in p.stem.lower())
    return cands[0] if cands else None


def open_euroc(path: Path, **options: Any) -> Sequence:
    opts = parse_options(EurocOptions, options, FORMAT)
    mav0 = find_mav0(path)
    if mav0 is None:
        raise DatasetError("not an EuRoC/ASL sequence", file=path, expected="mav0/cam0/data.csv")
    cam_dir = mav0 / opts.camera
    ns, names = read_camera_csv(cam_dir / "data.csv")
    files = [cam_dir / "data" / n for n in names]
    sensor = cam_dir / "sensor.yaml"
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        if not sensor.is_file():
            raise DatasetError(
                "sensor.yaml not found", file=sensor, expected="EuRoC camera sensor.yaml or calibration="
            )
        cal = from_euroc_sensor_yaml(sensor, name=f"EuRoC {mav0.parent.name} {opts.camera}")
    gt = _ground_truth(mav0, opts.ground_truth, cal, sensor)
    source = ImageListSource(cam_dir, files, check_timestamps(ns_to_s(ns), cam_dir / "data.csv"),
                             listed_in=cam_dir / "data.csv")
    return Sequence(source, cal, name=mav0.parent.name, ground_truth=gt)


def _ground_truth(mav0: Path, given: Path | None, cal: Calibration, sensor: Path) -> Trajectory | None:
    gt_csv = mav0 / "state_groundtruth_estimate0" / "data.csv"
    if given is not None:
        body = read_tum_ground_truth(given)
    elif gt_csv.is_file():
        body = read_euroc_ground_truth(gt_csv)
    elif (tum := _find_tum_gt(mav0)) is not None:
        body = read_tum_ground_truth(tum)
    else:
        return None
    T = cal.T_body_cam_matrix
    if T is None:
        raise DatasetError(
            "ground truth is in the body frame but the calibration has no T_body_cam",
            file=sensor,
            field="T_BS",
            expected="4x4 body-from-camera transform",
        )
    return body_to_camera(body, T)
