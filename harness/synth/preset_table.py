"""The named presets of the synthetic generator as plain data (partial dicts of :class:`harness.synth.presets.
SynthParams` fields), in a module of their own that imports nothing, so that the CLI lists them without loading
pydantic or the generator."""

from __future__ import annotations

from typing import Any

# Presets: partial dicts merged over the defaults. Each says what it is for.
PRESETS: dict[str, dict[str, Any]] = {
    # The hard case: dappled light that changes, wind in the undergrowth, a noisy sensor, winding drone motion at
    # 0.75 m/s (15 m in the catalog's 20 s: 5 cm a frame at 15 Hz, as a walking camera at 30 Hz), sRGB-encoded
    # like the video it is compared with; full texture contrast, a structured floor, no blur and a sensor less
    # noisy than it was keep its variance of the Laplacian within 2x of real footage under trees and its histogram
    # change above the calm forest's (experiments/results/synthetic_realism.json, tests/test_synth_stats.py).
    "forest": {
        "lighting": 0.7, "wind": 0.7, "blur": 0.0, "noise": 0.45, "ambient": 0.15,
        "scene": {"texture_contrast": 2.0, "floor_detail": 1.0},
        "camera": {"response": "srgb"},
        "motion": {"profile": "drone", "length_m": 15.0},
    },
    # The game-engine look the paper warns about: ambient-lit, still air, blurred, noise-free (same flight and
    # camera as forest).
    "forest_calm": {
        "lighting": 0.0, "wind": 0.0, "blur": 0.4, "noise": 0.0, "ambient": 0.85,
        "camera": {"response": "srgb"},
        "motion": {"profile": "drone", "length_m": 15.0},
    },
    # Forest light (dappled, moderate change and wind) on slow ground-robot motion along a trail.
    "trail": {
        "lighting": 0.25, "wind": 0.3, "blur": 0.1, "noise": 0.3, "ambient": 0.3,
        "motion": {"profile": "trail", "length_m": 15.0},
    },
    # Positive control for direct and semi-direct systems (SVO-style downward camera): a slow nadir survey flight
    # at 3-6 m under a tall canopy over a richly structured floor, calm light and air, a clean sensor.
    "survey": {
        "lighting": 0.1, "wind": 0.15, "blur": 0.1, "noise": 0.2, "ambient": 0.7,
        "scene": {"canopy_height_m": 18.0, "trees_per_100m2": 6.0, "trail_clearance_m": 2.5,
                  "undergrowth_per_100m2": 30.0, "ground_tile_m": 16.0, "floor_detail": 1.0, "ground_relief_m": 0.2,
                  "texture_contrast": 1.0},
        "camera": {"exposure": 0.75},
        "motion": {"profile": "survey", "length_m": 15.0},
    },
    # Second positive control for LSD-SLAM, with the motion of its own example sequences: a hand-held camera moved
    # sideways (looking at right angles to the walk) past trunks and undergrowth a few metres away, calm light and
    # air, a clean sensor; 8 m at 0.4 m/s.
    "sideways": {
        "lighting": 0.1, "wind": 0.1, "blur": 0.1, "noise": 0.2, "ambient": 0.6,
        "scene": {"trees_per_100m2": 16.0, "undergrowth_per_100m2": 35.0, "trail_clearance_m": 1.5},
        "motion": {"profile": "sideways", "length_m": 8.0},
    },
    # A long walk (camera at 1.4 m, chest height) 300 m out along a trail and back along it (loop closure, scale
    # drift), trail light, and GNSS the way a canopy degrades it: 5 m correlated error (40 s), multipath jumps of
    # 15-50 m about once a minute, outages averaging 12 s.
    "trail_long": {
        "lighting": 0.25, "wind": 0.3, "blur": 0.1, "noise": 0.3, "ambient": 0.3,
        "motion": {"profile": "trail", "length_m": 300.0, "return_leg": True, "camera_height_m": 1.4},
        "gps": {"rate_hz": 1.0, "sigma_horizontal_m": 5.0, "sigma_vertical_m": 8.0, "correlation_s": 40.0,
                "dropout_fraction": 0.15, "dropout_mean_s": 12.0, "multipath_per_min": 1.0,
                "multipath_jump_m": (15.0, 50.0), "multipath_fixes": (1, 4)},
    },
    # The structured reference the study compares the forests with (the paper's SFU Road and KITTI): a street of
    # brick and plaster facades, kerbs and paving on the forest trail's motion, camera and speed (15 m, 5 cm a frame
    # at 15 Hz), trail light without canopy or wind.
    "street": {
        "lighting": 0.25, "wind": 0.0, "blur": 0.1, "noise": 0.3, "ambient": 0.3,
        "scene": {"kind": "street", "visibility_m": 60.0, "canopy_height_m": 40.0, "canopy_openness": 0.95,
                  "texture_contrast": 1.0},
        "camera": {"exposure": 0.75},
        "motion": {"profile": "trail", "length_m": 15.0},
    },
}

PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)
