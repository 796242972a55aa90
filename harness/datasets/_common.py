"""Helpers shared by the format readers: option validation, ns file names, TUM text, tolerant YAML, placeholders."""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict

from harness.calibration import Calibration
from harness.errors import CalibrationError, DatasetError, validated

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff")
NS_NAME = re.compile(r"^\d{16,20}$")  # Unix time in nanoseconds: 19 digits until 2286

O = TypeVar("O", bound=BaseModel)


class ReaderOptions(BaseModel):
    """Base of every reader's options: unknown keys are refused."""

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    calibration: Path | Calibration | None = None
    """Calibration YAML (our schema) or object overriding the one the dataset provides."""


def parse_options(model: type[O], options: dict[str, Any], fmt: str) -> O:
    """Validate reader options; an unknown or mistyped option becomes a ConfigError naming it and the valid ones."""
    valid = ", ".join(sorted(model.model_fields))
    return validated(model, options, prefix=f"invalid option for format '{fmt}': ", expected=f"one of: {valid}")


def resolve_calibration(value: Path | Calibration | None) -> Calibration | None:
    if value is None or isinstance(value, Calibration):
        return value
    return Calibration.load(value)


def placeholder_calibration(width: int, height: int, source: Path, fps: float | None = None) -> Calibration:
    """A clearly marked guess (focal length = image width, centred principal point) when no calibration exists.

    It keeps appearance statistics and format conversion usable; it is flagged ``user_supplied`` so that runners
    and reports can tell it is not a real calibration.
    """
    log.warning(
        "%s: no calibration given; using a placeholder (fx = fy = width, centred). Pass calibration=...", source
    )
    return Calibration(
        name=f"placeholder for {source.name} (no calibration given)",
        width=width,
        height=height,
        fx=float(width),
        fy=float(width),
        cx=(width - 1) / 2.0,
        cy=(height - 1) / 2.0,
        fps=fps,
        user_supplied=True,
    )


def list_images(folder: Path) -> list[Path]:
    """Image files in ``folder`` sorted by name (numeric names sort numerically)."""
    if not folder.is_dir():
        raise DatasetError("image folder not found", file=folder)
    files = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    if all(p.stem.isdigit() for p in files):
        files.sort(key=lambda p: (int(p.stem), p.name))
    else:
        files.sort(key=lambda p: p.name)
    return files


def ns_names(files: list[Path]) -> bool:
    return bool(files) and all(NS_NAME.match(p.stem) for p in files)


def timestamps_from_ns_names(files: list[Path]) -> np.ndarray:
    """Seconds from nanosecond file names, exact to the nanosecond before the float conversion."""
    ns = np.array([int(p.stem) for p in files], dtype=np.int64)
    return (ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000).astype(np.float64) * 1e-9


def ns_to_s(ns: np.ndarray) -> np.ndarray:
    ns = np.asarray(ns, dtype=np.int64)
    return (ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000).astype(np.float64) * 1e-9


def load_yaml_tolerant(path: Path) -> Any:
    """Parse YAML, including OpenCV FileStorage files (``%YAML:1.0`` directive, ``!!opencv-matrix`` tags)."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise DatasetError("file not found", file=path) from None
    text = re.sub(r"^%YAML[: ]\s*1\.\d+\s*$", "", text, count=1, flags=re.M)
    text = text.replace("!!opencv-matrix", "")
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CalibrationError(f"not valid YAML: {exc}", file=path) from None


def read_tum_arrays(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a TUM trajectory ``t tx ty tz qx qy qz qw`` into (t (N,), xyz (N,3), quat_xyzw (N,4))."""
    if not path.is_file():
        raise DatasetError("trajectory file not found", file=path)
    rows = []
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 8:
            raise DatasetError(
                f"line {lineno} has {len(parts)} columns", file=path, expected="8 columns: t tx ty tz qx qy qz qw"
            )
        try:
            rows.append([float(v) for v in parts])
        except ValueError:
            raise DatasetError(f"line {lineno} is not numeric: '{line}'", file=path) from None
    if not rows:
        raise DatasetError("no poses", file=path, expected="lines t tx ty tz qx qy qz qw")
    arr = np.asarray(rows)
    return arr[:, 0], arr[:, 1:4], arr[:, 4:8]


def read_times_file(path: Path) -> np.ndarray:
    """Timestamps in seconds from a times file, one line per image, in any of the layouts the datasets use.

    Accepted lines: ``t`` (KITTI, canonical), ``id t [exposure_ms]`` (TUM monoVO / DSO, id an integer counter) and
    ``t filename`` (TUM RGB-D lists). ``#`` comments and blank lines are ignored.
    """
    if not path.is_file():
        raise DatasetError("times file not found", file=path, expected="one timestamp in seconds per line")
    rows: list[list[str]] = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append(line.replace(",", " ").split())
    if not rows:
        raise DatasetError("times file is empty", file=path, expected="one timestamp in seconds per line")
    col = 0
    if len(rows[0]) >= 2:
        try:
            float(rows[0][1])
            second_numeric = True
        except ValueError:
            second_numeric = False
        first_is_counter = rows[0][0].isdigit() and all(r[0].isdigit() for r in rows[: min(len(rows), 5)])
        if second_numeric and first_is_counter:
            col = 1
    values = []
    for lineno, r in enumerate(rows, 1):
        try:
            values.append(float(r[col]))
        except (ValueError, IndexError):
            raise DatasetError(
                f"entry {lineno} ('{' '.join(r)}') has no timestamp in column {col + 1}",
                file=path,
                field="timestamp",
                expected="seconds",
            ) from None
    from harness.datasets.sequence import check_timestamps

    return check_timestamps(np.asarray(values), path)
