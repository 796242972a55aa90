"""``harness datasets`` and ``harness dataset info|prepare|fetch``: thin commands over harness.datasets."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from harness.cli.options import RosbagTopic, json_option

dataset_app = typer.Typer(help="Inspect, prepare and download datasets.", no_args_is_help=True)


def _catalog() -> None:
    """List the catalog with what is available locally and how to get the rest (``fetch``: `harness dataset
    fetch`; ``manual``: by hand, as `harness dataset info NAME` says)."""
    from rich.markup import escape

    from harness.catalog.info import catalog_status
    from harness.cli.tables import Col, print_table, table_console
    from harness.settings import data_root

    # status beside the name, hidden last; the ground truth is cut first (`dataset info` has it whole)
    cols = [Col("name", key=True), Col("status", shrink=True, min_width=13, max_width=32), Col("format"),
            Col("fps", justify="right"), Col("size"), Col("ground truth", shrink=True, min_width=12),
            Col("get it")]  # fmt: skip
    rows = []
    for r in catalog_status():
        truth = r.ground_truth.split(" (")[0]
        if r.gps and "GPS" not in truth:
            truth += " + GPS"
        get = "synth" if r.format == "synthetic" else ("fetch" if r.url else "manual")
        rows.append([escape(x) for x in (r.name, r.status, r.format, f"{r.fps:g}", r.resolution, truth, get)])
    print_table(table_console(), cols, rows, title=f"Datasets (data root {escape(str(data_root()))})")


def info(
    dataset: str = typer.Argument(..., help="Catalog name (NAME or NAME:SEQUENCE) or a path in any supported layout."),
    json_out: bool = json_option("Print JSON instead of a table."),
    topic: RosbagTopic = None,
    calibration: Path | None = typer.Option(None, help="Calibration YAML overriding the dataset's."),
    camera: str | None = typer.Option(None, help="Camera of a multi-camera dataset (default: the one it names)."),
    fps: float | None = typer.Option(None, help="Frame rate of a layout without timestamps (TartanAir)."),
) -> None:
    """Format, frame count, duration, resolution, fps, calibration, ground truth / GPS of a dataset."""
    from harness.catalog.info import dataset_info

    opts: dict = {k: v for k, v in (("camera", camera), ("fps", fps)) if v is not None}
    if topic:
        opts["topic"] = topic
    if calibration:
        opts["calibration"] = calibration
    inf = dataset_info(dataset, **opts)
    if json_out:
        typer.echo(inf.model_dump_json(indent=2))
        return
    typer.echo(_format_info(inf))


def _format_info(inf) -> str:
    lines = [f"name:          {inf.name}", f"format:        {inf.format}", f"path:          {inf.path}"]
    if inf.environment:
        lines.insert(2, f"environment:   {inf.environment}")
    if not inf.prepared:
        lines += [
            "prepared:      no",
            f"resolution:    {inf.width}x{inf.height} (catalog)",
            f"fps:           {inf.fps:g} (catalog)",
            f"source:        {inf.source}",
            f"how to get:    {inf.how_to_get}",
        ]
        return "\n".join(lines)
    if inf.calibration is None:  # an entry with several prepared sequences
        lines += [
            f"resolution:    {inf.width}x{inf.height} (catalog)",
            f"fps:           {inf.fps:g} (catalog)",
            "sequences:     " + ", ".join(f"{inf.name}:{q}" for q in inf.sequences),
        ]
        return "\n".join(lines)
    c = inf.calibration
    dist = c["distortion"] + (f" {c['distortion_coeffs']}" if c["distortion_coeffs"] else "")
    lines += [
        f"frames:        {inf.frames}",
        f"duration:      {inf.duration_s:.3f} s",
        f"resolution:    {inf.width}x{inf.height}",
        f"fps:           {inf.fps:.3f}" if inf.fps else "fps:           -",
        f"calibration:   {c['name']}: fx {c['fx']:g} fy {c['fy']:g} cx {c['cx']:g} cy {c['cy']:g}, {dist}"
        + (" [PLACEHOLDER: pass --calibration FILE]" if c.get("placeholder") else "")
        + (" [USER-SUPPLIED TEMPLATE]" if c["user_supplied"] else "")
        + (", T_body_cam" if c["T_body_cam"] else ""),
        (f"ground truth:  {inf.ground_truth_poses} poses, {inf.ground_truth_length_m:.2f} m"
         + (" (positions only)" if inf.ground_truth_positions_only else "")) if inf.ground_truth_poses
        else "ground truth:  none",
        f"gps:           {inf.gps_fixes} fixes" if inf.gps_fixes else "gps:           none",
    ]
    if inf.cameras:
        lines.append(f"camera:        {inf.camera} (of {', '.join(inf.cameras)}; choose with --camera)")
    if inf.sequences:
        lines.append("sequences:     " + ", ".join(f"{inf.name}:{q}" for q in inf.sequences))
    if inf.extras:
        lines.append("extras:        " + ", ".join(f"{k}={v}" for k, v in inf.extras.items()))
    return "\n".join(lines)


def prepare(
    name: str = typer.Argument(..., help="Catalog name."),
    from_path: Path | None = typer.Option(None, "--from", help="Your download: folder, archive, video or bag."),
    link: bool = typer.Option(False, "--link", help="Record a pointer to the data instead of converting it."),
    calibration: Path | None = typer.Option(None, help="Calibration YAML (our schema) for the camera."),
    split_s: float | None = typer.Option(None, "--split-s", help="SFU: seconds from start where the canopy begins."),
    topic: RosbagTopic = None,
    fps: float | None = typer.Option(None, help="Image folder / video: assume t = index / fps."),
    times: Path | None = typer.Option(None, help="Image folder: times file (one line per image)."),
    camera: str | None = typer.Option(None, help="Camera (EuRoC cam0, KITTI image_0, SFU folder, ROVER t265_left, "
                                      "...; `dataset info` lists a layout's cameras)."),
    overwrite: bool = typer.Option(False, help="Replace an already prepared copy."),
    skip_unreadable: bool = typer.Option(False, help="Skip frames that fail to decode (counted) instead of failing."),
    sequence: str | None = typer.Option(None, help="Prepare one of several sequences (opened as NAME:SEQUENCE)."),
) -> None:
    """Turn a download into the canonical layout under the data root (or record a pointer with --link)."""
    from harness.catalog.prepare import prepare_dataset
    from harness.cli.progress import ProgressDisplay

    given = {"topic": topic, "fps": fps, "times": times, "camera": camera}
    opts: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
    with ProgressDisplay() as display:
        out = prepare_dataset(
            name,
            from_path,
            display,
            link=link,
            calibration=calibration,
            split_s=split_s,
            overwrite=overwrite,
            skip_unreadable=skip_unreadable,
            sequence=sequence,
            **opts,
        )
    typer.echo(f"prepared {name}{':' + sequence if sequence else ''}: {out}")


def fetch(
    name: str = typer.Argument(..., help="Catalog name with a download URL."),
    timeout: float = typer.Option(10.0, help="Seconds to wait for the server before giving up."),
) -> None:
    """Download (resumable, checksummed) and prepare a dataset."""
    from harness.catalog.fetch import fetch_dataset
    from harness.cli.progress import ProgressDisplay

    with ProgressDisplay() as display:
        out = fetch_dataset(name, display, timeout_s=timeout, prepare_progress=display)
    typer.echo(f"fetched {name}: {out}")


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    app.command("datasets", help="List the dataset catalog with what is available locally.")(_catalog)
    dataset_app.command("info")(info)
    dataset_app.command("prepare")(prepare)
    dataset_app.command("fetch")(fetch)
    app.add_typer(dataset_app, name="dataset")
