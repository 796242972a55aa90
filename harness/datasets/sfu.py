"""SFU Mountain: JPEG folders whose names are Unix-time nanoseconds (e.g. ``camera_stereo_left/``) plus the
``navsat_fix`` CSV (header row; columns found by name: time/stamp, latitude, longitude, altitude, and an accuracy or
``position_covariance`` column when present). Timestamps in ns (> 1e14) or seconds are both accepted.

The GPS was not latency-aligned by the dataset authors and is only a coarse reference (systems.md 7.1).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
from harness.formats.navsat_csv import read_navsat_csv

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
