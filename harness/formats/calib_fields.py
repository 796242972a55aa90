"""The values of a parsed calibration file: numbers, matrices (a flat list or an OpenCV/ROS mapping
``{rows, cols, data}``) and required keys, each refused with a :class:`~harness.errors.CalibrationError` naming the
file, the field and what was expected."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import CalibrationError


def numbers(value: Any, source: Path, field: str, size: int | None = None, expected: str = "") -> np.ndarray:
    """The numbers of a list, or of the ``data`` of an OpenCV/ROS mapping {rows, cols, data}, as a flat float array
    (``size`` of them when given; ``expected`` describes them in the error)."""
    data = value.get("data") if isinstance(value, dict) else value
    try:
        arr = np.asarray(data, dtype=float).ravel()
    except (TypeError, ValueError):
        raise CalibrationError("not numeric", file=source, field=field, expected=expected or "numbers") from None
    if size is not None and arr.size != size:
        raise CalibrationError(f"has {arr.size} values", file=source, field=field, expected=expected or str(size))
    return arr


def matrix(value: Any, source: Path, field: str, shape: tuple[int, int]) -> np.ndarray:
    """A matrix written either as a flat list or as an OpenCV/ROS mapping {rows, cols, data}."""
    n = shape[0] * shape[1]
    return numbers(value, source, field, n, f"{shape[0]}x{shape[1]} = {n} numbers").reshape(shape)


def require(data: dict, key: str, source: Path) -> Any:
    if key not in data:
        raise CalibrationError("missing", file=source, field=key)
    return data[key]
