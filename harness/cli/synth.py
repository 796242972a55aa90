"""``harness synth``: render a synthetic forest sequence (thin command over harness.synth.generate)."""

from __future__ import annotations

from pathlib import Path

import typer

from harness.cli.options import Fps, Size, frames_option, out_option, seed_option
from harness.synth.preset_table import PRESET_NAMES


def _parse_size(size: str) -> tuple[int, int]:
    from harness.errors import ConfigError

    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ConfigError(f"'{size}' is not WIDTHxHEIGHT", field="--size", expected="e.g. 640x480") from None
    return w, h


def synth(
    out: Path = out_option(..., "Output directory (canonical layout); must not exist or be empty.", short=False),
    preset: str = typer.Option("trail", "--preset", help=" | ".join(PRESET_NAMES) + "."),
    frames: int | None = frames_option("Number of images [300]."),
    fps: Fps = None,
    size: Size = None,
    seed: int | None = seed_option(None, "World and noise seed [0]; same seed, same bytes."),
    lighting: float | None = typer.Option(None, "--lighting", help="0..1 sun-patch change and exposure swings."),
    wind: float | None = typer.Option(None, "--wind", help="0..1 foliage sway."),
    blur: float | None = typer.Option(None, "--blur", help="0..1 motion blur (exposure / frame interval)."),
    noise: float | None = typer.Option(None, "--noise", help="0..1 sensor noise."),
    ambient: float | None = typer.Option(None, "--ambient", help="0..1 shadow fill (1 = game-engine look)."),
    motion: str | None = typer.Option(None, "--motion", help="trail | drone | survey | sideways."),
    length_m: float | None = typer.Option(None, "--length-m", help="Outbound path length, metres."),
    return_leg: bool = typer.Option(False, "--return-leg", help="Come back along the same path."),
    distortion: bool = typer.Option(False, "--distortion", help="Apply radtan lens distortion."),
    no_sky: bool = typer.Option(False, "--no-sky", help="Closed canopy: no bright sky in the gaps."),
    no_gps: bool = typer.Option(False, "--no-gps", help="Do not write gps.csv."),
    gps_rate: float | None = typer.Option(None, "--gps-rate", help="GPS fix rate, Hz (1-5) [2]."),
    origin: str | None = typer.Option(None, "--origin", help="GPS origin LAT,LON[,ALT] of the world origin."),
    workers: int = typer.Option(1, "--workers", min=1, help="Render processes (2 uses both cores)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace a non-empty --out."),
) -> None:
    """Render a procedural forest sequence with ground truth, simulated GPS and a manifest."""
    from harness.cli.progress import ProgressDisplay
    from harness.errors import ConfigError
    from harness.filelock import exclusive_lock, lock_file
    from harness.synth import generate, make_params

    camera: dict = {}
    if size is not None:
        camera["width"], camera["height"] = _parse_size(size)
    if distortion:
        camera["distortion"] = True
    mot: dict = {}
    if motion is not None:
        mot["profile"] = motion
    if length_m is not None:
        mot["length_m"] = length_m
    if return_leg:
        mot["return_leg"] = True
    gps: dict = {}
    if no_gps:
        gps["enabled"] = False
    if gps_rate is not None:
        gps["rate_hz"] = gps_rate
    if origin is not None:
        try:
            vals = [float(v) for v in origin.split(",")]
        except ValueError:
            vals = []
        if len(vals) not in (2, 3):
            raise ConfigError(f"'{origin}' is not LAT,LON[,ALT]", field="--origin", expected="e.g. 49.278,-122.92,300")
        gps["origin_lat_deg"], gps["origin_lon_deg"] = vals[:2]
        if len(vals) == 3:
            gps["origin_alt_m"] = vals[2]
    params = make_params(
        preset, frames=frames, fps=fps, seed=seed, lighting=lighting, wind=wind, blur=blur, noise=noise,
        ambient=ambient, camera=camera or None, motion=mot or None, gps=gps or None,
        scene={"sky": False} if no_sky else None,
    )
    with ProgressDisplay(transient=False) as display, exclusive_lock(lock_file(Path(out))):  # as every writer
        path = generate(params, out, workers=workers, overwrite=overwrite, progress=display)
    m = params.motion
    typer.echo(
        f"wrote {params.frames} frames {params.camera.width}x{params.camera.height} at {params.fps:g} Hz "
        f"(preset {params.preset}, {m.profile} motion, {m.length_m:g} m{' + return' if m.return_leg else ''}) "
        f"to {path}"
    )


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    app.command("synth", help="Render a synthetic forest sequence (canonical layout, ground truth, GPS).")(synth)
