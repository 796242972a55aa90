"""``harness synth``: render a synthetic forest sequence (thin command over harness.synth.generate).

Its options that set a generator parameter are generated from the field of :class:`harness.synth.presets.
SynthParams` they set (help from its description; unset: the preset's value), so the command is built on first use
(:func:`command`): the model's package imports the generator.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from harness.cli.options import Size, field_option, nested_values, out_option, with_options
from harness.synth.presets import PRESET_NAMES

#: Option -> the SynthParams field it sets (None: the preset's value).
FIELDS = {
    "frames": "frames", "fps": "fps", "seed": "seed", "lighting": "lighting", "wind": "wind", "blur": "blur",
    "noise": "noise", "ambient": "ambient", "motion": "motion.profile", "length_m": "motion.length_m",
    "gps_rate": "gps.rate_hz",
}  # fmt: skip
#: Flags that switch a SynthParams field on: option -> field.
FLAGS = {"return_leg": "motion.return_leg", "distortion": "camera.distortion"}


def _parse_size(size: str) -> tuple[int, int]:
    from harness.errors import ConfigError

    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ConfigError(f"'{size}' is not WIDTHxHEIGHT", field="--size", expected="e.g. 640x480") from None
    return w, h


def _origin(origin: str) -> dict[str, float]:
    """``--origin LAT,LON[,ALT]`` as the GpsParams origin fields."""
    from harness.errors import ConfigError

    try:
        vals = [float(v) for v in origin.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (2, 3):
        raise ConfigError(f"'{origin}' is not LAT,LON[,ALT]", field="--origin", expected="e.g. 49.278,-122.92,300")
    return dict(zip(("origin_lat_deg", "origin_lon_deg", "origin_alt_m"), vals, strict=False))


def _spelled(name: str) -> str:
    return "--" + name.replace("_", "-")


def command() -> Callable[..., None]:
    """The ``synth`` command function, its generator options generated from SynthParams."""
    from harness.synth.presets import SynthParams

    generated = {name: field_option(SynthParams, path, _spelled(name), default=None, unset="the preset's value")
                 for name, path in FIELDS.items()}  # fmt: skip
    flags = {name: field_option(SynthParams, path, _spelled(name), default=False, annotation=bool)
             for name, path in FLAGS.items()}  # fmt: skip
    options: dict[str, tuple[Any, Any]] = {
        "out": (Path, out_option(..., "Output directory (canonical layout); must not exist or be empty.", short=False)),
        "preset": (str, typer.Option("trail", "--preset", help=" | ".join(PRESET_NAMES) + ".")),
        "size": (Size, None),
        **generated,
        **flags,
        "no_sky": (bool, typer.Option(False, "--no-sky", help="Closed canopy: no bright sky in the gaps.")),
        "no_gps": (bool, typer.Option(False, "--no-gps", help="Do not write gps.csv.")),
        "origin": (str | None, typer.Option(None, "--origin", help="GPS origin LAT,LON[,ALT] of the world origin.")),
        "workers": (int, typer.Option(1, "--workers", min=1, help="Render processes (2 uses both cores).")),
        "overwrite": (bool, typer.Option(False, "--overwrite", help="Replace a non-empty --out.")),
    }
    return with_options(options)(synth)


def synth(**values: Any) -> None:
    """Render a procedural forest sequence with ground truth, simulated GPS and a manifest."""
    from harness.cli.progress import ProgressDisplay
    from harness.filelock import exclusive_lock, lock_file
    from harness.synth import generate, make_params

    flags = {name: True if values[name] else None for name in FLAGS}
    given = nested_values({**values, **flags}, {**FIELDS, **FLAGS})
    if values["size"] is not None:
        given.setdefault("camera", {})["width"], given["camera"]["height"] = _parse_size(values["size"])
    if values["no_gps"]:
        given.setdefault("gps", {})["enabled"] = False
    if values["origin"] is not None:
        given.setdefault("gps", {}).update(_origin(values["origin"]))
    if values["no_sky"]:
        given["scene"] = {"sky": False}
    params = make_params(values["preset"], **given)
    out = values["out"]
    with ProgressDisplay(transient=False) as display, exclusive_lock(lock_file(Path(out))):  # as every writer
        path = generate(params, out, workers=values["workers"], overwrite=values["overwrite"], progress=display)
    m = params.motion
    typer.echo(
        f"wrote {params.frames} frames {params.camera.width}x{params.camera.height} at {params.fps:g} Hz "
        f"(preset {params.preset}, {m.profile} motion, {m.length_m:g} m{' + return' if m.return_leg else ''}) "
        f"to {path}"
    )
