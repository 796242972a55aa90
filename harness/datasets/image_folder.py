"""A plain folder of images, sorted by name; timestamps from nanosecond file names, a times file, or a given fps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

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
from harness.datasets.decode import read_image_file
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError, FrameReadError
from harness.formats.times import read_times

FORMAT = "image_folder"
TIMES_CANDIDATES = ("times.txt", "timestamps.txt")


class ImageFolderOptions(ReaderOptions):
    times: Path | None = None
    """Times file (one line per image: ``t``, ``id t`` or ``t name``), seconds."""
    fps: float | None = Field(None, gt=0)
    """Frame rate to assume when there is neither a times file nor nanosecond names (t = index / fps)."""


def detect(path: Path) -> bool:
    return path.is_dir() and bool(list_images(path))


def image_size(file: Path) -> tuple[int, int]:
    """Width and height of one image file (decoded once)."""
    img = read_image_file(file)
    if isinstance(img, FrameReadError):
        raise img
    return img.shape[1], img.shape[0]


def folder_timestamps(path: Path, files: list[Path], times: Path | None, fps: float | None) -> np.ndarray:
    """Timestamps for a sorted image list: explicit times file > fps > ns names > a times file beside the images."""
    if times is not None:
        return read_times(times)
    if fps is not None:
        return np.arange(len(files), dtype=np.float64) / fps
    if ns_names(files):
        return timestamps_from_ns_names(files)
    for parent in (path, path.parent):
        for name in TIMES_CANDIDATES:
            if (parent / name).is_file():
                return read_times(parent / name)
    raise DatasetError(
        "times file not found and image names are not nanosecond timestamps",
        file=path / TIMES_CANDIDATES[0],
        field="times",
        expected=f"{' or '.join(TIMES_CANDIDATES)} (one timestamp in seconds per line) in the folder or its parent, "
        "or nanosecond file names",
        hint=f"write {TIMES_CANDIDATES[0]} beside the images (for a constant rate N: line i holds i / N); "
        "`harness dataset prepare NAME --from FOLDER --fps N` (or --times FILE) does it for a catalog entry; "
        "from Python: open_sequence(folder, fps=N) or times=FILE",
    )


def open_folder(path: Path, **options: Any) -> Sequence:
    opts = parse_options(ImageFolderOptions, options, FORMAT)
    files = list_images(path)
    if not files:
        raise DatasetError("no images found", file=path, expected="files ending in .png, .jpg, ...")
    t = folder_timestamps(path, files, opts.times, opts.fps)
    if len(t) != len(files):
        raise DatasetError(
            f"{len(files)} images but {len(t)} timestamps",
            file=opts.times or path,
            field="timestamps",
            expected="one timestamp per image",
        )
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        w, h = image_size(files[0])
        cal = placeholder_calibration(w, h, path, fps=opts.fps)
    return Sequence(ImageListSource(path, files, t), cal, name=path.name)
