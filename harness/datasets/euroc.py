"""EuRoC MAV / ASL layout: ``mav0/cam0/{data.csv, data/<ns>.png, sensor.yaml}``, ground truth in the body frame.

The ground truth (``mav0/state_groundtruth_estimate0/data.csv``: ns, p_RS_R xyz, q_RS wxyz, ..., or a TUM file
given as ``ground_truth=`` or found beside ``mav0`` as ``*gt*.txt`` / ``*groundtruth*.txt``) is world-from-body;
it is converted to world-from-camera with ``T_BS`` (body-from-camera) from sensor.yaml:
``T_world_cam = T_world_body @ T_BS``.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from harness.calibration import Calibration
from harness.calibration_io import from_euroc_sensor_yaml
from harness.datasets._common import ReaderOptions, ns_to_s, parse_options, read_tum_ground_truth, resolve_calibration
from harness.datasets.canonical import ImageListSource
from harness.datasets.sequence import Sequence, check_timestamps
from harness.errors import DatasetError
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


def read_data_csv(path: Path) -> tuple[np.ndarray, list[str]]:
    """``#timestamp [ns],filename`` rows -> (ns int64, file names)."""
    if not path.is_file():
        raise DatasetError("camera index not found", file=path, expected="data.csv with '#timestamp [ns],filename'")
    ns, names = [], []
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), 1):
            if not row or row[0].lstrip().startswith("#"):
                continue
            if len(row) < 2:
                raise DatasetError(f"line {lineno} has {len(row)} columns", file=path, expected="timestamp_ns,filename")
            try:
                ns.append(int(row[0].strip()))
            except ValueError:
                raise DatasetError(
                    f"line {lineno}: '{row[0]}' is not an integer",
                    file=path,
                    field="timestamp [ns]",
                    expected="nanoseconds",
                ) from None
            names.append(row[1].strip())
    if not ns:
        raise DatasetError("no frames listed", file=path)
    return np.asarray(ns, dtype=np.int64), names


def read_euroc_groundtruth(path: Path) -> Trajectory:
    """``state_groundtruth_estimate0/data.csv`` (ns, p xyz, q wxyz, ...) -> world-from-body Trajectory (seconds)."""
    rows = []
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), 1):
            if not row or row[0].lstrip().startswith("#"):
                continue
            if len(row) < 8:
                raise DatasetError(
                    f"line {lineno} has {len(row)} columns",
                    file=path,
                    expected="timestamp_ns, p_RS_R x y z, q_RS w x y z, ...",
                )
            try:
                rows.append([int(row[0])] + [float(v) for v in row[1:8]])
            except ValueError:
                raise DatasetError(f"line {lineno} is not numeric", file=path) from None
    if not rows:
        raise DatasetError("no ground-truth poses", file=path)
    t = ns_to_s(np.array([r[0] for r in rows], dtype=np.int64))
    arr = np.asarray([r[1:] for r in rows], dtype=float)
    quat_xyzw = arr[:, [4, 5, 6, 3]]
    return Trajectory(t, arr[:, 0:3], quat_xyzw)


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
    ns, names = read_data_csv(cam_dir / "data.csv")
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
        body = read_euroc_groundtruth(gt_csv)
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
