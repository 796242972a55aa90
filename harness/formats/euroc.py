"""EuRoC MAV / ASL csv files (comma-separated, ``#`` comments): the ground truth
``state_groundtruth_estimate0/data.csv`` (``t_ns, px, py, pz, qw, qx, qy, qz[, ...]``: nanoseconds, metres,
world-from-body, quaternion w first) and a camera's image index ``cam0/data.csv`` (``#timestamp [ns],filename``).

:func:`read_euroc_csv` is the one pose reader: integer nanoseconds are converted to seconds exactly (evo divides the
float by 1e9, which agrees to well under a microsecond), quaternions must be unit (small rounding is normalised),
timestamps increasing. Errors: :class:`~harness.errors.TrajectoryError` for poses,
:class:`~harness.errors.DatasetError` for an image index, naming the file.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from harness.errors import DatasetError
from harness.formats.text import check_unit_quaternions, data_lines, load_matrix
from harness.formats.times import ns_to_s
from harness.types.trajectory import Trajectory

EXPECTED = "at least 8 comma-separated values: t_ns, p xyz, q wxyz"
CAMERA_EXPECTED = "data.csv with '#timestamp [ns],filename'"


def _seconds(numbered: list[tuple[int, str]], t_ns: np.ndarray) -> np.ndarray:
    """The first column in seconds: exact when every cell is an integer (nanoseconds), else ``t_ns / 1e9``."""
    try:
        return ns_to_s(np.array([int(ln.split(",", 1)[0]) for _, ln in numbered], dtype=np.int64))
    except (ValueError, OverflowError):
        return np.asarray(t_ns, dtype=np.float64) / 1e9


def read_euroc_csv(path: str | Path, *, allow_duplicates: bool = False) -> Trajectory:
    """Read an EuRoC ASL pose csv (module docstring) as a Trajectory in seconds."""
    path = Path(path)
    numbered = data_lines(path)
    mat, lines = load_matrix(path, ",", 8, False, EXPECTED, numbered)
    check_unit_quaternions(mat[:, 4:8], lines, path)
    traj = Trajectory(_seconds(numbered, mat[:, 0]), mat[:, 1:4], mat[:, [5, 6, 7, 4]])
    return traj.validate(str(path), allow_duplicates=allow_duplicates)


def write_euroc_csv(path: str | Path, traj: Trajectory) -> None:
    """Write ``#timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z`` rows (integer nanoseconds)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ns = np.round(traj.timestamps_s * 1e9).astype(np.int64)
    q = traj.quat_xyzw
    with path.open("w", newline="") as f:
        f.write("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n")
        body = np.column_stack((traj.positions, q[:, 3], q[:, :3]))
        for stamp, row in zip(ns.tolist(), body.tolist()):
            f.write(f"{stamp}," + ",".join(repr(v) for v in row) + "\n")


def read_camera_csv(path: Path) -> tuple[np.ndarray, list[str]]:
    """A camera's ``data.csv`` (``#timestamp [ns],filename`` rows) -> (nanoseconds int64, file names)."""
    if not path.is_file():
        raise DatasetError("camera index not found", file=path, expected=CAMERA_EXPECTED)
    ns, names = [], []
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), 1):
            if not row or row[0].lstrip().startswith("#"):
                continue
            if len(row) < 2:
                raise DatasetError(f"line {lineno} has {len(row)} columns", file=path, expected="timestamp_ns,filename")
            try:
                ns.append(int(row[0].strip()))
            except ValueError:
                raise DatasetError(
                    f"line {lineno}: '{row[0]}' is not an integer",
                    file=path,
                    field="timestamp [ns]",
                    expected="nanoseconds",
                ) from None
            names.append(row[1].strip())
    if not ns:
        raise DatasetError("no frames listed", file=path)
    return np.asarray(ns, dtype=np.int64), names
