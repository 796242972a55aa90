"""Incremental computation of the statistics on a frame stream: one row per frame, SIFT once per frame."""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from harness.appearance.measures import FrameFeatures, frame_features, make_sift, pair_statistics
from harness.appearance.names import COLUMNS
from harness.appearance.settings import SIFT_FEATURES

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class FrameStats:
    """One row of appearance.csv: ``index`` in the source sequence, ``timestamp_s`` in seconds, the statistics of the
    frame and of the pair (previous kept frame, this frame); None where empty (first frame, undefined contrast, no
    homography)."""

    index: int
    timestamp_s: float
    luminance: float
    luminance_change: float | None
    contrast: float | None
    contrast_change: float | None
    kl_divergence: float | None
    laplacian_var: float
    sift_matches: int | None
    reprojected_mse: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        """Column name -> value, with the column names of appearance.csv."""
        d = asdict(self)
        d["timestamp"] = d.pop("timestamp_s")
        return {c: d[c] for c in COLUMNS}


class AppearanceTracker:
    """Feed frames in stream order with :meth:`update`; each call returns that frame's row.

    Per-frame features (histogram, Laplacian, SIFT) are computed once and kept for the next pair, so a stream of
    n frames costs n SIFT detections. Images must be 8-bit grey; BGR images are converted with COLOR_BGR2GRAY.
    """

    def __init__(self, n_features: int = SIFT_FEATURES) -> None:
        self._sift = make_sift(n_features)
        self._prev: FrameFeatures | None = None

    def update(self, index: int, timestamp_s: float, image: np.ndarray) -> FrameStats:
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        cur = frame_features(np.ascontiguousarray(image), self._sift)
        if cur.contrast is None:
            log.warning("frame %d (t=%.6f s) has mean intensity 0: RMS contrast is undefined, left empty",
                        index, timestamp_s)
        prev, self._prev = self._prev, cur
        if prev is None:
            return FrameStats(
                int(index), float(timestamp_s), cur.luminance, None, cur.contrast, None, None, cur.laplacian_var,
                None, None,
            )
        pair = pair_statistics(prev, cur)
        return FrameStats(
            index=int(index),
            timestamp_s=float(timestamp_s),
            luminance=cur.luminance,
            luminance_change=pair.luminance_change,
            contrast=cur.contrast,
            contrast_change=pair.contrast_change,
            kl_divergence=pair.kl_divergence,
            laplacian_var=cur.laplacian_var,
            sift_matches=pair.sift_matches,
            reprojected_mse=pair.reprojected_mse,
        )
