"""A timestamped trajectory of world-from-camera poses (pure numpy/scipy, no I/O)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Trajectory:
    """Poses world-from-camera at ``timestamps_s`` (N,), ``positions`` (N,3) metres, ``quat_xyzw`` (N,4) unit.

    Instances are immutable: every operation returns a new Trajectory.
    """

    timestamps_s: np.ndarray
    positions: np.ndarray
    quat_xyzw: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.timestamps_s, dtype=np.float64).reshape(-1)
        p = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(self.quat_xyzw, dtype=np.float64).reshape(-1, 4)
        if not (len(t) == len(p) == len(q)):
            raise ValueError(f"length mismatch: {len(t)} timestamps, {len(p)} positions, {len(q)} quaternions")
        for name, arr in (("timestamps_s", t), ("positions", p), ("quat_xyzw", q)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.timestamps_s)

    @classmethod
    def from_matrices(cls, timestamps_s: np.ndarray, poses: np.ndarray) -> "Trajectory":
        """From (N,4,4) world-from-camera matrices."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        quat = Rotation.from_matrix(poses[:, :3, :3]).as_quat() if len(poses) else np.zeros((0, 4))
        return cls(timestamps_s, poses[:, :3, 3], quat)

    def matrices(self) -> np.ndarray:
        """(N,4,4) world-from-camera matrices."""
        out = np.tile(np.eye(4), (len(self), 1, 1))
        if len(self):
            out[:, :3, :3] = Rotation.from_quat(self.quat_xyzw).as_matrix()
            out[:, :3, 3] = self.positions
        return out

    def subset(self, mask_or_index: np.ndarray) -> "Trajectory":
        return Trajectory(
            self.timestamps_s[mask_or_index], self.positions[mask_or_index], self.quat_xyzw[mask_or_index]
        )

    def path_length_m(self) -> float:
        """Total distance travelled along the positions, metres."""
        if len(self) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())
