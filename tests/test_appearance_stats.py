"""Each statistic against values worked out by hand on constructed images."""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np
import pytest
from _appearance_fixtures import texture, translated_frames

from harness.appearance import AppearanceTracker
from harness.appearance.measures import (
    covered_mask,
    frame_features,
    good_matches,
    histogram,
    homography,
    kl_divergence,
    laplacian_variance,
    luminance,
    normalise,
    pair_statistics,
    reprojected_mse,
    rms_contrast,
)


def const(value: int, w: int = 64, h: int = 48) -> np.ndarray:
    return np.full((h, w), value, dtype=np.uint8)


def test_luminance_and_contrast_of_constant_and_binary_images() -> None:
    assert luminance(normalise(const(51))) == pytest.approx(0.2, abs=1e-15)
    assert rms_contrast(normalise(const(51))) == pytest.approx(0.0, abs=1e-15)
    half = np.zeros((4, 8), np.uint8)
    half[:, 4:] = 255  # mean 0.5, population std 0.5
    assert luminance(normalise(half)) == 0.5
    assert rms_contrast(normalise(half)) == pytest.approx(1.0, abs=1e-15)
    quarter = np.zeros((4, 4), np.uint8)
    quarter[0] = 255  # mean 1/4, std sqrt(1/4 * 3/4)
    assert rms_contrast(normalise(quarter)) == pytest.approx(math.sqrt(3.0), abs=1e-12)


def test_contrast_of_black_frame_is_undefined() -> None:
    assert rms_contrast(normalise(const(0))) is None


def test_kl_divergence_by_hand() -> None:
    cur = np.array([[0, 0], [0, 255]], np.uint8)  # h0 = 3, h255 = 1
    prev = np.array([[0, 0], [255, 255]], np.uint8)  # h0 = 2, h255 = 2
    # p = (h + 1) / (4 + 256): p0 = 4/260, p255 = 2/260, q0 = q255 = 3/260, every other bin 1/260 in both
    expected = 4 / 260 * math.log(4 / 3) + 2 / 260 * math.log(2 / 3)
    assert kl_divergence(histogram(cur), histogram(prev)) == pytest.approx(expected, rel=1e-13)
    assert kl_divergence(histogram(cur), histogram(cur)) == 0.0


def test_kl_divergence_of_two_constant_images() -> None:
    n = 64 * 48
    value = kl_divergence(histogram(const(10)), histogram(const(200)))
    # p_a = (N+1)/(N+256), q_a = 1/(N+256), and the reverse at bin b: KL = N/(N+256) ln(N+1)
    assert value == pytest.approx(n / (n + 256) * math.log(n + 1), rel=1e-12)
    assert histogram(const(10)).sum() == n


def test_laplacian_variance_of_a_step_edge() -> None:
    img = np.zeros((240, 320), np.uint8)
    img[:, 160:] = 255
    # ksize 1 kernel [[0,1,0],[1,-4,1],[0,1,0]]: +255 at x=159, -255 at x=160 on each of 240 rows, 0 elsewhere
    expected = 2 * 240 * 255.0**2 / (320 * 240)
    assert laplacian_variance(img) == pytest.approx(expected, rel=1e-12)
    big = cv2.resize(img, (640, 480), interpolation=cv2.INTER_NEAREST)  # INTER_AREA halves it back exactly
    assert laplacian_variance(big) == pytest.approx(expected, rel=1e-12)
    assert laplacian_variance(const(90, 752, 480)) == 0.0


def test_brightness_step_between_constant_frames() -> None:
    tracker = AppearanceTracker()
    first = tracker.update(0, 0.0, const(100))
    second = tracker.update(1, 0.1, const(151))
    assert first.luminance_change is None and first.kl_divergence is None and first.sift_matches is None
    assert second.luminance_change == pytest.approx(51 / 255, abs=1e-15)
    assert second.contrast_change == pytest.approx(0.0, abs=1e-15)
    assert second.sift_matches == 0  # no texture: no keypoint
    assert second.reprojected_mse is None
    assert second.laplacian_var == 0.0


def test_known_translation_gives_matches_translation_homography_and_zero_mse() -> None:
    prev, cur = translated_frames(2, 320, 240, step=(6, 3))
    a, b = frame_features(prev), frame_features(cur)
    matches = good_matches(a.descriptors, b.descriptors)
    assert len(matches) >= 60
    H = homography(a.points_xy[matches[:, 0]], b.points_xy[matches[:, 1]])
    assert H is not None
    # a point at p in t-1 is at p - (6, 3) in t
    corners = np.array([[[0, 0]], [[319, 0]], [[0, 239]], [[319, 239]], [[160, 120]]], np.float64)
    moved = cv2.perspectiveTransform(corners, H)
    np.testing.assert_allclose(moved - corners, np.broadcast_to([[[-6, -3]]], corners.shape), atol=0.3)
    pair = pair_statistics(a, b)
    assert pair.sift_matches == len(matches)
    assert pair.reprojected_mse is not None and pair.reprojected_mse < 2e-5


def test_reprojected_mse_of_an_exact_translation_with_brightness_offset() -> None:
    prev = texture(200, 150, seed=3)
    cur = np.zeros_like(prev)
    cur[:, :-5] = prev[:, 5:]  # t = t-1 moved 5 px left ...
    cur = cur + 20  # ... and 20 grey levels brighter (texture <= 220: no overflow)
    H = np.array([[1.0, 0, -5], [0, 1, 0], [0, 0, 1]])
    mask = covered_mask(H, prev.shape, cur.shape)
    assert mask[:, :195].all() and not mask[:, 195:].any()  # x_prev = x + 5 <= 199
    assert reprojected_mse(normalise(prev), normalise(cur), H) == pytest.approx((20 / 255) ** 2, rel=1e-12)


def test_homography_needs_four_matches() -> None:
    pts = np.array([[0, 0], [10, 0], [0, 10]], np.float32)
    assert homography(pts, pts + 1) is None


def test_black_frame_warns_and_leaves_contrast_empty(caplog: pytest.LogCaptureFixture) -> None:
    tracker = AppearanceTracker()
    tracker.update(0, 0.0, const(80))
    with caplog.at_level(logging.WARNING, logger="harness.appearance"):
        black = tracker.update(1, 0.1, const(0))
    after = tracker.update(2, 0.2, const(80))
    assert black.luminance == 0.0 and black.contrast is None and black.contrast_change is None
    assert black.luminance_change == pytest.approx(80 / 255)
    assert after.contrast == pytest.approx(0.0, abs=1e-15) and after.contrast_change is None
    assert any("contrast is undefined" in r.getMessage() for r in caplog.records)


def test_tracker_equals_pairwise_recomputation() -> None:
    frames = translated_frames(4, 160, 120, step=(3, -2), seed=5)
    tracker = AppearanceTracker()
    rows = [tracker.update(i, i * 0.1, f) for i, f in enumerate(frames)]
    for i in range(1, len(frames)):
        pair = pair_statistics(frame_features(frames[i - 1]), frame_features(frames[i]))
        assert rows[i].sift_matches == pair.sift_matches
        assert rows[i].reprojected_mse == pair.reprojected_mse
        assert rows[i].kl_divergence == pair.kl_divergence


def test_tracker_converts_bgr_and_rejects_other_types() -> None:
    grey = texture(64, 48)
    bgr = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    assert AppearanceTracker().update(0, 0.0, bgr).luminance == AppearanceTracker().update(0, 0.0, grey).luminance
    with pytest.raises(ValueError, match="8-bit grey"):
        normalise(grey.astype(np.float32))
