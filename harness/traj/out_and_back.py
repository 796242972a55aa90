"""Out-and-back detection: does a track go out and come back along the same path, and where does it turn?

On a reference track (GPS ENU or ground truth; metres, seconds) smoothed by block means, the turning point is the
farthest point from the start (horizontal distance). The track is out-and-back when all of these hold:

- each leg covers at least ``MIN_LEG_FRACTION`` of the (smoothed) path length;
- the end is back near the start: within ``END_FRACTION`` of the turning point's distance from the start;
- the return leg retraces the outbound one: the median distance of return-leg points to the nearest outbound point
  is at most ``RETRACE_FRACTION`` of the turning point's distance (a loop that closes but follows another path
  fails this).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from harness.traj.scale_drift import block_means, path_distance

MIN_LEG_FRACTION = 0.25
END_FRACTION = 0.25
RETRACE_FRACTION = 0.15
MIN_RADIUS_M = 10.0


@dataclass(frozen=True)
class Turn:
    """The turning point: time (s), path distance from the start along the smoothed track (m), straight-line
    distance from the start (m), and the path's total smoothed length (m)."""

    time_s: float
    path_distance_m: float
    radius_m: float
    path_length_m: float


def find_turn(timestamps_s: np.ndarray, positions: np.ndarray, smooth_s: float = 5.0) -> Turn | None:
    """The turning point of an out-and-back track (module docstring), or None when the track is not one.
    ``positions`` (N,2|3) metres, only the first two axes (east, north) are used; ``timestamps_s`` (N,)."""
    t = np.asarray(timestamps_s, dtype=np.float64).reshape(-1)
    p = np.asarray(positions, dtype=np.float64)[:, :2]
    if len(t) < 10:
        return None
    tm, pm = block_means(p, t, smooth_s)
    if len(tm) < 6:
        return None
    dist = path_distance(pm)
    radial = np.linalg.norm(pm - pm[0], axis=1)
    k = int(np.argmax(radial))
    radius, total = float(radial[k]), float(dist[-1])
    if radius < MIN_RADIUS_M or total <= 0:
        return None
    if not (MIN_LEG_FRACTION <= dist[k] / total <= 1.0 - MIN_LEG_FRACTION):
        return None
    if radial[-1] > END_FRACTION * radius:
        return None
    out, back = pm[: k + 1], pm[k + 1:]
    gap, _ = cKDTree(out).query(back)
    if float(np.median(gap)) > RETRACE_FRACTION * radius:
        return None
    return Turn(float(tm[k]), float(dist[k]), radius, total)
