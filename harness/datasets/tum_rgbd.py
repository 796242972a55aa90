"""TUM RGB-D: ``rgb.txt`` (3 comment lines, then ``timestamp rgb/<t>.png``) and ``groundtruth.txt`` (TUM, already
world-from-camera). The calibration is the public one for fr1/fr2/fr3 when the folder name says which."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from harness.calibration import Calibration
from harness.datasets._common import (
    ReaderOptions,
    parse_options,
    placeholder_calibration,
    read_tum_ground_truth,
    resolve_calibration,
)
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.image_list import read_image_list
from harness.formats.times import check_timestamps

FORMAT = "tum_rgbd"
CALIBRATIONS_DIR = Path(__file__).resolve().parents[2] / "calibrations"


class TumRgbdOptions(ReaderOptions):
    list_file: str = "rgb.txt"
    """Image list (rgb.txt; depth.txt is not a monocular input)."""


def detect(path: Path) -> bool:
    return path.is_dir() and (path / "rgb.txt").is_file() and (path / "rgb").is_dir()


def public_calibration(name: str) -> Calibration | None:
    """The shipped fr1/fr2/fr3 calibration for a folder named like ``rgbd_dataset_freiburg2_desk``."""
    m = re.search(r"freiburg(\d)|fr(\d)", name)
    if not m:
        return None
    n = m.group(1) or m.group(2)
    f = CALIBRATIONS_DIR / f"tum_rgbd_fr{n}.yaml"
    return read_calibration_yaml(f) if f.is_file() else None


def open_tum_rgbd(path: Path, **options: Any) -> Sequence:
    opts = parse_options(TumRgbdOptions, options, FORMAT)
    t, names = read_image_list(path / opts.list_file)
    check_timestamps(t, path / opts.list_file)
    files = [path / n for n in names]
    cal = resolve_calibration(opts.calibration) or public_calibration(path.name)
    if cal is None:
        w, h = image_size(files[0])
        cal = placeholder_calibration(w, h, path, fps=30.0)
    gt = None
    if (path / "groundtruth.txt").is_file():
        gt = read_tum_ground_truth(path / "groundtruth.txt")
    return Sequence(ImageListSource(path, files, t), cal, name=path.name, ground_truth=gt)
