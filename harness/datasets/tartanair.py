"""TartanAir (simulated; the forest environments ``seasonsforest``, ``seasonsforest_winter``, ``gascola``):
``<env>/<Easy|Hard>/P000/{image_left/000000_left.png, pose_left.txt}`` (and ``image_right`` / ``pose_right.txt``),
one pose a line per image, ``tx ty tz qx qy qz qw`` of the camera in NED (x forward, y right, z down, in a
world frame with the same axes), metres. Pinhole 640x480, fx = fy = 320, cx = 320, cy = 240, no distortion.

No timestamps and no frame rate are published: ``fps`` is required (t = index / fps); the catalog entries use
10 Hz. Poses go to the camera frame (x right, y down, z forward) by conjugation with the axis permutation C
(camera from NED): ``T_world_cam = C @ T_ned @ C^T`` (the world frame turns the same way, which a Sim(3)
alignment absorbs). A folder of trajectories (``Easy/``) opens its first one unless ``trajectory`` names one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from harness.calibration import Calibration
from harness.datasets._common import ReaderOptions, parse_options, resolve_calibration
from harness.datasets._multicam import images_in
from harness.datasets.canonical import ImageListSource
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError
from harness.formats.tartanair_poses import read_tartanair_poses
from harness.types.trajectory import Trajectory

FORMAT = "tartanair"
#: camera axes (x right, y down, z forward) from NED body axes (x forward, y right, z down)
CAM_FROM_NED = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


class TartanAirOptions(ReaderOptions):
    fps: float | None = Field(None, gt=0)
    """Frame rate to assume (Hz): TartanAir publishes none (t = index / fps)."""
    camera: Literal["image_left", "image_right"] = "image_left"
    """Image folder: image_left (default) or image_right."""
    trajectory: str | None = None
    """Trajectory folder (P000, P001, ...) when the path holds several; default the first."""


def _is_trajectory(path: Path) -> bool:
    return (path / "image_left").is_dir() and (path / "pose_left.txt").is_file()


def trajectories(path: Path) -> list[Path]:
    """The trajectory folders at ``path``: itself, or the nearest sub-folders (``Easy/P000``...) up to 4 levels down."""
    if _is_trajectory(path):
        return [path]
    if not path.is_dir():
        return []
    for depth in range(1, 5):  # an extracted archive nests <env>/<env>/Easy/P000
        found = sorted(p.parent for p in path.glob("*/" * depth + "pose_left.txt") if _is_trajectory(p.parent))
        if found:
            return found
    return []


def detect(path: Path) -> bool:
    return bool(trajectories(path))


def tartanair_calibration(fps: float) -> Calibration:
    return Calibration(name="TartanAir pinhole 640x480 (published intrinsics)", width=640, height=480, fx=320.0,
                       fy=320.0, cx=320.0, cy=240.0, fps=fps)


def read_ned_poses(file: Path, timestamps_s: np.ndarray) -> Trajectory:
    """``pose_*.txt`` (NED, one pose per image) -> world-from-camera in camera axes, at the image times."""
    positions, quat_xyzw = read_tartanair_poses(file)
    if len(positions) != len(timestamps_s):
        raise DatasetError(f"{len(positions)} poses but {len(timestamps_s)} images", file=file,
                           expected="one pose per image, in image order")
    ned = Trajectory(timestamps_s, positions, quat_xyzw).matrices()
    c = np.eye(4)
    c[:3, :3] = CAM_FROM_NED
    return Trajectory.from_matrices(timestamps_s, c @ ned @ c.T)


def open_tartanair(path: Path, **options: Any) -> Sequence:
    opts = parse_options(TartanAirOptions, options, FORMAT)
    found = trajectories(path)
    if not found:
        raise DatasetError("no TartanAir trajectory", file=path, expected="image_left/ and pose_left.txt")
    if opts.trajectory is not None:
        chosen = [p for p in found if p.name == opts.trajectory]
        if not chosen:
            raise DatasetError(f"no trajectory '{opts.trajectory}'", file=path, field="trajectory",
                               expected="one of: " + ", ".join(p.name for p in found))
        traj = chosen[0]
    else:
        traj = found[0]
    if opts.fps is None:
        raise DatasetError("TartanAir publishes no timestamps or frame rate", file=traj / "pose_left.txt",
                           field="fps", expected="a frame rate in Hz",
                           hint="pass fps=N (`harness dataset info PATH --fps N`); to run on it, prepare "
                           "it as a catalog entry (`harness dataset prepare tartanair_gascola --from PATH --fps N "
                           "--link`), whose TartanAir entries assume 10 Hz")
    folder = traj / opts.camera
    files = images_in(folder)
    t = np.arange(len(files), dtype=np.float64) / opts.fps
    pose_file = traj / (opts.camera.replace("image_", "pose_") + ".txt")
    gt = read_ned_poses(pose_file, t) if pose_file.is_file() else None
    cal = resolve_calibration(opts.calibration) or tartanair_calibration(opts.fps)
    env = traj.parent.parent.name if traj.parent.name in ("Easy", "Hard") else traj.parent.name
    name = "_".join(p for p in (env, traj.parent.name, traj.name) if p)
    return Sequence(ImageListSource(folder, files, t), cal, name=name, ground_truth=gt, camera=opts.camera,
                    cameras=tuple(c for c in ("image_left", "image_right") if (traj / c).is_dir()))
