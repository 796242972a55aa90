"""Helpers shared by the dataset layouts: option validation, ns file names, ground-truth errors as dataset errors,
placeholders."""

from __future__ import annotations

import logging
import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar, overload

import numpy as np
from pydantic import BaseModel, ConfigDict

from harness.calibration import PLACEHOLDER_NAME, Calibration
from harness.errors import DatasetError, HarnessError, TrajectoryError, validated
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.times import ns_to_s
from harness.formats.tum import read_tum
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff")
NS_NAME = re.compile(r"^\d{16,20}$")  # Unix time in nanoseconds: 19 digits until 2286

OptionsT = TypeVar("OptionsT", bound=BaseModel)


class ReaderOptions(BaseModel):
    """Base of every reader's options: unknown keys are refused."""

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    calibration: Path | Calibration | None = None
    """Calibration YAML (our schema) or object overriding the one the dataset provides."""


def parse_options(model: type[OptionsT], options: dict[str, Any], fmt: str) -> OptionsT:
    """Validate reader options; an unknown or mistyped option becomes a ConfigError naming it and the valid ones."""
    valid = ", ".join(sorted(model.model_fields))
    return validated(model, options, prefix=f"invalid option for format '{fmt}': ", expected=f"one of: {valid}")


@overload
def resolve_calibration(value: None) -> None: ...
@overload
def resolve_calibration(value: Path | Calibration) -> Calibration: ...
def resolve_calibration(value: Path | Calibration | None) -> Calibration | None:
    """A calibration given as itself or as the path of a calibration file (loaded); None stays None."""
    if value is None or isinstance(value, Calibration):
        return value
    return read_calibration_yaml(value)


def placeholder_calibration(width: int, height: int, source: Path, fps: float | None = None) -> Calibration:
    """A clearly marked guess (focal length = image width, centred principal point) when no calibration exists.

    It keeps appearance statistics and format conversion usable; it is flagged ``placeholder`` so that runs, the
    store, sweeps and reports say so (``calibration: placeholder``) and an experiment can refuse it.
    """
    log.warning(
        "%s: no calibration given; using a placeholder (fx = fy = width, centred): pass --calibration FILE "
        "(harness run, harness dataset prepare)", source,
    )  # fmt: skip
    return Calibration(
        name=f"{PLACEHOLDER_NAME}{source.name} (no calibration given)",
        width=width,
        height=height,
        fx=float(width),
        fy=float(width),
        cx=(width - 1) / 2.0,
        cy=(height - 1) / 2.0,
        fps=fps,
        placeholder=True,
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
    return ns_to_s(np.array([int(p.stem) for p in files], dtype=np.int64))


@contextmanager
def quiet_native_stderr() -> Iterator[None]:
    """Send what native libraries write to file descriptor 2 to /dev/null for the block (Python's own stderr
    objects are flushed first and keep working)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def as_dataset_error(exc: HarnessError, path: Path) -> DatasetError:
    """A format reader's error (its message, field, expected and hint) as a :class:`DatasetError` naming ``path``."""
    return DatasetError(exc.message, file=path, field=exc.field, expected=exc.expected, hint=exc.hint)


def read_tum_ground_truth(path: Path) -> Trajectory:
    """A dataset's TUM ground truth (:func:`harness.formats.tum.read_tum`, commas accepted, repeated timestamps
    kept as evo does), errors as :class:`DatasetError` naming the file."""
    try:
        return read_tum(path, commas=True, allow_duplicates=True)
    except TrajectoryError as exc:
        raise as_dataset_error(exc, path) from None
