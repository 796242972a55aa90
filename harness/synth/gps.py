"""Simulated consumer GNSS under a canopy, from the ground-truth camera positions.

Error model in the ENU world frame (x east, y north, z up; world origin = ``origin_lat/lon/alt``): a first-order
Gauss-Markov process per axis (1-sigma ``sigma_horizontal_m`` / ``sigma_vertical_m``, correlation time
``correlation_s``) plus 0.3 m white noise, fixes at ``rate_hz``, and outages (exponential lengths with mean
``dropout_mean_s``, covering about ``dropout_fraction`` of the time). The reported ``horizontal_accuracy_m`` is
the receiver's own estimate: the model sigma with +-20 % jitter. Positions go to WGS84 with pymap3d.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from harness.synth.presets import GpsParams
from harness.traj.gps import GpsFixes


def simulate_gps(times_s: np.ndarray, positions_enu: np.ndarray, params: GpsParams,
                 rng: np.random.Generator) -> GpsFixes:
    """GPS fixes for a camera moving through ``positions_enu`` (N,3) at ``times_s`` (N,), seconds/metres."""
    t0, t1 = float(times_s[0]), float(times_s[-1])
    dt = 1.0 / params.rate_hz
    t_fix = np.arange(t0, t1 + 1e-9, dt)
    pos = np.stack([np.interp(t_fix, times_s, positions_enu[:, k]) for k in range(3)], axis=1)
    n = len(t_fix)
    phi = np.exp(-dt / params.correlation_s)
    sig = np.array([params.sigma_horizontal_m / np.sqrt(2)] * 2 + [params.sigma_vertical_m])
    err = np.zeros((n, 3))
    err[0] = rng.normal(0, 1, 3) * sig
    drive = rng.normal(0, 1, (n, 3)) * sig * np.sqrt(1 - phi**2)
    for i in range(1, n):
        err[i] = phi * err[i - 1] + drive[i]
    err += rng.normal(0, 0.3, (n, 3))
    keep = np.ones(n, bool)
    if params.dropout_fraction > 0:
        # alternate good spans and outages with the requested mean duty cycle
        mean_good = params.dropout_mean_s * (1 - params.dropout_fraction) / params.dropout_fraction
        t = t0 + rng.exponential(mean_good)
        while t < t1:
            length = rng.exponential(params.dropout_mean_s)
            keep &= ~((t_fix >= t) & (t_fix < t + length))
            t += length + rng.exponential(mean_good)
    meas = pos + err
    lat, lon, alt = pymap3d.enu2geodetic(meas[:, 0], meas[:, 1], meas[:, 2], params.origin_lat_deg,
                                         params.origin_lon_deg, params.origin_alt_m)
    acc = params.sigma_horizontal_m * rng.uniform(0.8, 1.2, n)
    return GpsFixes(
        timestamps_s=t_fix[keep],
        latitude_deg=np.asarray(lat)[keep],
        longitude_deg=np.asarray(lon)[keep],
        altitude_m=np.asarray(alt)[keep],
        horizontal_accuracy_m=acc[keep],
    )
