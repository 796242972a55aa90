"""Time association of a reference and an estimate, and interpolation of a reference at other times.

:func:`associate` reproduces evo's default ``associate_trajectories`` (``SyncMethod.nearest_time``) exactly, but
vectorised: it starts from the trajectory with fewer poses (so none of its poses is lost), finds for each of its
timestamps the nearest one of the other trajectory (binary search; on a tie the earlier pose wins, as in evo), and
keeps the pair if ``|dt| <= t_max_diff``. ``t_offset_s`` is added to the estimate's timestamps for the matching only.
A pose of the longer trajectory may be matched more than once, as in evo. The nearest-time matching itself is
:func:`harness.types.timestamps.matching_time_indices`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.errors import TrajectoryError
from harness.traj import quat
from harness.types.timestamps import matching_time_indices
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class Association:
    """Index pairs: ``ref_index[k]`` matches ``est_index[k]``, both (M,) int, increasing along the shorter one."""

    ref_index: np.ndarray
    est_index: np.ndarray

    def __len__(self) -> int:
        return len(self.ref_index)


def associate(
    ref: Trajectory,
    est: Trajectory,
    t_max_diff: float = 0.01,
    t_offset_s: float = 0.0,
    *,
    ref_name: str = "reference",
    est_name: str = "estimate",
) -> Association:
    """Match ``ref`` and ``est`` poses by nearest timestamp, evo-identical (see module docstring).

    Raises :class:`TrajectoryError` (naming both files and suggesting ``--t-max-diff`` / ``--t-offset``) when no
    pair matches.
    """
    for traj, name in ((ref, ref_name), (est, est_name)):
        if len(traj) and np.any(np.diff(traj.timestamps_s) < 0):
            raise TrajectoryError("timestamps are not sorted", file=name, field="timestamp",
                                  expected="increasing timestamps", hint="sort the file by time")
    est_longer = len(est) > len(ref)
    if est_longer:
        i_ref, i_est = matching_time_indices(ref.timestamps_s, est.timestamps_s, t_max_diff, t_offset_s)
    else:
        i_est, i_ref = matching_time_indices(est.timestamps_s, ref.timestamps_s, t_max_diff, -t_offset_s)
    if len(i_ref) == 0:
        raise TrajectoryError(
            f"no matching timestamps between {ref_name} ({_span(ref)}) and {est_name} ({_span(est)}) within "
            f"{t_max_diff} s and time offset {t_offset_s} s",
            file=est_name,
            hint="check both files cover the same time span (and use the same clock), "
            "or try a larger --t-max-diff or a --t-offset",
        )
    return Association(i_ref, i_est)


def _span(traj: Trajectory) -> str:
    if not len(traj):
        return "empty"
    return f"{len(traj)} poses, {traj.timestamps_s[0]:.3f}..{traj.timestamps_s[-1]:.3f} s"


def interpolate(
    ref: Trajectory, timestamps_s: np.ndarray, *, max_gap_s: float | None = None
) -> tuple[Trajectory, np.ndarray]:
    """Sample ``ref`` at ``timestamps_s``: linear in position, slerp in rotation.

    Only times inside ``ref``'s time range are sampled (no extrapolation); with ``max_gap_s``, times that fall in a
    gap of ``ref`` longer than that (e.g. a GPS dropout) are skipped too. Returns the sampled trajectory and the
    (len(timestamps_s),) boolean mask of the times that were sampled.
    """
    t = np.asarray(timestamps_s, dtype=np.float64).reshape(-1)
    if len(ref) < 2:
        raise TrajectoryError(f"needs at least 2 poses to interpolate, has {len(ref)}")
    tr = ref.timestamps_s
    ok = (t >= tr[0]) & (t <= tr[-1])
    i = np.clip(np.searchsorted(tr, t, side="left"), 1, len(tr) - 1)
    t0, t1 = tr[i - 1], tr[i]
    if max_gap_s is not None:
        exact = (t == t0) | (t == t1)
        ok &= ((t1 - t0) <= max_gap_s) | exact
    t, i, t0, t1 = t[ok], i[ok], t0[ok], t1[ok]
    dt = t1 - t0
    frac = np.clip(np.where(dt > 0, (t - t0) / np.where(dt > 0, dt, 1.0), 0.0), 0.0, 1.0)
    p = ref.positions[i - 1] + frac[:, None] * (ref.positions[i] - ref.positions[i - 1])
    q = quat.slerp(ref.quat_xyzw[i - 1], ref.quat_xyzw[i], frac) if len(t) else np.zeros((0, 4))
    return Trajectory(t, p, q), ok


def interpolate_at(ref: Trajectory, timestamps_s: np.ndarray) -> Trajectory:
    """Slerp ``ref`` at every time in ``timestamps_s`` (all must lie inside its range; else TrajectoryError)."""
    out, ok = interpolate(ref, timestamps_s)
    if not ok.all():
        raise TrajectoryError(f"{int((~ok).sum())} requested times lie outside the reference time range")
    return out


__all__ = ["Association", "associate", "interpolate", "interpolate_at"]
