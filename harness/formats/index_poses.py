"""Pose files by image index as FinnForest's ``GT_<seq>.txt`` is written: 12 numbers a line (the first 3 rows of a
4x4 pose, row-major; tabs, spaces or commas between them), one pose per image in image order, no timestamps. The
table conventions are :mod:`harness.formats.text_table`'s (a header row is skipped, extra columns ignored), looser
than the KITTI poses reader (:mod:`harness.formats.kitti`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.formats.text_table import numeric, read_columns


def read_index_poses(path: Path) -> np.ndarray:
    """(N,4,4) poses of the file's lines, in file order (the frame is the dataset's); DatasetError naming the
    file."""
    rows = read_columns(path, 12, "12 numbers a line (row-major 3x4 [R|t])")
    arr = numeric(rows, slice(0, 12), path, "12 numbers a line")
    m = np.tile(np.eye(4), (len(arr), 1, 1))
    m[:, :3, :] = arr.reshape(-1, 3, 4)
    return m
