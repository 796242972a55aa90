"""Nearest-timestamp matching of two sorted time series (numpy only): what the association maths and the readers
that join two files by time share."""

from __future__ import annotations

import numpy as np


def matching_time_indices(
    stamps_short: np.ndarray, stamps_long: np.ndarray, max_diff: float = 0.01, offset_long: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Indices (short, long) of the nearest-timestamp matches within ``max_diff`` seconds (evo's
    ``matching_time_indices`` for sorted stamps). ``offset_long`` is added to ``stamps_long``."""
    s1 = np.asarray(stamps_short, dtype=np.float64)
    s2 = np.asarray(stamps_long, dtype=np.float64) + offset_long
    if len(s1) == 0 or len(s2) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    in_range = ~((s1 < s2[0] - max_diff) | (s1 > s2[-1] + max_diff))
    idx = np.searchsorted(s2, s1, side="right")
    idx = np.minimum(idx, len(s2) - 1)
    diff_ub = s2[idx] - s1
    prev = np.maximum(idx - 1, 0)
    diff_lb = np.where(idx > 0, s1 - s2[prev], np.inf)
    take_ub = (diff_ub <= max_diff) & (diff_ub < diff_lb)
    take_lb = ~take_ub & (diff_lb <= max_diff) & (diff_lb <= diff_ub)
    keep = in_range & (take_ub | take_lb)
    best = np.where(take_ub, idx, prev)
    return np.flatnonzero(keep).astype(np.int64), best[keep].astype(np.int64)
