"""Numeric text tables of the published datasets: one row a line, values separated by spaces, tabs, commas or
semicolons; ``#`` and ``%`` lines are comments, and a first line that is not numeric is a header. What the columns
mean is the reading format's (:mod:`harness.formats.image_list`, :mod:`harness.formats.stamped_positions`, ...).
Errors are :class:`~harness.errors.DatasetError` naming the file, the line and what was expected."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from harness.errors import DatasetError


def read_rows(path: Path, min_cols: int, expected: str) -> tuple[list[list[str]], list[int]]:
    """The data rows of a table (module docstring), each with at least ``min_cols`` values, and their 1-based line
    numbers."""
    if not path.is_file():
        raise DatasetError("file not found", file=path, expected=expected)
    rows: list[list[str]] = []
    line_numbers: list[int] = []
    for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        line = line.strip()
        if not line or line.startswith(("#", "%")):
            continue
        parts = [v for v in re.split(r"[\s,;]+", line) if v]
        if not rows and not is_float(parts[0]):
            continue  # header row
        if len(parts) < min_cols:
            raise DatasetError(f"line {lineno} has {len(parts)} columns", file=path, expected=expected)
        rows.append(parts)
        line_numbers.append(lineno)
    if not rows:
        raise DatasetError("no rows", file=path, expected=expected)
    return rows, line_numbers


def read_columns(path: Path, min_cols: int, expected: str) -> list[list[str]]:
    """The data rows of a table (:func:`read_rows` without the line numbers)."""
    return read_rows(path, min_cols, expected)[0]


def is_float(s: str) -> bool:
    """Whether ``s`` parses as a number (a header cell does not)."""
    try:
        float(s)
        return True
    except ValueError:
        return False


def numeric(rows: list[list[str]], cols: slice, path: Path, expected: str) -> np.ndarray:
    """The ``cols`` of ``rows`` as floats; DatasetError naming the file when one is not a number."""
    try:
        return np.asarray([[float(v) for v in r[cols]] for r in rows], dtype=np.float64)
    except ValueError:
        raise DatasetError("not numeric", file=path, expected=expected) from None
