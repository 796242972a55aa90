"""Stamped position files: ``t x y z [qx qy qz qw ...]`` a line (seconds, then a position whose frame and unit the
dataset states: metres, or a map projection), as FoMo's ``gt.txt`` and ROVER's prism ground truth are written; only
the time and the position are read. The table conventions are :mod:`harness.formats.text_table`'s."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.formats.text_table import numeric, read_columns


def read_stamped_positions(path: Path, expected: str = "'t x y z [qx qy qz qw]' a line (seconds, metres)"
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps in seconds (N,), positions (N,3)) of a stamped position file; ``expected`` describes the
    dataset's columns in an error (:class:`~harness.errors.DatasetError` naming the file)."""
    rows = read_columns(path, 4, expected)
    arr = numeric(rows, slice(0, 4), path, "numbers: t x y z")
    return arr[:, 0], arr[:, 1:4]
