"""A run directory's ``frames.csv``: one row per frame fed to the system, the leading columns
:data:`FRAME_COLUMNS` (``index,timestamp,state,pose_valid,n_tracked_points,process_ms,segment``)
then one column per appearance statistic, empty cells where a value is unknown. The poses are not in it: they are
the run's ``trajectory.tum`` (world-from-camera), joined back by timestamp when reading.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.text import check_row_lengths
from harness.formats.tum import read_tum
from harness.types.frames import FrameTable
from harness.types.timestamps import matching_time_indices
from harness.types.trajectory import Trajectory

FRAMES = "frames.csv"
TRAJECTORY = "trajectory.tum"
FRAME_COLUMNS = ("index", "timestamp", "state", "pose_valid", "n_tracked_points", "process_ms", "segment")
#: columns that are not appearance statistics (the leading ones, and pose columns of hand-made files)
NOT_STATISTICS = frozenset(FRAME_COLUMNS) | {"tx", "ty", "tz", "qx", "qy", "qz", "qw"}
POSE_MATCH_S = 1e-4  # a trajectory.tum pose belongs to the frame whose timestamp is this close (seconds)


def _cell(v: float) -> str:
    return "" if math.isnan(v) else f"{v:.6g}"


def write_run_frames(path: Path, frames: FrameTable, appearance: dict[str, np.ndarray] | None) -> Path:
    """Write ``frames.csv``: the leading columns, then one column per appearance statistic (empty where unknown);
    ``pose_valid`` is :attr:`FrameTable.valid`."""
    extra = list(appearance) if appearance else []
    valid = frames.valid
    lines = [",".join(FRAME_COLUMNS + tuple(extra))]
    for i in range(len(frames.timestamps_s)):
        npts = float(frames.n_tracked_points[i])
        row = [
            str(int(frames.index[i])),
            f"{frames.timestamps_s[i]:.9f}",
            str(frames.state[i]),
            "1" if valid[i] else "0",
            "" if math.isnan(npts) else str(int(npts)),
            _cell(float(frames.process_ms[i])),
            str(int(frames.segment[i])),
        ]
        row += [_cell(float(appearance[name][i])) for name in extra] if appearance else []
        lines.append(",".join(row))
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def frame_columns(path: Path) -> tuple[list[str], dict[str, list[str]]]:
    """``frames.csv``'s header and raw string columns by name (cells stripped; blank lines skipped);
    TrajectoryError naming the line of a row cut short."""
    rows: list[list[str]] = []
    line_numbers: list[int] = []
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        for row in reader:
            if row or not rows:
                rows.append(row)
                line_numbers.append(reader.line_num)
    header = [h.strip() for h in rows[0]] if rows else []
    check_row_lengths(rows, line_numbers, path)
    cols: dict[str, list[str]] = {h: [] for h in header}
    for row in rows[1:]:
        for h, cell in zip(header, row):
            cols[h].append(cell.strip())
    return header, cols


def _numeric(values: list[str]) -> np.ndarray:
    """The cells as floats (empty cells NaN); all NaN when any cell is not a number."""
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):
        try:
            out[i] = float(v) if v else np.nan
        except ValueError:
            return np.full(len(values), np.nan)
    return out


def _read_trajectory(path: Path) -> Trajectory | None:
    if not path.is_file() or not path.read_text().strip():
        return None
    try:
        return read_tum(path)
    except TrajectoryError:
        return None


def read_run_frames(run_dir: Path, *, poses: bool = True) -> FrameTable:
    """A run directory's ``frames.csv`` as a :class:`~harness.types.frames.FrameTable`: the tracking columns,
    ``reported_valid`` from ``pose_valid`` (None without the column), every other column in ``extra`` (the
    appearance statistics). With ``poses`` the positions and quaternions come from ``trajectory.tum`` by timestamp
    (within :data:`POSE_MATCH_S`), kept only where the frame's own ``pose_valid`` is 1; without, they are NaN.
    :class:`~harness.errors.TrajectoryError` when ``frames.csv`` is absent or has no timestamp or state column."""
    run_dir = Path(run_dir)
    path = run_dir / FRAMES
    if not path.is_file():
        raise TrajectoryError("frames.csv is missing", file=path)
    header, cols = frame_columns(path)
    for name in ("timestamp", "state"):
        if name not in cols:
            raise TrajectoryError(f"column '{name}' is missing", file=path, field=name)
    t = _numeric(cols["timestamp"])
    n = len(t)
    positions = np.full((n, 3), np.nan)
    quat = np.full((n, 4), np.nan)
    traj = _read_trajectory(run_dir / TRAJECTORY) if poses else None
    if traj is not None and len(traj) and n:
        i_traj, i_frame = matching_time_indices(traj.timestamps_s, t, max_diff=POSE_MATCH_S)
        positions[i_frame] = traj.positions[i_traj]
        quat[i_frame] = traj.quat_xyzw[i_traj]
    reported = _numeric(cols["pose_valid"]) == 1 if "pose_valid" in cols else None
    if reported is not None:  # trust the frame's own flag over a stray timestamp match
        positions[~reported] = np.nan
        quat[~reported] = np.nan
    segment = _numeric(cols.get("segment", [""] * n))
    index = _numeric(cols.get("index", [str(i) for i in range(n)]))
    return FrameTable(
        index=np.nan_to_num(index, nan=-1).astype(np.int64),
        timestamps_s=t,
        state=np.array(cols["state"], dtype=object),
        segment=np.where(np.isnan(segment), -1, segment).astype(np.int64),
        positions=positions,
        quat_xyzw=quat,
        n_tracked_points=_numeric(cols.get("n_tracked_points", [""] * n)),
        process_ms=_numeric(cols.get("process_ms", [""] * n)),
        reported_valid=reported,
        extra={name: _numeric(cols[name]) for name in header if name not in NOT_STATISTICS},
    )
