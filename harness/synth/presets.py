"""Parameters of the synthetic forest generator (pydantic, ``extra="forbid"``) and the named presets.

Every control is a number in 0..1 whose physical meaning is documented on its field (and in docs/synthetic.md).
:func:`make_params` resolves a preset plus explicit overrides into one validated :class:`SynthParams`; that object
is the complete description of a dataset: the same params (including ``seed``) give the same bytes.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, model_serializer, model_validator

from harness.errors import ConfigError, validated


class SceneParams(BaseModel):
    """The procedural world: a flat forest floor (z = 0) with trunks, undergrowth, a canopy and its gaps; or (kind
    ``street``) a paved road between building facades under an open sky (:mod:`harness.synth.street`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["forest", "street"] = Field(
        "forest", description="What the world is: 'forest' (trunks, undergrowth, canopy), or 'street' (a paved road "
        "between kerbs and rows of brick and plaster facades with windows and doors, open sky; the trunk, "
        "undergrowth and canopy fields are then unused)."
    )
    trees_per_100m2: float = Field(10.0, gt=0, le=60, description="Trunk density, trees per 100 m^2.")
    trunk_radius_m: tuple[float, float] = Field((0.08, 0.35), description="Trunk radius range (log-uniform), m.")
    undergrowth_per_100m2: float = Field(25.0, ge=0, le=80, description="Shrub/fern billboards per 100 m^2.")
    foliage_per_tree: float = Field(1.0, ge=0, le=4, description="Mean low branch sprays (billboards) per trunk.")
    trail_clearance_m: float = Field(1.3, gt=0.3, le=6, description="No trunk or shrub closer than this to the path.")
    canopy_height_m: float = Field(9.0, gt=2, le=40, description="Height of the canopy layer (trunk tops), m.")
    canopy_openness: float = Field(
        0.45, ge=0.05, le=0.95, description="Fraction of the canopy that is gap (sky / sun through), 0..1."
    )
    sky: bool = Field(True, description="Canopy gaps show a bright sky band; False: closed canopy seen from below.")
    sun_elevation_deg: float = Field(55.0, gt=5, le=90, description="Sun elevation above the horizon, degrees.")
    sun_azimuth_deg: float = Field(30.0, ge=0, lt=360, description="Sun azimuth, degrees east of north.")
    visibility_m: float = Field(30.0, gt=5, le=120, description="Distance at which haze hides everything, m.")
    texture_contrast: float = Field(1.6, gt=0.1, le=2.0, description="Gain on the contrast of every surface texture.")
    ground_tile_m: float = Field(
        8.0, ge=4, le=32, description="Side of the repeating forest-floor texture tile (2048 texels), m."
    )
    ground_relief_m: float = Field(
        0.0, ge=0, le=0.5, description="Standard deviation of the floor's undulation (hummocks and hollows, 1-4 m "
        "across), m; 0 = the flat plane z = 0."
    )
    floor_detail: float = Field(
        0.0, ge=0, le=1,
        description="Extra floor structure drawn into the ground texture (fallen branches, roots, moss carpets, "
        "low plants seen from above), 0..1; 0 = leaf litter, twigs and blobs only.",
    )

    @model_serializer(mode="wrap")
    def _forest_without_kind(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """A forest is written without ``kind``, as it was before streets existed: its manifests and the hashes of
        its scenes stay the same."""
        data = handler(self)
        if self.kind == "forest":
            data.pop("kind", None)
        return data


class CameraParams(BaseModel):
    """Pinhole camera, optionally with radial-tangential (OpenCV plumb-bob) distortion."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width: int = Field(640, ge=32, le=4096, description="Image width, pixels.")
    height: int = Field(480, ge=32, le=4096, description="Image height, pixels.")
    hfov_deg: float = Field(70.0, gt=20, lt=150, description="Horizontal field of view of the pinhole, degrees.")
    exposure: float = Field(
        1.0, gt=0.1, le=4.0, description="Multiplier on the nominal exposure (about 115 DN for a typical shaded "
        "forward view); below 1 for scenes brighter than that, e.g. a sunlit floor filling a downward view."
    )
    response: Literal["linear", "srgb"] = Field(
        "linear", description="Tone curve from the sensor's linear signal to the 8-bit image: 'linear', or 'srgb' "
        "(the sRGB transfer curve video cameras encode with; the nominal exposure then still puts a typical shaded "
        "view at about 115 DN, and the sensor noise is added to the linear signal before the curve)."
    )
    distortion: bool = Field(False, description="Apply radtan distortion (coefficients below) to the images.")
    radtan: tuple[float, float, float, float] = Field(
        (-0.22, 0.05, 0.0008, -0.0005), description="k1 k2 p1 p2 used when distortion is on."
    )


class MotionParams(BaseModel):
    """Camera trajectory. ``trail``: ground robot; ``drone``: winding flight with yaw, roll and revisits;
    ``survey``: slow nadir (straight-down) flight over the forest floor at 2-10 m; ``sideways``: hand-held, looking
    to the side of the direction of travel."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    profile: Literal["trail", "drone", "survey", "sideways"] = Field("trail", description="Motion profile.")
    length_m: float = Field(20.0, gt=0.5, le=2000, description="Path length of the outbound leg, metres.")
    return_leg: bool = Field(False, description="Turn round and come back along the same path (loop closure).")
    camera_height_m: float | None = Field(
        None, gt=0.1, le=30,
        description="Mean camera height above the ground, m; default 0.75 (trail), 2.2 (drone), 4.5 (survey; the "
        "survey height is kept within 2-10 m), 1.5 (sideways).",
    )


class GpsParams(BaseModel):
    """Simulated consumer GNSS under canopy: correlated ENU error, white noise, dropouts."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = True
    rate_hz: float = Field(2.0, ge=1.0, le=5.0, description="Fix rate, Hz (1-5).")
    sigma_horizontal_m: float = Field(3.0, ge=0, le=30, description="1-sigma horizontal error under canopy, m.")
    sigma_vertical_m: float = Field(5.0, ge=0, le=50, description="1-sigma vertical error, m.")
    correlation_s: float = Field(15.0, gt=0, le=600, description="Correlation time of the error (Gauss-Markov), s.")
    dropout_fraction: float = Field(0.12, ge=0, lt=0.9, description="Mean fraction of time without fixes.")
    dropout_mean_s: float = Field(4.0, gt=0, le=120, description="Mean length of one outage, s.")
    multipath_per_min: float = Field(
        0.0, ge=0, le=30, description="Multipath events per minute (Poisson); each shifts a few consecutive fixes "
        "by tens of metres. 0 = none."
    )
    multipath_jump_m: tuple[float, float] = Field(
        (15.0, 50.0), description="Range of the horizontal jump of one multipath event (uniform magnitude), m."
    )
    multipath_fixes: tuple[int, int] = Field(
        (1, 4), description="Range of the number of consecutive fixes one multipath event shifts (inclusive)."
    )
    origin_lat_deg: float = Field(49.2781, ge=-90, le=90, description="Latitude of the world origin, degrees.")
    origin_lon_deg: float = Field(-122.9199, ge=-180, le=180, description="Longitude of the world origin, degrees.")
    origin_alt_m: float = Field(300.0, description="Ellipsoidal altitude of the world origin (ground), m.")


class SynthParams(BaseModel):
    """Everything that defines one synthetic sequence."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    preset: str = Field("custom", description="Name of the preset these values started from.")
    frames: int = Field(300, ge=2, le=100_000, description="Number of images.")
    fps: float = Field(15.0, gt=0, le=240, description="Frame rate, Hz.")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="Seed of the world and of every per-frame random draw.")
    lighting: float = Field(
        0.5, ge=0, le=1,
        description="Sun-patch change: amplitude and speed of canopy-gap drift, cloud and exposure swings, 0..1.",
    )
    wind: float = Field(0.3, ge=0, le=1, description="Foliage and branch sway: displacement per frame, 0..1.")
    blur: float = Field(
        0.1, ge=0, le=1, description="Motion blur (exposure as fraction of frame interval) and lens softness, 0..1."
    )
    noise: float = Field(0.3, ge=0, le=1, description="Sensor noise: read and shot noise scale, 0..1.")
    ambient: float = Field(
        0.3, ge=0, le=1, description="Shadow fill: 0 = deep shade under canopy, 1 = flat ambient light."
    )
    scene: SceneParams = Field(default_factory=SceneParams)
    camera: CameraParams = Field(default_factory=CameraParams)
    motion: MotionParams = Field(default_factory=MotionParams)
    gps: GpsParams = Field(default_factory=GpsParams)

    @model_validator(mode="after")
    def _check(self) -> SynthParams:
        lo, hi = self.scene.trunk_radius_m
        if not (0.02 <= lo <= hi <= 2.0):
            raise ValueError(f"scene.trunk_radius_m must satisfy 0.02 <= min <= max <= 2.0, got ({lo}, {hi})")
        lo, hi = self.gps.multipath_jump_m
        if not (0 < lo <= hi <= 1000):
            raise ValueError(f"gps.multipath_jump_m must satisfy 0 < min <= max <= 1000, got ({lo}, {hi})")
        lo_n, hi_n = self.gps.multipath_fixes
        if not (1 <= lo_n <= hi_n <= 100):
            raise ValueError(f"gps.multipath_fixes must satisfy 1 <= min <= max <= 100, got ({lo_n}, {hi_n})")
        return self

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps

    @property
    def camera_height_m(self) -> float:
        if self.motion.camera_height_m is not None:
            return self.motion.camera_height_m
        return {"trail": 0.75, "drone": 2.2, "survey": 4.5, "sideways": 1.5}[self.motion.profile]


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


def merge_overrides(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged in, nested dicts key by key (``over`` wins)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_overrides(out[key], value)
        else:
            out[key] = value
    return out


def make_params(preset: str = "trail", **overrides: Any) -> SynthParams:
    """Resolve ``preset`` plus ``overrides`` (top-level fields, or nested dicts for scene/camera/motion/gps).

    Overrides whose value is None are ignored (so CLI options left unset keep the preset's value).
    Raises :class:`ConfigError` for an unknown preset or an invalid value, naming the field.
    """
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset '{preset}'", field="preset", expected=", ".join(PRESET_NAMES))
    data = merge_overrides(PRESETS[preset], {"preset": preset})
    clean = {k: v for k, v in overrides.items() if v is not None}
    data = merge_overrides(data, clean)
    return validate_params(data)


def validate_params(data: dict[str, Any], source: str | None = None) -> SynthParams:
    """Validate a parameter dict (e.g. from a manifest) into :class:`SynthParams`, raising ConfigError."""
    return validated(SynthParams, data, file=source)
