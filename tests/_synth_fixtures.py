"""Helpers for the synthetic-forest tests: small renders and the paper's image statistics on them."""

from __future__ import annotations

import numpy as np

from harness.appearance.measures import (
    histogram,
    kl_divergence,
    laplacian_variance,
    luminance,
    normalise,
    rms_contrast,
)
from harness.synth import make_params, render_frames
from harness.synth.presets import SynthParams


def small_params(preset: str, **over) -> SynthParams:
    """A 320x240, 30-frame version of ``preset`` (the path shortened so the speed stays realistic)."""
    base = {"frames": 30, "fps": 15.0, "camera": {"width": 320, "height": 240}, "motion": {"length_m": 2.0}}
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            base[key] = {**base[key], **value}
        else:
            base[key] = value
    return make_params(preset, **base)


def frames(params: SynthParams) -> list[np.ndarray]:
    return list(render_frames(params, workers=1))


def median_stats(images: list[np.ndarray]) -> dict[str, float]:
    """Medians over the sequence: |luminance change|, |RMS-contrast change|, KL divergence, Laplacian variance."""
    lum = np.array([luminance(normalise(im)) for im in images])
    con = np.array([rms_contrast(normalise(im)) for im in images])
    hist = [histogram(im) for im in images]
    kl = [kl_divergence(hist[i], hist[i - 1]) for i in range(1, len(hist))]
    return {
        "lum_change": float(np.median(np.abs(np.diff(lum)))),
        "contrast_change": float(np.median(np.abs(np.diff(con)))),
        "kl": float(np.median(kl)),
        "laplacian_var": float(np.median([laplacian_variance(im) for im in images])),
    }
