"""The light field under the canopy: sun patches through canopy gaps, clouds and exposure swings.

The canopy is a layer at ``canopy_height_m`` whose gaps are the union of two drifting noise layers: where both
layers are open, sunlight reaches the ground. A surface point p is sunlit when the point where its ray to the sun
crosses the canopy lies in a gap, so patches fall consistently on the ground, trunks and foliage, and the gaps seen
when looking up are the same ones.

``lighting`` (0..1) sets how this changes with time: the two canopy layers drift against each other at
0.35 * lighting m/s and sway +-0.3 * lighting m (patches appear, move and vanish), clouds dim the sun by up to
60 * lighting % over seconds, and the camera's auto-exposure swings by up to exp(+-0.5 * lighting) over ~1 s. At
lighting = 0 the patches are fixed to the world and the exposure is constant, except for the shimmer ``wind``
adds: canopy leaves shaking move one canopy layer by 0.25 * wind m at 1.5-2.6 Hz.
``ambient`` (0..1) is the shadow fill: the shade receives 0.06 + 0.9 * ambient of the sunlit irradiance.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from harness.synth.presets import SynthParams
from harness.synth.textures import fractal_noise, remap_points

CANOPY_TILE_M = 24.0
CANOPY_PX = 512


def _smooth_series(rng: np.random.Generator, duration_s: float, knot_s: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(np.ceil(duration_s / knot_s)) + 4
    return np.arange(n) * knot_s - knot_s, rng.normal(0, 1, n)


def _interp_cubic(t: float, knots_t: np.ndarray, values: np.ndarray) -> float:
    """Catmull-Rom interpolation of a 1-D series (smooth in time)."""
    dt = knots_t[1] - knots_t[0]
    x = (t - knots_t[0]) / dt
    i = int(np.clip(np.floor(x), 1, len(values) - 3))
    f = x - i
    p0, p1, p2, p3 = values[i - 1 : i + 3]
    return float(0.5 * ((2 * p1) + (-p0 + p2) * f + (2 * p0 - 5 * p1 + 4 * p2 - p3) * f**2
                        + (-p0 + 3 * p1 - 3 * p2 + p3) * f**3))


@dataclass
class LightField:
    lighting: float
    wind: float
    ambient_fill: float
    canopy_height_m: float
    sun_dir: np.ndarray  # unit vector towards the sun (ENU)
    layer_a: np.ndarray  # (P,P) float32 zero-mean canopy noise
    layer_b: np.ndarray
    threshold: float
    softness: float
    drift_a: np.ndarray  # unit 2-vectors
    drift_b: np.ndarray
    phases: np.ndarray
    cloud: tuple[np.ndarray, np.ndarray]
    expo: tuple[np.ndarray, np.ndarray]

    def offsets(self, t: float, shimmer_t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Canopy layer displacements (m): drift and sway at time ``t``, the wind's shimmer at ``shimmer_t``
        (default ``t``; another time freezes one of them, to measure the other's share of the change)."""
        L = self.lighting
        ph = self.phases
        sway = 0.3 * L * np.array([np.sin(2 * np.pi * 0.45 * t + ph[0]), np.sin(2 * np.pi * 0.37 * t + ph[1])])
        sway_b = 0.3 * L * np.array([np.sin(2 * np.pi * 0.52 * t + ph[2]), np.sin(2 * np.pi * 0.41 * t + ph[3])])
        # wind shakes the canopy leaves: fast small shimmer of the sun flecks (0.25 * wind m at 1.5-2.6 Hz)
        W = self.wind
        w = 2 * np.pi * (t if shimmer_t is None else shimmer_t)
        shimmer = 0.25 * W * np.array([np.sin(1.9 * w + ph[1]) + 0.5 * np.sin(2.6 * w + ph[2]),
                                       np.sin(1.5 * w + ph[3]) + 0.5 * np.sin(2.3 * w + ph[0])])
        return self.drift_a * 0.35 * L * t + sway, self.drift_b * 0.35 * L * t + sway_b + shimmer

    def gap(self, qx: np.ndarray, qy: np.ndarray, t: float, shimmer_t: float | None = None) -> np.ndarray:
        """Canopy openness in [0,1] at canopy-plane points (qx, qy) (metres), time ``t`` (``shimmer_t`` as in
        :meth:`offsets`)."""
        (ax, ay), (bx, by) = self.offsets(t, shimmer_t)
        k = np.float32(CANOPY_PX / CANOPY_TILE_M)
        shape = qx.shape
        a = remap_points(self.layer_a, (qx + np.float32(ax)) * k, (qy + np.float32(ay)) * k, cv2.BORDER_WRAP)
        b = remap_points(self.layer_b, (qx + np.float32(bx)) * k, (qy + np.float32(by)) * k, cv2.BORDER_WRAP)
        o = (a + b) * np.float32(0.5)
        x = np.clip((o - np.float32(self.threshold - self.softness)) / np.float32(2 * self.softness), 0, 1)
        return (x * x * (3 - 2 * x)).reshape(shape)

    def sun_visibility(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray, t: float,
                       shimmer_t: float | None = None) -> np.ndarray:
        """Fraction of the sun's disc visible from points (px, py, pz) through the canopy, in [0,1]."""
        h = np.float32(self.canopy_height_m) - pz
        sx, sy = np.float32(self.sun_dir[0] / self.sun_dir[2]), np.float32(self.sun_dir[1] / self.sun_dir[2])
        return self.gap(px + h * sx, py + h * sy, t, shimmer_t)

    def sun_strength(self, t: float) -> float:
        """Direct sun relative to a clear sky (clouds), in (0, 1]."""
        c = _interp_cubic(t, *self.cloud)
        cover = 1.0 / (1.0 + np.exp(-2.5 * c))  # mostly clear or mostly covered, with transitions
        return float(1.0 - 0.6 * self.lighting * cover)

    def exposure(self, t: float) -> float:
        """Auto-exposure gain swing (multiplicative, 1 = nominal)."""
        return float(np.exp(0.5 * self.lighting * np.tanh(_interp_cubic(t, *self.expo))))


def build_light(params: SynthParams, rng: np.random.Generator) -> LightField:
    sc = params.scene
    size = (CANOPY_PX, CANOPY_PX)
    a = fractal_noise(rng, size, 12, 3)
    b = fractal_noise(rng, size, 17, 3)
    combined = 0.5 * (a + b)
    threshold = float(np.quantile(combined, 1.0 - sc.canopy_openness))
    el, az = np.radians(sc.sun_elevation_deg), np.radians(sc.sun_azimuth_deg)
    sun = np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])
    ang = rng.uniform(0, 2 * np.pi)
    ang_b = ang + np.pi + rng.uniform(-0.6, 0.6)
    dur = params.duration_s + 2.0
    return LightField(
        lighting=params.lighting,
        wind=params.wind,
        ambient_fill=0.06 + 0.9 * params.ambient,
        canopy_height_m=sc.canopy_height_m,
        sun_dir=sun,
        layer_a=a,
        layer_b=b,
        threshold=threshold,
        softness=0.12,
        drift_a=np.array([np.cos(ang), np.sin(ang)]),
        drift_b=np.array([np.cos(ang_b), np.sin(ang_b)]),
        phases=rng.uniform(0, 2 * np.pi, 4),
        cloud=_smooth_series(rng, dur, 2.5),
        expo=_smooth_series(rng, dur, 0.8),
    )
