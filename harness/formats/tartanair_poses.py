"""TartanAir pose files (``pose_left.txt``, ``pose_right.txt``): ``tx ty tz qx qy qz qw`` a line, one pose per
image in image order, world-from-camera in NED axes (metres, quaternion w last); no timestamps. The table
conventions are :mod:`harness.formats.text_table`'s."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.formats.text_table import numeric, read_columns


def read_tartanair_poses(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N,3), quaternions xyzw (N,4)), NED, in file order; :class:`~harness.errors.DatasetError` naming
    the file."""
    rows = read_columns(path, 7, "'tx ty tz qx qy qz qw' a line (NED, metres)")
    arr = numeric(rows, slice(0, 7), path, "7 numbers a line")
    return arr[:, :3], arr[:, 3:7]
