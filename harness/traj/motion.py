"""How fast the camera moves at each frame: rotation rate (deg/s) and speed (m/s) from a reference trajectory.

The reference (ground truth, world-from-camera) is sampled at the frame times (:func:`harness.traj.sync.interpolate`:
linear in position, slerp in rotation); frame i's rates are those of the step from frame i-1 to frame i (the motion
that brought the camera to it), the angle of R_{i-1}^T R_i over the time between them and the distance between the
two camera centres over that time. The first frame takes the second's rates; frames outside the reference's time
range, and steps of zero duration, are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.traj import quat
from harness.traj.sync import interpolate
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class CameraMotion:
    """Per-frame camera motion, (N,) each: rotation rate in deg/s and speed of the camera centre in m/s."""

    rotation_rate_deg_s: np.ndarray
    speed_m_s: np.ndarray


def camera_motion(reference: Trajectory, timestamps_s: np.ndarray) -> CameraMotion:
    """The reference's rotation rate and speed at every time of ``timestamps_s`` (seconds, increasing)."""
    t = np.asarray(timestamps_s, dtype=np.float64).reshape(-1)
    n = len(t)
    rot = np.full(n, np.nan)
    speed = np.full(n, np.nan)
    if n < 2 or len(reference) < 2:
        return CameraMotion(rot, speed)
    sampled, inside = interpolate(reference, t)
    idx = np.flatnonzero(inside)
    if len(idx) < 2:
        return CameraMotion(rot, speed)
    dt = np.diff(sampled.timestamps_s)
    q = sampled.quat_xyzw
    step_angle = np.degrees(quat.angle(quat.mul(quat.conj(q[:-1]), q[1:])))
    step_dist = np.linalg.norm(np.diff(sampled.positions, axis=0), axis=1)
    consecutive = np.diff(idx) == 1  # both ends sampled and adjacent frames
    ok = consecutive & (dt > 0)
    safe = np.where(dt > 0, dt, 1.0)
    to = idx[1:][ok]
    rot[to] = step_angle[ok] / safe[ok]
    speed[to] = step_dist[ok] / safe[ok]
    if n >= 2 and np.isnan(rot[0]) and inside[0]:
        rot[0], speed[0] = rot[1], speed[1]
    return CameraMotion(rot, speed)
