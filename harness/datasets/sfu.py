"""SFU Mountain: JPEG folders whose names are Unix-time nanoseconds (e.g. ``camera_stereo_left/``) plus the
``navsat_fix`` CSV (header row; columns found by name: time/stamp, latitude, longitude, altitude, and an accuracy or
``position_covariance`` column when present). Timestamps in ns (> 1e14) or seconds are both accepted.

The GPS was not latency-aligned by the dataset authors and is only a coarse reference (systems.md 7.1).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from harness.datasets._common import (
    ReaderOptions,
    list_images,
    ns_names,
    parse_options,
    placeholder_calibration,
    resolve_calibration,
    timestamps_from_ns_names,
)
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError
from harness.traj.gps import GpsFixes

FORMAT = "sfu"
DEFAULT_CAMERA = "camera_stereo_left"


class SfuOptions(ReaderOptions):
    camera: str | None = None
    """Image folder inside the session folder (default: camera_stereo_left, else the only ns-JPEG folder)."""
    gps: Path | None = None
    """navsat CSV (default: the *navsat*fix*.csv or *navsat*.csv found in the folder, its parent or a subfolder)."""


def _is_ns_jpeg_folder(path: Path) -> bool:
    if not path.is_dir():
        return False
    files = list_images(path)
    return bool(files) and ns_names(files) and all(f.suffix.lower() in (".jpg", ".jpeg") for f in files[:20])


def find_image_folder(path: Path, camera: str | None = None) -> Path | None:
    if camera is not None:
        return path / camera if _is_ns_jpeg_folder(path / camera) else None
    if _is_ns_jpeg_folder(path):
        return path
    if _is_ns_jpeg_folder(path / DEFAULT_CAMERA):
        return path / DEFAULT_CAMERA
    cands = [d for d in sorted(path.iterdir()) if _is_ns_jpeg_folder(d)] if path.is_dir() else []
    return cands[0] if cands else None


def find_navsat_csv(path: Path) -> Path | None:
    for folder in (path, path.parent):
        for pattern in ("*navsat*fix*.csv", "*navsat*.csv", "*/*navsat*fix*.csv", "*/*navsat*.csv"):
            found = sorted(folder.glob(pattern))
            if found:
                return found[0]
    return None


def detect(path: Path) -> bool:
    if not path.is_dir():
        return False
    folder = find_image_folder(path)
    return folder is not None and find_navsat_csv(path) is not None


def _column(header: list[str], *keys: str, avoid: tuple[str, ...] = ()) -> int | None:
    low = [h.strip().lower() for h in header]
    for key in keys:
        for i, h in enumerate(low):
            if key in h and not any(a in h for a in avoid):
                return i
    return None


def read_navsat_csv(path: Path) -> GpsFixes:
    """A navsat CSV with a header row -> GpsFixes (seconds, degrees, metres)."""
    if not path.is_file():
        raise DatasetError("GPS file not found", file=path)
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r]
    if len(rows) < 2:
        raise DatasetError("no GPS fixes", file=path, expected="a header row and one fix per line")
    header = rows[0]
    i_t = _column(header, "header.stamp", "stamp", "time")
    i_lat, i_lon = _column(header, "latitude", "lat"), _column(header, "longitude", "lon")
    i_alt = _column(header, "altitude", "alt")
    i_acc = _column(header, "horizontal_accuracy", "accuracy")
    i_c0, i_c4 = _column(header, "position_covariance0"), _column(header, "position_covariance4")
    for name, idx in (("timestamp", i_t), ("latitude", i_lat), ("longitude", i_lon)):
        if idx is None:
            raise DatasetError("column not found", file=path, field=name, expected=f"a header naming {name}")
    try:
        data = np.asarray([[float(v) if v.strip() not in ("", "nan") else np.nan for v in r] for r in rows[1:]])
    except ValueError as exc:
        raise DatasetError(f"non-numeric value: {exc}", file=path) from None
    if data.ndim != 2 or data.shape[1] < len(header):
        raise DatasetError("rows have fewer columns than the header", file=path)
    t = data[:, i_t]
    t = t * 1e-9 if np.nanmedian(t) > 1e14 else t
    n = len(t)
    if i_acc is not None:
        acc = data[:, i_acc]
    elif i_c0 is not None and i_c4 is not None:
        acc = np.sqrt(np.clip((data[:, i_c0] + data[:, i_c4]) / 2.0, 0, None))
    else:
        acc = np.full(n, np.nan)
    alt = data[:, i_alt] if i_alt is not None else np.full(n, np.nan)
    return GpsFixes(t, data[:, i_lat], data[:, i_lon], alt, acc)


def open_sfu(path: Path, **options: Any) -> Sequence:
    opts = parse_options(SfuOptions, options, FORMAT)
    folder = find_image_folder(path, opts.camera)
    if folder is None:
        raise DatasetError(
            "no folder of JPEGs named by nanosecond timestamps",
            file=path / (opts.camera or DEFAULT_CAMERA),
            expected="<ns>.jpg files",
        )
    files = list_images(folder)
    gps_file = opts.gps or find_navsat_csv(path)
    gps = read_navsat_csv(gps_file) if gps_file is not None else None
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        w, h = image_size(files[0])
        cal = placeholder_calibration(w, h, path, fps=30.0)
    name = path.name if folder != path else folder.parent.name + "_" + folder.name
    return Sequence(ImageListSource(folder, files, timestamps_from_ns_names(files)), cal, name=name, gps=gps)
