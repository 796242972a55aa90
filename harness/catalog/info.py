"""Summaries of datasets: ``dataset_info`` for one, ``catalog_status`` for the whole catalog."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel

from harness.catalog.named import (
    CATALOG,
    CatalogEntry,
    dataset_dir,
    locate,
    looks_like_path,
    open_sequence,
    parse_name,
    prepared_sequences,
    unknown_dataset,
)
from harness.datasets.layouts import detect_format
from harness.datasets.sequence import Sequence


class DatasetInfo(BaseModel):
    """What ``harness dataset info`` prints (seconds, pixels, Hz)."""

    name: str
    format: str
    path: str | None
    prepared: bool
    environment: str | None = None  # what a catalog entry films (CatalogEntry.environment); None for a path
    frames: int | None = None
    duration_s: float | None = None
    width: int | None = None
    height: int | None = None
    fps: float | None = None
    calibration: dict[str, Any] | None = None
    ground_truth_poses: int | None = None
    ground_truth_length_m: float | None = None
    ground_truth_positions_only: bool = False
    camera: str | None = None
    cameras: list[str] = []
    gps_fixes: int | None = None
    extras: dict[str, str] = {}
    source: str | None = None
    how_to_get: str | None = None
    sequences: list[str] = []


def dataset_info(name_or_path: str | Path, **options: Any) -> DatasetInfo:
    """Open the dataset (streaming nothing but timestamps) and describe it; an unprepared catalog entry is
    described from the catalog with ``prepared=False``."""
    parsed = parse_name(name_or_path) if isinstance(name_or_path, str) else None
    if parsed is None:
        if not looks_like_path(name_or_path):
            raise unknown_dataset(name_or_path)
        path = str(Path(name_or_path).expanduser())
        fmt = options.get("format") or detect_format(path)
        return _describe(open_sequence(name_or_path, **options).verify(), fmt, path, None, None)
    entry, sequence = parsed
    if entry.format == "synthetic" and not (dataset_dir(entry) / "times.txt").is_file():
        how = f"generated on first use (open_sequence or `harness dataset prepare {entry.name}`)"
        return _from_catalog(entry, None, prepared=False, how_to_get=how)
    if sequence is None and len(seqs := prepared_sequences(entry)) > 1:
        # an entry with several sequences: describe it, each one is opened as NAME:SEQUENCE
        return _from_catalog(entry, None, prepared=True, sequences=seqs)
    if entry.format == "synthetic":
        fmt, path = "canonical", str(dataset_dir(entry))
    else:
        found = locate(entry, None, sequence)
        if found is None:
            return _from_catalog(entry, sequence, prepared=False, how_to_get=entry.how_to_get)
        fmt = detect_format(found[0]) if found[1] is None else found[1]
        path = str(found[0])
    return _describe(open_sequence(name_or_path, **options).verify(), fmt, path, entry, sequence)


def _from_catalog(entry: CatalogEntry, sequence: str | None, *, prepared: bool, how_to_get: str | None = None,
                  sequences: list[str] | None = None) -> DatasetInfo:
    """What the catalog alone says about ``entry`` (nothing opened): nominal size and rate, where it lives."""
    return DatasetInfo(
        name=f"{entry.name}:{sequence}" if sequence else entry.name,
        format=entry.format or "detected",
        path=str(dataset_dir(entry, None, sequence)),
        prepared=prepared,
        environment=entry.environment,
        width=entry.resolution[0],
        height=entry.resolution[1],
        fps=entry.fps,
        source=entry.source,
        how_to_get=how_to_get,
        sequences=sequences or [],
    )


def _describe(seq: Sequence, fmt: str, path: str, entry: CatalogEntry | None, sequence: str | None) -> DatasetInfo:
    """The description of an opened sequence ``seq`` read from ``path`` in format ``fmt``."""
    cal = seq.calibration
    return DatasetInfo(
        name=seq.name,
        format=fmt,
        path=path,
        prepared=True,
        environment=entry.environment if entry else None,
        frames=len(seq),
        duration_s=seq.duration_s,
        width=cal.width,
        height=cal.height,
        fps=seq.fps,
        calibration={
            "name": cal.name,
            "fx": cal.fx,
            "fy": cal.fy,
            "cx": cal.cx,
            "cy": cal.cy,
            "distortion": cal.distortion.value,
            "distortion_coeffs": list(cal.distortion_coeffs),
            "user_supplied": cal.user_supplied,
            "placeholder": cal.placeholder,
            "T_body_cam": cal.T_body_cam is not None,
        },
        ground_truth_poses=len(seq.ground_truth) if seq.ground_truth is not None else None,
        ground_truth_length_m=seq.ground_truth.path_length_m() if seq.ground_truth is not None else None,
        ground_truth_positions_only=seq.ground_truth is not None and seq.ground_truth.positions_only,
        camera=seq.camera,
        cameras=list(seq.cameras),
        gps_fixes=len(seq.gps) if seq.gps is not None else None,
        extras={k: str(v) for k, v in seq.extras.items()},
        source=entry.source if entry else None,
        sequences=prepared_sequences(entry) if entry is not None and sequence is None else [],
    )


class CatalogRow(BaseModel):
    name: str
    description: str
    environment: str
    format: str
    fps: float
    resolution: str
    ground_truth: str
    gps: bool
    source: str
    url: str | None
    status: str
    path: str


def catalog_status() -> list[CatalogRow]:
    """Every catalog entry with its local availability (prepared / linked / not prepared / generated / not
    generated: a synthetic entry is generated on first use)."""
    rows = []
    for e in CATALOG.values():
        d = dataset_dir(e)
        if e.format == "synthetic":
            status = "generated" if (d / "times.txt").is_file() else "not generated"
        else:
            seqs = prepared_sequences(e)
            found = locate(e) if len(seqs) < 2 else (d, None, {})
            status = "not prepared" if found is None else ("linked" if found[0] != d else "prepared")
            if seqs:
                status = f"{len(seqs)} sequence{'s' if len(seqs) > 1 else ''}: " + ", ".join(seqs)
            if found is not None and found[0] != d:
                d = found[0]
        rows.append(
            CatalogRow(
                name=e.name,
                description=e.description,
                environment=e.environment,
                format=e.format or "detected",
                fps=e.fps,
                resolution=f"{e.resolution[0]}x{e.resolution[1]}",
                ground_truth=e.ground_truth,
                gps=e.gps,
                source=e.source,
                url=e.url,
                status=status,
                path=str(d),
            )
        )
    return rows
