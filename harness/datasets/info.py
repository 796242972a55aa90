"""Summaries of datasets: ``dataset_info`` for one, ``catalog_status`` for the whole catalog."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel

from harness.datasets.catalog import (
    CATALOG,
    _looks_like_path,
    dataset_dir,
    locate,
    open_sequence,
    parse_name,
    prepared_sequences,
)
from harness.datasets.formats import detect_format
from harness.errors import DatasetError, closest


class DatasetInfo(BaseModel):
    """What ``harness dataset info`` prints (seconds, pixels, Hz)."""

    name: str
    format: str
    path: str | None
    prepared: bool
    frames: int | None = None
    duration_s: float | None = None
    width: int | None = None
    height: int | None = None
    fps: float | None = None
    calibration: dict[str, Any] | None = None
    ground_truth_poses: int | None = None
    gps_fixes: int | None = None
    extras: dict[str, str] = {}
    source: str | None = None
    how_to_get: str | None = None
    sequences: list[str] = []


def dataset_info(name_or_path: str | Path, **options: Any) -> DatasetInfo:
    """Open the dataset (streaming nothing but timestamps) and describe it; an unprepared catalog entry is
    described from the catalog with ``prepared=False``."""
    parsed = parse_name(name_or_path) if isinstance(name_or_path, str) else None
    entry, sequence = parsed if parsed is not None else (None, None)
    if entry is not None and entry.format == "synthetic" and not (dataset_dir(entry) / "times.txt").is_file():
        return DatasetInfo(
            name=entry.name,
            format="synthetic",
            path=str(dataset_dir(entry)),
            prepared=False,
            width=entry.resolution[0],
            height=entry.resolution[1],
            fps=entry.fps,
            source=entry.source,
            how_to_get=f"generated on first use (open_sequence or `harness dataset prepare {entry.name}`)",
        )
    if entry is not None and sequence is None and len(seqs := prepared_sequences(entry)) > 1:
        return DatasetInfo(  # an entry with several sequences: describe it, each one is opened as NAME:SEQUENCE
            name=entry.name,
            format=entry.format or "detected",
            path=str(dataset_dir(entry)),
            prepared=True,
            width=entry.resolution[0],
            height=entry.resolution[1],
            fps=entry.fps,
            source=entry.source,
            sequences=seqs,
        )
    if entry is not None:
        found = locate(entry, None, sequence) if entry.format != "synthetic" else None
        if entry.format != "synthetic" and found is None:
            return DatasetInfo(
                name=f"{entry.name}:{sequence}" if sequence else entry.name,
                format=entry.format or "detected",
                path=str(dataset_dir(entry, None, sequence)),
                prepared=False,
                width=entry.resolution[0],
                height=entry.resolution[1],
                fps=entry.fps,
                source=entry.source,
                how_to_get=entry.how_to_get,
            )
        fmt = (found[1] if found else None) or (entry.format if entry.format != "synthetic" else "canonical")
        if found and found[1] is None:
            fmt = detect_format(found[0])
        path = str(found[0]) if found else str(dataset_dir(entry))
    elif _looks_like_path(name_or_path):
        path = str(Path(name_or_path).expanduser())
        fmt = options.get("format") or detect_format(path)
    else:
        raise DatasetError(
            f"unknown dataset '{name_or_path}' and no such path",
            field="dataset",
            expected="a path or one of: " + ", ".join(CATALOG),
            hint=closest(str(name_or_path).split(":")[0], CATALOG) or None,
        )
    seq = open_sequence(name_or_path, **options).verify()
    cal = seq.calibration
    return DatasetInfo(
        name=seq.name,
        format=fmt,
        path=path,
        prepared=True,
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
            "T_body_cam": cal.T_body_cam is not None,
        },
        ground_truth_poses=len(seq.ground_truth) if seq.ground_truth is not None else None,
        gps_fixes=len(seq.gps) if seq.gps is not None else None,
        extras={k: str(v) for k, v in seq.extras.items()},
        source=entry.source if entry else None,
        sequences=prepared_sequences(entry) if entry is not None and sequence is None else [],
    )


class CatalogRow(BaseModel):
    name: str
    description: str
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
    """Every catalog entry with its local availability (prepared / linked / not prepared / generated on use)."""
    rows = []
    for e in CATALOG.values():
        d = dataset_dir(e)
        if e.format == "synthetic":
            status = "generated" if (d / "times.txt").is_file() else "generated on first use"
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
