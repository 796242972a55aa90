"""The driver output contract's writer side, numpy only (imported by system child processes, so it stays light:
no pydantic, no scipy). See :mod:`runners.base` for the contract."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import numpy as np

DRIVER_FRAMES = "driver_frames.csv"
KEYFRAMES = "keyframes.tum"
POINTS = "points.ply"
DRIVER_COLUMNS = (
    "index",
    "timestamp",
    "state",
    "segment",
    "n_tracked_points",
    "process_ms",
    "tx",
    "ty",
    "tz",
    "qx",
    "qy",
    "qz",
    "qw",
)
DRIVER_HEADER = ",".join(DRIVER_COLUMNS)


class FrameState(str, Enum):
    """Per-frame tracking state in ``driver_frames.csv``."""

    not_initialised = "not_initialised"
    ok = "ok"
    recently_lost = "recently_lost"
    lost = "lost"


def quat_xyzw_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a 3x3 rotation matrix (Shepperd's method; numpy only, so that
    driver processes need not import scipy)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array([0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s])
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = np.array([(r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = np.array([(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


class DriverFramesWriter:
    """Appends rows to ``driver_frames.csv``, flushed after every frame."""

    def __init__(self, path: Path):
        self._fh = open(path, "w", buffering=1)
        self._fh.write(DRIVER_HEADER + "\n")
        self._fh.flush()

    def write(
        self,
        index: int,
        timestamp_s: float,
        state: FrameState | str,
        segment: int,
        n_tracked_points: int,
        process_ms: float,
        pose_world_from_cam: np.ndarray | None,
    ) -> None:
        state = FrameState(state).value
        pose_txt = ",,,,,,"
        if pose_world_from_cam is not None and np.all(np.isfinite(pose_world_from_cam)):
            m = np.asarray(pose_world_from_cam, dtype=float)
            q = quat_xyzw_from_matrix(m[:3, :3])
            pose_txt = ",".join(f"{v:.9g}" for v in (*m[:3, 3], *q))
        self._fh.write(
            f"{index},{timestamp_s:.9f},{state},{segment},{n_tracked_points},{process_ms:.3f},{pose_txt}\n"
        )
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> DriverFramesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_tum(path: Path, traj: object) -> None:
    """Write a Trajectory (anything with timestamps_s, positions, quat_xyzw) as TUM lines ``t tx ty tz qx qy qz qw``."""
    with open(path, "w") as fh:
        fh.writelines(f"{t:.9f} {p[0]:.9g} {p[1]:.9g} {p[2]:.9g} {q[0]:.9g} {q[1]:.9g} {q[2]:.9g} {q[3]:.9g}\n" for t, p, q in zip(traj.timestamps_s, traj.positions, traj.quat_xyzw))
