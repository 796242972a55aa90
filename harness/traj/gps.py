"""GPS fixes (geodetic) as the datasets provide them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
