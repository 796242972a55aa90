"""TUM trajectories: one pose a line, ``t tx ty tz qx qy qz qw`` (seconds, metres, world-from-camera, quaternion w
last); lines starting with ``#`` are comments.

:func:`read_tum` is the one reader. Strict (the default, evo's conventions): the file must exist and hold poses,
8 values a line, finite, unit quaternions (small rounding is normalised), timestamps increasing (duplicates only
with ``allow_duplicates``). ``lenient=True`` reads a system's native output: an absent or empty file is None, rows
are sorted by time and repeated times dropped, quaternions normalised. Errors are
:class:`~harness.errors.TrajectoryError` naming the file; callers that report another class convert it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, overload

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.text import check_unit_quaternions, data_lines, load_matrix
from harness.types.trajectory import Trajectory

COLUMNS = ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
EXPECTED = "8 values per line: timestamp tx ty tz qx qy qz qw"


@overload
def read_tum(path: str | Path, *, allow_duplicates: bool = ..., commas: bool = ..., lenient: Literal[False] = ...,
             frame_id: bool = ...) -> Trajectory: ...


@overload
def read_tum(path: str | Path, *, allow_duplicates: bool = ..., commas: bool = ..., lenient: Literal[True],
             frame_id: bool = ...) -> Trajectory | None: ...


def read_tum(path: str | Path, *, allow_duplicates: bool = False, commas: bool = False, lenient: bool = False,
             frame_id: bool = False) -> Trajectory | None:
    """Read a TUM file (module docstring). ``commas`` also accepts commas between values; ``frame_id`` accepts a
    leading frame id (9 values a line, SVO Pro), which is dropped. Strict mode keeps duplicate timestamps with a
    warning only when ``allow_duplicates`` (evo accepts them); decreasing timestamps are always an error there."""
    path = Path(path)
    if lenient:
        return _read_lenient(path, commas, frame_id)
    numbered = data_lines(path)
    if commas:
        numbered = [(k, ln.replace(",", " ")) for k, ln in numbered]
    mat, lines = load_matrix(path, None, 8, not frame_id, EXPECTED, numbered)
    if mat.shape[1] not in (8, 9):
        raise TrajectoryError(f"rows have {mat.shape[1]} values", file=path, expected=EXPECTED,
                              hint="check the format option (--est-format; --ref-format of eval traj)")
    mat = mat[:, -8:]
    check_unit_quaternions(mat[:, 4:8], lines, path)
    return Trajectory(mat[:, 0], mat[:, 1:4], mat[:, 4:8]).validate(str(path), allow_duplicates=allow_duplicates)


def _read_lenient(path: Path, commas: bool, frame_id: bool) -> Trajectory | None:
    """A system's native TUM output: None when absent or empty, sorted, repeated times dropped, normalised."""
    if not path.is_file():
        return None
    expected = "[id] t tx ty tz qx qy qz qw (8 or 9 values)" if frame_id else "8 finite values"
    rows = []
    for lineno, line in data_lines(path):
        try:
            vals = [float(v) for v in (line.replace(",", " ") if commas else line).split()]
        except ValueError:
            raise TrajectoryError(f"line {lineno}: not numbers", file=path, expected="t tx ty tz qx qy qz qw") from None
        if frame_id and len(vals) == 9:
            vals = vals[1:]
        if len(vals) != 8 or not all(math.isfinite(v) for v in vals):
            raise TrajectoryError(f"line {lineno}: {len(vals)} values", file=path, expected=expected)
        rows.append(vals)
    if not rows:
        return None
    arr = np.asarray(rows)
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    arr = arr[np.concatenate([[True], np.diff(arr[:, 0]) > 0])]
    q = arr[:, 4:8] / np.linalg.norm(arr[:, 4:8], axis=1, keepdims=True)
    return Trajectory(arr[:, 0], arr[:, 1:4], q)


def write_tum(path: str | Path, traj: Trajectory, *, header: bool = True) -> Path:
    """Write ``traj`` as TUM at full precision (``%.17g``: every float64 reads back bit-identical), with a ``#``
    column header line unless ``header=False`` (files whose lines are counted as poses: the run directory's)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mat = np.column_stack((traj.timestamps_s, traj.positions, traj.quat_xyzw)).reshape(-1, 8)
    np.savetxt(path, mat, fmt="%.17g", delimiter=" ", header=" ".join(COLUMNS) if header else "")
    return path
