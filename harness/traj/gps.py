"""GPS fixes (:class:`harness.types.gps.GpsFixes`, geodetic) converted to a local ENU frame.

ENU (east, north, up; metres) is about the first kept fix unless an origin is given; conversions use pymap3d
(WGS84), not hand-written geodesy. Outlier rejection and accuracy weights prepare fixes as a position-only
reference for :mod:`harness.traj.api`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from harness.types.gps import GpsFixes

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnuOrigin:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float


def enu_origin(fixes: GpsFixes) -> EnuOrigin:
    """The first fix (altitude 0 when unknown)."""
    alt = float(fixes.altitude_m[0]) if np.isfinite(fixes.altitude_m[0]) else 0.0
    return EnuOrigin(float(fixes.latitude_deg[0]), float(fixes.longitude_deg[0]), alt)


def to_enu(fixes: GpsFixes, origin: EnuOrigin | None = None) -> tuple[np.ndarray, EnuOrigin]:
    """(N,3) east, north, up metres about ``origin`` (default: the first fix). Unknown altitudes become the
    origin's altitude (up = 0)."""
    import pymap3d

    origin = origin or enu_origin(fixes)
    alt = np.where(np.isfinite(fixes.altitude_m), fixes.altitude_m, origin.altitude_m)
    e, n, u = pymap3d.geodetic2enu(
        np.asarray(fixes.latitude_deg, float), np.asarray(fixes.longitude_deg, float), np.asarray(alt, float),
        origin.latitude_deg, origin.longitude_deg, origin.altitude_m,
    )
    return np.column_stack((e, n, u)), origin


def from_enu(enu: np.ndarray, origin: EnuOrigin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`to_enu`: (lat_deg, lon_deg, alt_m) of (N,3) ENU metres."""
    import pymap3d

    enu = np.asarray(enu, dtype=np.float64).reshape(-1, 3)
    lat, lon, alt = pymap3d.enu2geodetic(enu[:, 0], enu[:, 1], enu[:, 2],
                                         origin.latitude_deg, origin.longitude_deg, origin.altitude_m)
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def reject_outliers(
    enu: np.ndarray,
    timestamps_s: np.ndarray,
    accuracy_m: np.ndarray,
    *,
    max_accuracy_m: float | None = None,
    window: int = 5,
    n_sigma: float = 5.0,
    min_outlier_m: float = 5.0,
) -> np.ndarray:
    """(N,) bool mask of fixes to keep.

    A fix is rejected when its reported accuracy is worse than ``max_accuracy_m``, or when it is a jump: its
    horizontal distance to the running median of the fixes within ``window`` on either side exceeds both
    ``min_outlier_m`` and ``n_sigma`` robust standard deviations (1.4826 MAD) of those distances. The running median
    follows straight motion exactly, so fast but smooth motion is kept; isolated multipath jumps are not.
    """
    enu = np.asarray(enu, dtype=np.float64)
    keep = np.isfinite(enu).all(axis=1)
    if max_accuracy_m is not None:
        acc = np.asarray(accuracy_m, dtype=np.float64)
        keep &= ~(np.isfinite(acc) & (acc > max_accuracy_m))
    n = len(enu)
    if n >= 2 * window + 1:
        h = enu[:, :2]
        pad = np.pad(h, ((window, window), (0, 0)), mode="edge")
        win = np.lib.stride_tricks.sliding_window_view(pad, 2 * window + 1, axis=0)  # (N, 2, 2w+1)
        med = np.median(win, axis=2)
        r = np.linalg.norm(h - med, axis=1)
        sigma = 1.4826 * np.median(r[np.isfinite(r)]) if np.isfinite(r).any() else 0.0
        keep &= ~(r > max(min_outlier_m, n_sigma * sigma))
    n_rej = int((~keep).sum())
    if n_rej:
        log.info("rejected %d of %d GPS fixes as outliers", n_rej, n)
    return keep


def accuracy_weights(accuracy_m: np.ndarray) -> np.ndarray:
    """Inverse-variance weights 1 / sigma^2; fixes without an accuracy get the median weight (all 1 when no fix
    reports one)."""
    acc = np.asarray(accuracy_m, dtype=np.float64)
    good = np.isfinite(acc) & (acc > 0)
    if not good.any():
        return np.ones(len(acc))
    w = np.full(len(acc), np.nan)
    w[good] = 1.0 / acc[good] ** 2
    w[~good] = np.median(w[good])
    return w
