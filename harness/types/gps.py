"""GPS fixes (geodetic) as the datasets provide them (numpy only; their conversion to a local frame is
:mod:`harness.traj.gps`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.errors import TrajectoryError


@dataclass(frozen=True)
class GpsFixes:
    """Fixes at ``timestamps_s`` (N,): WGS84 ``latitude_deg``, ``longitude_deg``, ``altitude_m`` (ellipsoidal),
    and ``horizontal_accuracy_m`` (1-sigma; NaN where the receiver did not say)."""

    timestamps_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    horizontal_accuracy_m: np.ndarray

    def __len__(self) -> int:
        return len(self.timestamps_s)

    def subset(self, mask_or_index: np.ndarray) -> GpsFixes:
        return GpsFixes(*(np.asarray(a)[mask_or_index] for a in (
            self.timestamps_s, self.latitude_deg, self.longitude_deg, self.altitude_m, self.horizontal_accuracy_m)))

    def validate(self, source: str = "GPS", lines: np.ndarray | None = None) -> GpsFixes:
        """Raise TrajectoryError (naming ``source``, the field and the fix: index, and file line when ``lines``
        gives each fix's line number) on no fixes, non-finite times or lat/lon, out-of-range coordinates, a negative
        accuracy, or duplicate / decreasing timestamps."""
        if not len(self):
            raise TrajectoryError("contains no GPS fixes", file=source)

        def where(i: int) -> str:
            return f"fix {i}" + (f" (line {int(lines[i])})" if lines is not None else "")

        t = np.asarray(self.timestamps_s, dtype=np.float64)
        for name, arr in (("timestamp", t), ("latitude", self.latitude_deg), ("longitude", self.longitude_deg)):
            bad = ~np.isfinite(np.asarray(arr, dtype=np.float64))
            if bad.any():
                raise TrajectoryError(f"{where(int(np.flatnonzero(bad)[0]))} has a non-finite {name}", file=source,
                                      field=name, hint="remove fixes without a position (no fix / status < 0)")
        for name, arr, limit in (("latitude", self.latitude_deg, 90), ("longitude", self.longitude_deg, 180)):
            bad = np.abs(np.asarray(arr, dtype=np.float64)) > limit
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise TrajectoryError(
                    f"{where(i)} has {name} {float(arr[i]):g} ({int(bad.sum())} of {len(t)} fixes out of range)",
                    file=source, field=name, expected=f"WGS84 degrees, |{name}| <= {limit}")
        acc = np.asarray(self.horizontal_accuracy_m, dtype=np.float64)
        bad = (acc < 0) | np.isinf(acc)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise TrajectoryError(
                f"{where(i)} has horizontal accuracy {acc[i]:g} m ({int(bad.sum())} of {len(t)} fixes negative or "
                "infinite)", file=source, field="horizontal_accuracy_m",
                expected="a finite 1-sigma accuracy >= 0 m, or empty when unknown")
        d = np.diff(t)
        if np.any(d <= 0):
            i = int(np.flatnonzero(d <= 0)[0])
            raise TrajectoryError(
                f"{'duplicate' if d[i] == 0 else 'decreasing'} timestamps at {where(i)} and {where(i + 1)}",
                file=source, field="timestamp", expected="strictly increasing timestamps",
                hint="sort the fixes by time")
        return self
