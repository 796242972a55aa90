"""Generated walks for scale-drift tests and the benchmark: the synthetic forest's trail path (out only, or out and
back), a monocular-like estimate whose scale follows a given function of distance, and simulated GPS (the synthetic
forest's Gauss-Markov receiver model). No rendering."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from harness.synth.gps import simulate_gps
from harness.synth.motion import build_motion
from harness.synth.presets import GpsParams, make_params
from harness.types.gps import GpsFixes
from harness.types.trajectory import Trajectory

EST_ROTATION = Rotation.from_euler("xyz", [20.0, -35.0, 110.0], degrees=True).as_matrix()
EST_SCALE = 0.37  # est -> metres at the start


def walk(length_m: float = 600.0, return_leg: bool = False, rate_hz: float = 10.0, speed_m_s: float = 1.0,
         seed: int = 0) -> Trajectory:
    """Ground truth (world-from-camera, ENU metres, seconds) of the synthetic trail profile: ``length_m`` of path in
    all (out only, or ``length_m / 2`` out, a U-turn and the same trail back 1.2 m to the side) at ``speed_m_s``."""
    out_m = length_m / 2.0 if return_leg else length_m
    duration = length_m / speed_m_s
    frames = int(round(duration * rate_hz))
    params = make_params("trail", frames=frames, fps=rate_hz, seed=seed,
                         motion={"length_m": out_m, "return_leg": return_leg})
    motion = build_motion(params, np.random.default_rng(seed))
    t = np.arange(frames) / rate_hz
    return Trajectory.from_matrices(1000.0 + t, motion.poses_world_from_cam(t))


def drifting_estimate(ref: Trajectory, scale_of_distance: Callable[[np.ndarray], np.ndarray],
                      noise_m: float = 0.02, seed: int = 1) -> Trajectory:
    """An estimate in an arbitrary frame (rotation EST_ROTATION) whose scale est -> reference at reference distance
    D (m) is ``scale_of_distance(D)``: each reference step is divided by the scale at its midpoint; isotropic
    position noise ``noise_m`` reference metres."""
    rng = np.random.default_rng(seed)
    dist = ref.distances_m()
    steps = np.diff(ref.positions, axis=0)
    scale = np.asarray(scale_of_distance(0.5 * (dist[1:] + dist[:-1])), dtype=np.float64)
    r_inv = EST_ROTATION.T
    est_steps = (steps @ r_inv.T) / scale[:, None]
    p = np.vstack((np.zeros(3), np.cumsum(est_steps, axis=0)))
    p += rng.normal(0.0, noise_m, p.shape) / EST_SCALE
    rot = Rotation.from_matrix(r_inv) * ref.rotations()
    return Trajectory(ref.timestamps_s, p, rot.as_quat())


def constant_drift(pct_per_100m: float, scale0: float = EST_SCALE) -> Callable[[np.ndarray], np.ndarray]:
    """Scale ``scale0 * (1 + pct/100)^(D/100)``."""
    return lambda d: scale0 * (1.0 + pct_per_100m / 100.0) ** (np.asarray(d) / 100.0)


def gps_fixes(ref: Trajectory, sigma_m: float, correlation_s: float = 20.0, rate_hz: float = 1.0,
              seed: int = 0, dropout_fraction: float = 0.0) -> GpsFixes:
    """Simulated fixes (harness.synth.gps): Gauss-Markov error of 1-sigma ``sigma_m`` horizontal (and vertical),
    correlation time ``correlation_s``, plus 0.3 m white noise."""
    params = GpsParams(rate_hz=rate_hz, sigma_horizontal_m=sigma_m, sigma_vertical_m=sigma_m,
                       correlation_s=correlation_s, dropout_fraction=dropout_fraction)
    return simulate_gps(ref.timestamps_s, ref.positions, params, np.random.default_rng(seed))
