"""Scale drift: the Sim(3) scale of an estimate in sliding windows of reference path, and its trend over distance.

Windows cover ``window_m`` metres of reference path (distance travelled along the reference, not time), start every
``stride_m`` metres, and each is Umeyama-aligned on its own with scale; the scale maps the estimate onto the
reference metres. All windows are solved at once: the window means and cross-covariances come from prefix sums and
one batched SVD (no loop over windows or poses).

Drift = a robust (Theil-Sen) slope ``b`` of log(scale) against the reference distance at the window centres,
reported as ``100 * (exp(100 b) - 1)`` = % change of scale per 100 m; plus the ratio of the last to the first
window's scale.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.stats import theilslopes

from harness.errors import TrajectoryError

MIN_WINDOW_POSES = 5


#: The most windows one drift is fitted over (a stride far below the path length asks for an array it cannot hold)
MAX_WINDOWS = 100_000

@dataclass(frozen=True)
class ScaleDrift:
    window_m: float
    stride_m: float
    window_start_m: np.ndarray
    window_center_m: np.ndarray
    n_poses: np.ndarray
    scale: np.ndarray  # NaN where a window was too small or degenerate
    drift_pct_per_100m: float
    drift_pct_per_100m_low: float  # 95 % confidence bounds of the Theil-Sen slope
    drift_pct_per_100m_high: float
    ratio_last_first: float
    reason: str = ""  # why the drift and the ratio are NaN ("" when they are numbers)

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                d[k] = [None if not np.isfinite(x) else float(x) for x in v.tolist()]
        return d


def path_distance(positions: np.ndarray) -> np.ndarray:
    """(N,) distance travelled from the first position, metres."""
    p = np.asarray(positions, dtype=np.float64)
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))))


def smoothed_path_distance(positions: np.ndarray, timestamps_s: np.ndarray, smooth_s: float) -> np.ndarray:
    """Distance travelled along noisy ``positions`` (e.g. GPS), metres: the positions are averaged in consecutive
    blocks of ``smooth_s`` seconds, the distance is measured along the polyline through the block means and
    interpolated at each time. A raw noisy track is far longer than the true path (1.5 m noise at 5 Hz more
    than doubles the length of a 1 m/s walk); block means cut that to a fraction of a percent."""
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(timestamps_s, dtype=np.float64)
    if len(p) < 3 or smooth_s <= 0:
        return path_distance(p)
    t_mean, p_mean = block_means(p, t, smooth_s)
    if len(t_mean) < 2:
        return path_distance(p)
    return np.interp(t, t_mean, path_distance(p_mean))


def block_means(positions: np.ndarray, timestamps_s: np.ndarray, smooth_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean time (K,) and mean position (K,m) of consecutive blocks of ``smooth_s`` seconds (empty blocks
    skipped): a noisy track smoothed without shifting it in time."""
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(timestamps_s, dtype=np.float64)
    block = np.floor((t - t[0]) / smooth_s).astype(np.int64)
    _, block = np.unique(block, return_inverse=True)
    count = np.bincount(block).astype(np.float64)
    t_mean = np.bincount(block, weights=t) / count
    p_mean = np.column_stack([np.bincount(block, weights=p[:, k]) / count for k in range(p.shape[1])])
    return t_mean, p_mean


def window_scales(
    ref: np.ndarray,
    est: np.ndarray,
    starts_m: np.ndarray,
    window_m: float,
    distance_m: np.ndarray,
    weights: np.ndarray | None = None,
    min_poses: int = MIN_WINDOW_POSES,
) -> tuple[np.ndarray, np.ndarray]:
    """Umeyama Sim(m) scale of ``est`` -> ``ref`` (both (N,m)) in each window [start, start + window_m] of
    ``distance_m`` (N,) non-decreasing. Returns (scales, pose counts); NaN scale for windows with fewer than
    ``min_poses`` poses or a degenerate (collinear) configuration."""
    x = np.asarray(est, dtype=np.float64)
    y = np.asarray(ref, dtype=np.float64)
    n, m = x.shape
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64).reshape(n)
    x = x - x.mean(axis=0)  # centre for numerically safe prefix sums
    y = y - y.mean(axis=0)
    zero = np.zeros((1,))
    cw = np.concatenate((zero, np.cumsum(w)))
    cx = np.concatenate((np.zeros((1, m)), np.cumsum(w[:, None] * x, axis=0)))
    cy = np.concatenate((np.zeros((1, m)), np.cumsum(w[:, None] * y, axis=0)))
    cxx = np.concatenate((zero, np.cumsum(w * np.einsum("ij,ij->i", x, x))))
    cyx = np.concatenate((np.zeros((1, m, m)), np.cumsum(w[:, None, None] * np.einsum("ni,nj->nij", y, x), axis=0)))
    lo = np.searchsorted(distance_m, starts_m, side="left")
    hi = np.searchsorted(distance_m, starts_m + window_m, side="right")
    count = hi - lo
    sw = cw[hi] - cw[lo]
    ok = (count >= min_poses) & (sw > 0)
    sw_safe = np.where(ok, sw, 1.0)
    mx = (cx[hi] - cx[lo]) / sw_safe[:, None]
    my = (cy[hi] - cy[lo]) / sw_safe[:, None]
    sigma_x = (cxx[hi] - cxx[lo]) / sw_safe - np.einsum("ij,ij->i", mx, mx)
    cov = (cyx[hi] - cyx[lo]) / sw_safe[:, None, None] - np.einsum("wi,wj->wij", my, mx)
    u, d, vt = np.linalg.svd(cov)
    sign = np.ones((len(starts_m), m))
    sign[:, -1] = np.where(np.linalg.det(u) * np.linalg.det(vt) < 0, -1.0, 1.0)
    rank_ok = np.count_nonzero(d > 1e-12 * np.maximum(d[:, :1], 1e-300), axis=1) >= m - 1
    ok &= rank_ok & (sigma_x > 0)
    scale = np.where(ok, (d * sign).sum(axis=1) / np.where(sigma_x > 0, sigma_x, 1.0), np.nan)
    return scale, count


def scale_drift(
    ref_positions: np.ndarray,
    est_positions: np.ndarray,
    window_m: float = 50.0,
    stride_m: float | None = None,
    weights: np.ndarray | None = None,
    min_poses: int = MIN_WINDOW_POSES,
    distance_m: np.ndarray | None = None,
) -> ScaleDrift:
    """Per-window Sim(3) scale and its drift over reference distance (module docstring). ``ref_positions`` and
    ``est_positions`` are (N,3) (or (N,2) for horizontal-only) matched positions in time order; ``stride_m``
    defaults to half the window. ``distance_m`` (N,) overrides the distance travelled along the reference (e.g.
    measured on a smoothed GPS track, since noise inflates the length of a raw one)."""
    ref = np.asarray(ref_positions, dtype=np.float64)
    est = np.asarray(est_positions, dtype=np.float64)
    if ref.shape != est.shape or len(ref) < min_poses:
        raise TrajectoryError(f"scale drift needs >= {min_poses} matched positions, got {len(ref)}")
    if window_m <= 0:
        raise TrajectoryError(f"window must be positive, got {window_m} m", field="window_m")
    stride = window_m / 2.0 if stride_m is None else float(stride_m)
    if stride <= 0:
        raise TrajectoryError(f"stride must be positive, got {stride} m", field="stride_m")
    if distance_m is None:
        dist = path_distance(ref)
    else:
        dist = np.asarray(distance_m, dtype=np.float64).reshape(-1)
        if len(dist) != len(ref) or np.any(np.diff(dist) < 0):
            raise TrajectoryError("distance_m must be (N,) and non-decreasing")
    total = float(dist[-1])
    if total < window_m:
        raise TrajectoryError(
            f"the reference path is {total:.1f} m long, shorter than one {window_m:g} m window",
            field="window_m",
        )
    n_windows = (total - window_m) / stride + 1
    if n_windows > MAX_WINDOWS:
        raise TrajectoryError(
            f"{n_windows:.3g} windows of {window_m:g} m every {stride:g} m over {total:.1f} m of path is more than "
            f"{MAX_WINDOWS}", field="stride_m",
            expected=f"a stride of at least {(total - window_m) / MAX_WINDOWS:.3g} m")
    starts = np.arange(0.0, total - window_m + 1e-9, stride)
    scale, count = window_scales(ref, est, starts, window_m, dist, weights, min_poses)
    centers = starts + window_m / 2.0
    good = np.isfinite(scale) & (scale > 0)
    if good.sum() >= 2:
        slope, _, low, high = theilslopes(np.log(scale[good]), centers[good])
        pct = lambda b: float(100.0 * np.expm1(100.0 * b))
        drift, drift_lo, drift_hi = pct(slope), pct(low), pct(high)
        first, last = scale[good][0], scale[good][-1]
        ratio = float(last / first)
    else:
        drift = drift_lo = drift_hi = ratio = float("nan")
    reason = "" if good.sum() >= 2 else (
        f"{int(good.sum())} of {len(starts)} window(s) of {window_m:g} m (stride {stride:g} m, over {total:.1f} m "
        f"of path) with a scale; a drift needs 2")  # fmt: skip
    return ScaleDrift(float(window_m), stride, starts, centers, count, scale, drift, drift_lo, drift_hi, ratio,
                      reason)  # fmt: skip
