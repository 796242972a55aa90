"""Generated trajectories for the trajectory-toolkit tests: a smooth forest-trail reference and a monocular-like
estimate with a known Sim(3), noise and scale drift."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.traj.align import Sim3
from harness.types.trajectory import Trajectory


def trail(n: int = 6000, length_m: float = 600.0, rate_hz: float = 10.0, t0: float = 1000.0, seed: int = 0) -> Trajectory:
    """A winding 3-D trail of ``length_m`` metres sampled at ``n`` poses (camera looking along the path)."""
    s = np.linspace(0.0, 1.0, n)
    x = length_m / 3.0 * np.sin(2 * np.pi * s) + length_m / 6.0 * s
    y = length_m / 4.0 * (1 - np.cos(2 * np.pi * s)) + 10.0 * np.sin(9 * np.pi * s)
    z = 3.0 * np.sin(5 * np.pi * s)
    p = np.column_stack((x, y, z))
    # rescale so that the path length is length_m
    p *= length_m / np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    fwd = np.gradient(p, axis=0)
    yaw = np.arctan2(fwd[:, 1], fwd[:, 0])
    pitch = -np.arctan2(fwd[:, 2], np.linalg.norm(fwd[:, :2], axis=1))
    rot = Rotation.from_euler("zyx", np.column_stack((yaw, pitch, 0.02 * np.sin(20 * np.pi * s))))
    return Trajectory(t0 + np.arange(n) / rate_hz, p, rot.as_quat())


TRUE_SIM3 = Sim3(Rotation.from_euler("xyz", [20.0, -35.0, 110.0], degrees=True).as_matrix(),
                 np.array([12.0, -4.0, 2.5]), 0.37)


def monocular_estimate(
    ref: Trajectory,
    est_to_ref: Sim3 = TRUE_SIM3,
    noise_m: float = 0.0,
    drift_pct_per_100m: float = 0.0,
    seed: int = 1,
) -> Trajectory:
    """The estimate whose Sim(3) onto ``ref`` is ``est_to_ref`` (scale 0.37 by default), with isotropic position
    noise (std ``noise_m`` in reference metres) and a scale est->ref that grows ``drift_pct_per_100m`` % per 100 m
    of reference path."""
    rng = np.random.default_rng(seed)
    r_inv = est_to_ref.rotation.T
    dist = ref.distances_m()
    steps = np.diff(ref.positions, axis=0)
    scale = est_to_ref.scale * (1.0 + drift_pct_per_100m / 100.0) ** (0.5 * (dist[1:] + dist[:-1]) / 100.0)
    est_steps = (steps @ r_inv.T) / scale[:, None]
    p0 = r_inv @ (ref.positions[0] - est_to_ref.translation) / est_to_ref.scale
    p = np.vstack((p0, p0 + np.cumsum(est_steps, axis=0)))
    p += rng.normal(0.0, noise_m, p.shape) / est_to_ref.scale
    rot = Rotation.from_matrix(r_inv) * ref.rotations()
    return Trajectory(ref.timestamps_s, p, rot.as_quat())
