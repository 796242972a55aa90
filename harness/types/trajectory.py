"""A timestamped trajectory of world-from-camera poses (pure numpy/scipy, no I/O)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from harness.errors import TrajectoryError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Trajectory:
    """Poses world-from-camera at ``timestamps_s`` (N,), ``positions`` (N,3) metres, ``quat_xyzw`` (N,4) unit.

    Instances are immutable: every operation returns a new Trajectory. Quaternions are stored as given (the file's
    values); every rotation computed from them is normalised, as evo does. ``positions_only``: a 3-DoF reference
    (total station, GNSS) whose quaternions are identity placeholders: only its positions may be scored.
    """

    timestamps_s: np.ndarray
    positions: np.ndarray
    quat_xyzw: np.ndarray
    positions_only: bool = False

    def __post_init__(self) -> None:
        t = np.array(self.timestamps_s, dtype=np.float64).reshape(-1)
        p = np.array(self.positions, dtype=np.float64).reshape(-1, 3)
        q = np.array(self.quat_xyzw, dtype=np.float64).reshape(-1, 4)
        if not (len(t) == len(p) == len(q)):
            raise ValueError(f"length mismatch: {len(t)} timestamps, {len(p)} positions, {len(q)} quaternions")
        for name, arr in (("timestamps_s", t), ("positions", p), ("quat_xyzw", q)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.timestamps_s)

    @classmethod
    def from_matrices(cls, timestamps_s: np.ndarray, poses: np.ndarray) -> Trajectory:
        """From (N,4,4) (or (N,3,4)) world-from-camera matrices; rotations are projected onto SO(3)."""
        poses = np.asarray(poses, dtype=np.float64)
        poses = poses.reshape(-1, poses.shape[-2], 4) if poses.size else np.zeros((0, 4, 4))
        quat = Rotation.from_matrix(poses[:, :3, :3]).as_quat() if len(poses) else np.zeros((0, 4))
        return cls(timestamps_s, poses[:, :3, 3], quat)

    @classmethod
    def from_positions(cls, timestamps_s: np.ndarray, positions: np.ndarray, *,
                       positions_only: bool = False) -> Trajectory:
        """Position-only data (e.g. GPS in ENU): identity orientations (``positions_only`` marks them as such)."""
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        quat = np.zeros((len(positions), 4))
        quat[:, 3] = 1.0
        return cls(timestamps_s, positions, quat, positions_only)

    def rotations(self) -> Rotation:
        """Orientations as one vectorised scipy Rotation (normalised)."""
        return Rotation.from_quat(self.quat_xyzw)

    def rotation_matrices(self) -> np.ndarray:
        """(N,3,3) world-from-camera rotation matrices."""
        if not len(self):
            return np.zeros((0, 3, 3))
        return self.rotations().as_matrix()

    def matrices(self) -> np.ndarray:
        """(N,4,4) world-from-camera matrices."""
        out = np.tile(np.eye(4), (len(self), 1, 1))
        if len(self):
            out[:, :3, :3] = self.rotation_matrices()
            out[:, :3, 3] = self.positions
        return out

    def subset(self, mask_or_index: np.ndarray | slice) -> Trajectory:
        """The poses selected by a boolean mask, an index array or a slice."""
        return Trajectory(
            self.timestamps_s[mask_or_index], self.positions[mask_or_index], self.quat_xyzw[mask_or_index],
            self.positions_only,
        )

    def with_timestamps(self, timestamps_s: np.ndarray) -> Trajectory:
        return Trajectory(timestamps_s, self.positions, self.quat_xyzw, self.positions_only)

    def shifted(self, offset_s: float) -> Trajectory:
        """Timestamps plus ``offset_s`` seconds."""
        return self.with_timestamps(self.timestamps_s + offset_s)

    def step_lengths_m(self) -> np.ndarray:
        """(N-1,) distances between consecutive positions, metres."""
        return np.linalg.norm(self.positions[:-1] - self.positions[1:], axis=1)

    def distances_m(self) -> np.ndarray:
        """(N,) distance travelled from the first pose, metres (evo's ``accumulated_distances``)."""
        if not len(self):
            return np.zeros(0)
        return np.concatenate(([0.0], np.cumsum(self.step_lengths_m())))

    def path_length_m(self) -> float:
        """Total distance travelled along the positions, metres."""
        if len(self) < 2:
            return 0.0
        return float(self.step_lengths_m().sum())

    def duration_s(self) -> float:
        return float(self.timestamps_s[-1] - self.timestamps_s[0]) if len(self) else 0.0

    def validate(self, source: str = "trajectory", *, allow_duplicates: bool = False) -> Trajectory:
        """Raise :class:`TrajectoryError` naming ``source`` on NaN values, zero quaternions, decreasing timestamps
        or (unless ``allow_duplicates``: evo accepts them, and evo's own test files contain some) duplicate
        timestamps; return self for chaining."""
        if not len(self):
            raise TrajectoryError("contains no poses", file=source, hint="check the file is not empty")
        columns = (("timestamp", self.timestamps_s), ("position", self.positions), ("quaternion", self.quat_xyzw))
        for name, arr in columns:
            finite = np.isfinite(arr) if arr.ndim == 1 else np.isfinite(arr).all(axis=1)
            if not finite.all():
                i = int(np.flatnonzero(~finite)[0])
                raise TrajectoryError(
                    f"pose {i} (0-based, comments not counted) has a non-finite {name}",
                    file=source,
                    field=name,
                    expected="finite numbers",
                    hint="drop poses without a valid estimate before writing the file",
                )
        norms = np.linalg.norm(self.quat_xyzw, axis=1)
        if np.any(norms < 1e-9):
            i = int(np.flatnonzero(norms < 1e-9)[0])
            raise TrajectoryError(f"pose {i} has a zero quaternion", file=source, field="quaternion",
                                  expected="a unit quaternion")
        if len(self) > 1:
            d = np.diff(self.timestamps_s)
            bad = d < 0 if allow_duplicates else d <= 0
            if allow_duplicates and np.any(d == 0):
                log.info("%s: %d duplicate timestamps (kept; matching picks one pose per time, as evo does)",
                            source, int(np.sum(d == 0)))
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                kind = "duplicate" if d[i] == 0 else "decreasing"
                raise TrajectoryError(
                    f"{kind} timestamps at poses {i} and {i + 1} ({self.timestamps_s[i]:.9f} s, "
                    f"{self.timestamps_s[i + 1]:.9f} s)",
                    file=source,
                    field="timestamp",
                    expected="strictly increasing timestamps",
                    hint=("sort the file by time and remove repeated poses, or pass --allow-duplicate-timestamps to "
                          "keep them as evo does (matching then picks one pose per time)"),
                )
        return self
