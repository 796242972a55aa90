"""Per-frame records of a run (:class:`FrameTable`): what the per-frame files hold and the tracking statistics
read (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class FrameTable:
    """Per-frame records of a run (N frames fed): ``index`` (N,) int, ``timestamps_s`` (N,), ``state`` (N,) str,
    ``segment`` (N,) int (increments at every reset / new map; -1 unknown), ``positions`` (N,3) and ``quat_xyzw``
    (N,4) world-from-camera with NaN where there is no valid pose, ``n_tracked_points`` and ``process_ms`` (N,)
    float (NaN unknown); ``reported_valid`` (N,) bool, the file's own pose-valid flag where it has one (a run
    directory's frames.csv), else None; ``extra`` every other numeric per-frame column by name, in file order (the
    appearance statistics), NaN where empty."""

    index: np.ndarray
    timestamps_s: np.ndarray
    state: np.ndarray
    segment: np.ndarray
    positions: np.ndarray
    quat_xyzw: np.ndarray
    n_tracked_points: np.ndarray = field(default_factory=lambda: np.zeros(0))
    process_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reported_valid: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.timestamps_s)
        for name in ("n_tracked_points", "process_ms"):
            if len(getattr(self, name)) != n:
                object.__setattr__(self, name, np.full(n, np.nan))

    def __len__(self) -> int:
        return len(self.timestamps_s)

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool: the frame has a finite pose."""
        return pose_valid(self.positions, self.quat_xyzw)

    def trajectory(self) -> Trajectory:
        """The frames with a valid pose as a Trajectory."""
        v = self.valid
        return Trajectory(self.timestamps_s[v], self.positions[v], self.quat_xyzw[v])


def pose_valid(positions: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """(N,) bool: finite position and finite, non-zero quaternion."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(quat_xyzw, dtype=np.float64).reshape(-1, 4)
    return np.isfinite(p).all(axis=1) & np.isfinite(q).all(axis=1) & (np.abs(q).sum(axis=1) > 0)
