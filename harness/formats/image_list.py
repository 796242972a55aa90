"""Timestamped image lists: ``timestamp path`` a line (seconds; the path relative to the list), as TUM RGB-D's
``rgb.txt`` and ROVER's ``rgb.txt`` / ``cam_left.txt`` are written. The table conventions (comments, a header row,
separators) are :mod:`harness.formats.text_table`'s. Errors are :class:`~harness.errors.DatasetError` naming the
file, the line and what was expected."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import DatasetError
from harness.formats.text_table import read_rows

EXPECTED = "'timestamp_s path' on every line"


def read_image_list(path: Path) -> tuple[np.ndarray, list[str]]:
    """(timestamps in seconds (N,), file names relative to the list) of an image list."""
    rows, line_numbers = read_rows(path, 2, EXPECTED)
    t = np.empty(len(rows), dtype=np.float64)
    for i, (row, lineno) in enumerate(zip(rows, line_numbers)):
        try:
            t[i] = float(row[0])
        except ValueError:
            raise DatasetError(f"line {lineno}: '{row[0]}' is not a timestamp", file=path, field="timestamp",
                               expected="seconds") from None
    return t, [r[1] for r in rows]
