"""Simulated consumer GNSS under a canopy, from the ground-truth camera positions.

Error model in the ENU world frame (x east, y north, z up; world origin = ``origin_lat/lon/alt``): a first-order
Gauss-Markov process per axis (1-sigma ``sigma_horizontal_m`` / ``sigma_vertical_m``, correlation time
``correlation_s``) plus 0.3 m white noise, fixes at ``rate_hz``, and outages (exponential lengths with mean
``dropout_mean_s``, covering about ``dropout_fraction`` of the time). Canopy multipath (off by default): events
arrive as a Poisson process at ``multipath_per_min`` per minute; each shifts ``multipath_fixes`` consecutive fixes
by a horizontal jump of ``multipath_jump_m`` (uniform magnitude, random direction) plus a vertical jump of up to a
third of it. The reported ``horizontal_accuracy_m`` is the receiver's own estimate: the model sigma with +-20 %
jitter (a receiver fooled by multipath does not know, so it is not inflated). Positions go to WGS84 with pymap3d.

Random draws come in a fixed order (error, noise, outages, accuracy, then multipath), so parameters that leave
multipath off give the same fixes as before it existed.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

from harness.synth.presets import GpsParams
from harness.types.gps import GpsFixes

WHITE_NOISE_M = 0.3
GPS_ERRORS = "gps_errors.csv"  # per-fix truth beside gps.csv when multipath is simulated
GPS_ERRORS_HEADER = ("timestamp", "error_east_m", "error_north_m", "error_up_m", "multipath")


@dataclass(frozen=True)
class SimulatedGps:
    """The reported fixes and, per reported fix, the truth behind them (ENU metres, measured minus true)."""

    fixes: GpsFixes
    error_enu_m: np.ndarray  # (N,3) total error
    correlated_enu_m: np.ndarray  # (N,3) Gauss-Markov part alone
    multipath: np.ndarray  # (N,) bool: the fix is shifted by a multipath event


def simulate_gps(times_s: np.ndarray, positions_enu: np.ndarray, params: GpsParams,
                 rng: np.random.Generator) -> GpsFixes:
    """GPS fixes for a camera moving through ``positions_enu`` (N,3) at ``times_s`` (N,), seconds/metres."""
    return simulate_gps_track(times_s, positions_enu, params, rng).fixes


def simulate_gps_track(times_s: np.ndarray, positions_enu: np.ndarray, params: GpsParams,
                       rng: np.random.Generator) -> SimulatedGps:
    """Like :func:`simulate_gps`, also returning the error of every reported fix and its multipath flag."""
    t0, t1 = float(times_s[0]), float(times_s[-1])
    dt = 1.0 / params.rate_hz
    t_fix = np.arange(t0, t1 + 1e-9, dt)
    pos = np.stack([np.interp(t_fix, times_s, positions_enu[:, k]) for k in range(3)], axis=1)
    n = len(t_fix)
    phi = np.exp(-dt / params.correlation_s)
    sig = np.array([params.sigma_horizontal_m / np.sqrt(2)] * 2 + [params.sigma_vertical_m])
    gm = np.zeros((n, 3))
    gm[0] = rng.normal(0, 1, 3) * sig
    drive = rng.normal(0, 1, (n, 3)) * sig * np.sqrt(1 - phi**2)
    for i in range(1, n):
        gm[i] = phi * gm[i - 1] + drive[i]
    err = gm + rng.normal(0, WHITE_NOISE_M, (n, 3))
    keep = np.ones(n, bool)
    if params.dropout_fraction > 0:
        # alternate good spans and outages with the requested mean duty cycle
        mean_good = params.dropout_mean_s * (1 - params.dropout_fraction) / params.dropout_fraction
        t = t0 + rng.exponential(mean_good)
        while t < t1:
            length = rng.exponential(params.dropout_mean_s)
            keep &= ~((t_fix >= t) & (t_fix < t + length))
            t += length + rng.exponential(mean_good)
    acc = params.sigma_horizontal_m * rng.uniform(0.8, 1.2, n)
    multipath = np.zeros(n, bool)
    if params.multipath_per_min > 0:
        err = err + _multipath_jumps(t_fix, params, rng, multipath)
    meas = pos + err
    lat, lon, alt = pymap3d.enu2geodetic(meas[:, 0], meas[:, 1], meas[:, 2], params.origin_lat_deg,
                                         params.origin_lon_deg, params.origin_alt_m)
    fixes = GpsFixes(
        timestamps_s=t_fix[keep],
        latitude_deg=np.asarray(lat)[keep],
        longitude_deg=np.asarray(lon)[keep],
        altitude_m=np.asarray(alt)[keep],
        horizontal_accuracy_m=acc[keep],
    )
    return SimulatedGps(fixes, err[keep], gm[keep], multipath[keep])


def _multipath_jumps(t_fix: np.ndarray, params: GpsParams, rng: np.random.Generator,
                     flags: np.ndarray) -> np.ndarray:
    """(N,3) ENU offsets of the multipath events over the fix times; sets ``flags`` on the fixes they shift."""
    out = np.zeros((len(t_fix), 3))
    duration = float(t_fix[-1] - t_fix[0]) if len(t_fix) else 0.0
    n_events = rng.poisson(params.multipath_per_min * duration / 60.0)
    starts = np.sort(rng.uniform(t_fix[0], t_fix[-1], n_events)) if n_events else np.zeros(0)
    lo_n, hi_n = params.multipath_fixes
    lo_m, hi_m = params.multipath_jump_m
    for t in starts:
        i = int(np.searchsorted(t_fix, t))
        k = int(rng.integers(lo_n, hi_n + 1))
        mag = rng.uniform(lo_m, hi_m)
        ang = rng.uniform(0, 2 * np.pi)
        up = rng.uniform(-mag / 3, mag / 3)
        sl = slice(i, min(i + k, len(t_fix)))
        out[sl] = [mag * np.cos(ang), mag * np.sin(ang), up]  # a later reflection replaces an earlier one
        flags[sl] = True
    return out


def write_gps_errors(path: Path, track: SimulatedGps) -> None:
    """CSV of the truth behind every fix of gps.csv (same rows): error ENU (m) and multipath flag (0/1)."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(GPS_ERRORS_HEADER)
        for t, e, m in zip(track.fixes.timestamps_s.tolist(), track.error_enu_m.tolist(), track.multipath.tolist()):
            w.writerow([repr(t), *(repr(v) for v in e), int(m)])
