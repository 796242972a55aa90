"""Reference positions given in map coordinates brought into a local metric frame (pure numpy + pymap3d).

- Geodetic WGS84 (latitude, longitude degrees, ellipsoidal height metres): east, north, up about the first
  position with pymap3d (:func:`harness.traj.gps.to_enu`).
- A projected CRS in metres (e.g. EPSG:2949, NAD83(CSRS) / MTM zone 7): easting, northing, height minus the first
  position. A transverse Mercator grid is conformal with a scale factor within 1e-4 of 1 inside its 3-degree zone,
  so over a route of a few kilometres the grid is a local metric frame to 0.01 %, far below what a monocular
  Sim(3) alignment (which absorbs a constant scale and rotation) could see; no reprojection (pyproj) is needed.
"""

from __future__ import annotations

import numpy as np

from harness.types.trajectory import Trajectory

#: every note a run's scores carry when its ground truth has positions only
POSITIONS_ONLY_NOTE = ("ground truth is position-only (3-DoF): ATE, tracked fraction and scale drift are scored on "
                       "positions; no rotation error is reported")


def projected_to_local(xyz: np.ndarray) -> np.ndarray:
    """(N,3) projected easting, northing, height (metres) -> metres about the first position."""
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    return xyz - xyz[0] if len(xyz) else xyz


def geodetic_to_local(lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray) -> np.ndarray:
    """(N,) WGS84 latitude, longitude (degrees), height (metres) -> (N,3) east, north, up metres about the first."""
    from harness.traj.gps import to_enu
    from harness.types.gps import GpsFixes

    lat = np.asarray(lat_deg, dtype=np.float64)
    fixes = GpsFixes(np.arange(len(lat), dtype=np.float64), lat, np.asarray(lon_deg, dtype=np.float64),
                     np.asarray(alt_m, dtype=np.float64), np.full(len(lat), np.nan))
    enu, _ = to_enu(fixes)
    return enu


def reference_notes(ground_truth: Trajectory | None) -> list[str]:
    """What a run's scores must say about its reference: a position-only ground truth has no rotation error."""
    return [POSITIONS_ONLY_NOTE] if ground_truth is not None and ground_truth.positions_only else []
