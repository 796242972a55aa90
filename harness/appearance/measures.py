"""The paper's per-frame and per-pair appearance statistics (Garforth & Webb, Methods III-D), as pure functions.

Every function takes 8-bit grey images (HxW uint8) or the per-frame :class:`FrameFeatures` computed from one;
the exact conventions are listed in :data:`harness.appearance.settings.CONVENTIONS`. The expensive part (SIFT) is
computed once per frame in :func:`frame_features` and reused for both pairs the frame takes part in.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from harness.appearance.settings import (
    HISTOGRAM_BINS,
    LAPLACIAN_SIZE,
    LOWE_RATIO,
    MIN_HOMOGRAPHY_MATCHES,
    RANSAC_THRESHOLD_PX,
    SIFT_FEATURES,
)


def _check_grey(image: np.ndarray) -> np.ndarray:
    if image.dtype != np.uint8 or image.ndim != 2:
        raise ValueError(f"expected an 8-bit grey image (HxW uint8), got {image.dtype} with shape {image.shape}")
    return image


def normalise(image_u8: np.ndarray) -> np.ndarray:
    """Intensities in [0, 1] as float64."""
    return _check_grey(image_u8).astype(np.float64) / 255.0


def luminance(image_norm: np.ndarray) -> float:
    """Mean normalised intensity."""
    return float(image_norm.mean())


def rms_contrast(image_norm: np.ndarray) -> float | None:
    """Population standard deviation / mean of the normalised intensity; None (undefined) when the mean is 0."""
    mean = float(image_norm.mean())
    if mean == 0.0:
        return None
    return float(image_norm.std()) / mean


def histogram(image_u8: np.ndarray) -> np.ndarray:
    """256-bin intensity histogram (counts, int64)."""
    return np.bincount(_check_grey(image_u8).ravel(), minlength=HISTOGRAM_BINS).astype(np.int64)


def kl_divergence(hist_t: np.ndarray, hist_prev: np.ndarray) -> float:
    """D(I_t || I_t-1) in nats over add-one smoothed histograms: p = (h + 1) / (N + 256) (paper eq. in III-D.2)."""
    p = (hist_t + 1.0) / (hist_t.sum() + HISTOGRAM_BINS)
    q = (hist_prev + 1.0) / (hist_prev.sum() + HISTOGRAM_BINS)
    return float(np.sum(p * np.log(p / q)))


def laplacian_variance(image_u8: np.ndarray) -> float:
    """Population variance of the Laplacian (ksize 1) of the image resized to 320x240 with INTER_AREA."""
    img = _check_grey(image_u8)
    if (img.shape[1], img.shape[0]) != LAPLACIAN_SIZE:
        img = cv2.resize(img, LAPLACIAN_SIZE, interpolation=cv2.INTER_AREA)
    return float(cv2.Laplacian(img, cv2.CV_64F).var())


def make_sift(n_features: int = SIFT_FEATURES) -> cv2.SIFT:
    return cv2.SIFT.create(nfeatures=n_features)


@dataclass(frozen=True)
class FrameFeatures:
    """Everything the statistics need from one frame, computed once.

    ``points_xy`` (K, 2) float32 keypoint positions in pixels, ``descriptors`` (K, 128) float32 SIFT descriptors or
    None when no keypoint was found, ``image_norm`` the normalised image (kept for the reprojection of the next pair).
    """

    luminance: float
    contrast: float | None
    hist: np.ndarray
    laplacian_var: float
    points_xy: np.ndarray
    descriptors: np.ndarray | None
    image_norm: np.ndarray


def sift_features(image_u8: np.ndarray, sift: cv2.SIFT | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """SIFT keypoint positions (K, 2) and descriptors (K, 128) on the 8-bit grey image at its own resolution."""
    keypoints, descriptors = (sift or make_sift()).detectAndCompute(_check_grey(image_u8), None)
    points = np.array([kp.pt for kp in keypoints], dtype=np.float32).reshape(-1, 2)
    if descriptors is None or len(keypoints) == 0:
        return points, None
    return points, descriptors


def frame_features(image_u8: np.ndarray, sift: cv2.SIFT | None = None) -> FrameFeatures:
    """All per-frame quantities of one 8-bit grey frame."""
    norm = normalise(image_u8)
    contrast = rms_contrast(norm)
    points, descriptors = sift_features(image_u8, sift)
    return FrameFeatures(
        luminance=luminance(norm),
        contrast=contrast,
        hist=histogram(image_u8),
        laplacian_var=laplacian_variance(image_u8),
        points_xy=points,
        descriptors=descriptors,
        image_norm=norm,
    )


def good_matches(desc_prev: np.ndarray | None, desc_t: np.ndarray | None) -> np.ndarray:
    """Lowe-ratio (0.75) brute-force L2 k=2 matches from frame t-1 (query) to frame t (train).

    Returns an (M, 2) int array of (index in t-1, index in t); a query with fewer than 2 neighbours is not good.
    """
    if desc_prev is None or desc_t is None:
        return np.empty((0, 2), dtype=np.int64)
    matcher = cv2.BFMatcher(cv2.NORM_L2)
    pairs = [
        (m[0].queryIdx, m[0].trainIdx)
        for m in matcher.knnMatch(desc_prev, desc_t, k=2)
        if len(m) == 2 and m[0].distance < LOWE_RATIO * m[1].distance
    ]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def homography(points_prev: np.ndarray, points_t: np.ndarray) -> np.ndarray | None:
    """RANSAC (3 px) homography mapping frame t-1 pixels to frame t; None with fewer than 4 matches or no fit."""
    if len(points_prev) < MIN_HOMOGRAPHY_MATCHES:
        return None
    H, _ = cv2.findHomography(points_prev, points_t, cv2.RANSAC, RANSAC_THRESHOLD_PX)
    if H is None or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-12:
        return None
    return H


def covered_mask(H: np.ndarray, prev_shape: tuple[int, int], shape: tuple[int, int]) -> np.ndarray:
    """Pixels of frame t (``shape`` = (h, w)) whose centre maps under H^-1 into [0, w-1] x [0, h-1] of frame t-1."""
    h, w = shape
    hp, wp = prev_shape
    Hinv = np.linalg.inv(H)
    xs = np.arange(w, dtype=np.float64)
    ys = np.arange(h, dtype=np.float64)[:, None]
    z = Hinv[2, 0] * xs + Hinv[2, 1] * ys + Hinv[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (Hinv[0, 0] * xs + Hinv[0, 1] * ys + Hinv[0, 2]) / z
        v = (Hinv[1, 0] * xs + Hinv[1, 1] * ys + Hinv[1, 2]) / z
    return (z > 0) & (u >= 0) & (u <= wp - 1) & (v >= 0) & (v <= hp - 1)


def reprojected_mse(image_norm_prev: np.ndarray, image_norm_t: np.ndarray, H: np.ndarray) -> float | None:
    """MSE of normalised intensities between frame t and frame t-1 warped into it by H, over the covered pixels."""
    h, w = image_norm_t.shape
    mask = covered_mask(H, image_norm_prev.shape, (h, w))
    if not mask.any():
        return None
    warped = cv2.warpPerspective(
        image_norm_prev, H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    diff = warped[mask] - image_norm_t[mask]
    return float(np.mean(diff * diff))


@dataclass(frozen=True)
class PairStats:
    """Statistics of the pair (t-1, t); None where undefined."""

    luminance_change: float
    contrast_change: float | None
    kl_divergence: float
    sift_matches: int
    reprojected_mse: float | None


def pair_statistics(prev: FrameFeatures, cur: FrameFeatures) -> PairStats:
    """All change statistics between consecutive kept frames, from their precomputed features."""
    matches = good_matches(prev.descriptors, cur.descriptors)
    mse = None
    if len(matches) >= MIN_HOMOGRAPHY_MATCHES:
        H = homography(prev.points_xy[matches[:, 0]], cur.points_xy[matches[:, 1]])
        if H is not None:
            mse = reprojected_mse(prev.image_norm, cur.image_norm, H)
    contrast_change = None
    if prev.contrast is not None and cur.contrast is not None:
        contrast_change = abs(cur.contrast - prev.contrast)
    return PairStats(
        luminance_change=abs(cur.luminance - prev.luminance),
        contrast_change=contrast_change,
        kl_divergence=kl_divergence(cur.hist, prev.hist),
        sift_matches=len(matches),
        reprojected_mse=mse,
    )
