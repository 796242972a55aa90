"""Trajectory files: TUM, KITTI (+ times file), EuRoC ASL csv, and the per-frame CSV of a run.

Conventions (identical to evo's readers): TUM rows are ``t tx ty tz qx qy qz qw`` (seconds, metres, quaternion w
last), lines starting with ``#`` are comments; KITTI rows are the first 3 rows of the 4x4 world-from-camera matrix,
row-major, with timestamps from a separate file of one time per line (or the frame index when there is none); EuRoC
rows are ``t_ns, px, py, pz, qw, qx, qy, qz[, ...]`` (nanoseconds, quaternion w first). Every reader validates the
result (finite values, strictly increasing timestamps) and raises :class:`TrajectoryError` naming the file.
"""

from __future__ import annotations

import csv
import logging
from pathlib import Path
from typing import Literal

import numpy as np

from harness.errors import TrajectoryError
from harness.traj.tracking import FrameTable
from harness.traj.trajectory import Trajectory

log = logging.getLogger(__name__)

TrajectoryFormat = Literal["tum", "kitti", "euroc"]
FORMATS: tuple[str, ...] = ("tum", "kitti", "euroc")
FRAMES_CSV_HEADER = ("index", "timestamp", "state", "segment", "n_tracked_points", "process_ms",
                     "tx", "ty", "tz", "qx", "qy", "qz", "qw")


def _load_matrix(path: Path, delimiter: str | None, n_cols: int, exact: bool, what: str) -> np.ndarray:
    if not path.is_file():
        raise TrajectoryError("file does not exist", file=path, hint="check the path")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read: {exc}", file=path) from exc
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise TrajectoryError("contains no poses", file=path, expected=what, hint="check the file is not empty")
    try:
        mat = np.loadtxt(lines, delimiter=delimiter, ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise TrajectoryError(f"cannot parse numbers: {exc}", file=path, expected=what) from exc
    if (exact and mat.shape[1] != n_cols) or mat.shape[1] < n_cols:
        raise TrajectoryError(f"rows have {mat.shape[1]} values", file=path, expected=what,
                              hint="check the format option (--ref-format / --est-format)")
    return mat


def read_tum(path: str | Path, *, allow_duplicates: bool = False) -> Trajectory:
    """Read a TUM file (``t tx ty tz qx qy qz qw`` per line, seconds, world-from-camera).

    Duplicate timestamps are kept with a warning (evo accepts them, and real files have them) unless
    ``allow_duplicates=False``; decreasing timestamps and non-finite values are always an error.
    """
    path = Path(path)
    mat = _load_matrix(path, None, 8, True, "8 values per line: timestamp tx ty tz qx qy qz qw")
    return Trajectory(mat[:, 0], mat[:, 1:4], mat[:, 4:8]).validate(str(path), allow_duplicates=allow_duplicates)


def write_tum(path: str | Path, traj: Trajectory) -> None:
    """Write ``traj`` as TUM at full precision (``%.17g``: every float64 reads back bit-identical)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mat = np.column_stack((traj.timestamps_s, traj.positions, traj.quat_xyzw))
    np.savetxt(path, mat, fmt="%.17g", delimiter=" ", header="timestamp tx ty tz qx qy qz qw")


def read_times(path: str | Path) -> np.ndarray:
    """One timestamp (seconds) per line, as in KITTI's ``times.txt``; extra columns are ignored."""
    path = Path(path)
    mat = _load_matrix(path, None, 1, False, "one timestamp in seconds per line")
    return mat[:, 0]


def read_kitti(
    path: str | Path, times_path: str | Path | None = None, *, allow_duplicates: bool = False
) -> Trajectory:
    """Read a KITTI poses file (12 values per line: rows 1-3 of the world-from-camera matrix).

    Timestamps come from ``times_path`` (one per line, same count) or are the frame indices 0, 1, 2, ...
    """
    path = Path(path)
    mat = _load_matrix(path, None, 12, True, "12 values per line: the first 3 rows of a 4x4 pose")
    if times_path is not None:
        t = read_times(times_path)
        if len(t) != len(mat):
            raise TrajectoryError(
                f"{len(t)} timestamps in {times_path} but {len(mat)} poses", file=path,
                hint="pass the times file of this sequence (one line per pose)",
            )
    else:
        t = np.arange(len(mat), dtype=np.float64)
    poses = mat.reshape(-1, 3, 4)
    if not np.isfinite(poses).all():
        i = int(np.flatnonzero(~np.isfinite(poses).all(axis=(1, 2)))[0])
        raise TrajectoryError(f"pose {i} has a non-finite value", file=path, expected="finite numbers",
                              hint="drop poses without a valid estimate before writing the file")
    return Trajectory.from_matrices(t, poses).validate(str(path), allow_duplicates=allow_duplicates)


def write_kitti(path: str | Path, traj: Trajectory, times_path: str | Path | None = None) -> None:
    """Write 12 values per line (full precision) and, if ``times_path`` is given, the timestamps beside it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, traj.matrices()[:, :3, :].reshape(-1, 12), fmt="%.17g", delimiter=" ")
    if times_path is not None:
        np.savetxt(Path(times_path), traj.timestamps_s, fmt="%.17g")


def read_euroc_csv(path: str | Path, *, allow_duplicates: bool = False) -> Trajectory:
    """Read an EuRoC ASL csv (``t_ns, px, py, pz, qw, qx, qy, qz, ...``); seconds = ns / 1e9 as in evo."""
    path = Path(path)
    mat = _load_matrix(path, ",", 8, False, "at least 8 comma-separated values: t_ns, p xyz, q wxyz")
    traj = Trajectory(mat[:, 0] / 1e9, mat[:, 1:4], mat[:, [5, 6, 7, 4]])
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


def detect_format(path: str | Path) -> TrajectoryFormat:
    """Guess the format from the first data line: commas -> euroc, 12 values -> kitti, 8 values -> tum."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError("file does not exist", file=path, hint="check the path")
    with path.open(encoding="utf-8-sig") as f:
        for line in f:
            if line.strip() and not line.lstrip().startswith("#"):
                if "," in line:
                    return "euroc"
                n = len(line.split())
                if n == 12:
                    return "kitti"
                if n == 8:
                    return "tum"
                break
    raise TrajectoryError("cannot tell the trajectory format", file=path, expected="tum, kitti or euroc",
                          hint="pass the format explicitly")


def read_trajectory(
    path: str | Path, fmt: str | None = None, times_path: str | Path | None = None, *, allow_duplicates: bool = False
) -> Trajectory:
    """Read ``path`` in ``fmt`` ('tum', 'kitti', 'euroc'; detected from the content when None)."""
    fmt = fmt or detect_format(path)
    if fmt == "tum":
        return read_tum(path, allow_duplicates=allow_duplicates)
    if fmt == "kitti":
        return read_kitti(path, times_path, allow_duplicates=allow_duplicates)
    if fmt == "euroc":
        return read_euroc_csv(path, allow_duplicates=allow_duplicates)
    raise TrajectoryError(f"unknown trajectory format '{fmt}'", file=path, field="format", expected=", ".join(FORMATS))


def read_frames_csv(path: str | Path) -> FrameTable:
    """Read the per-frame CSV of a run (``index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,
    qz,qw``; empty pose fields = no valid pose). Extra columns are ignored; a missing required column is an error."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError("file does not exist", file=path, hint="check the run directory")
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise TrajectoryError("is empty", file=path, expected="a header line " + ",".join(FRAMES_CSV_HEADER))
        header = [h.strip() for h in header]
        missing = [c for c in FRAMES_CSV_HEADER if c not in header]
        if missing:
            raise TrajectoryError(f"missing column(s) {', '.join(missing)}", file=path, field=missing[0],
                                  expected=",".join(FRAMES_CSV_HEADER))
        col = {c: header.index(c) for c in FRAMES_CSV_HEADER}
        rows = [r for r in reader if r and any(x.strip() for x in r)]
    n = len(rows)

    def column(name: str) -> list[str]:
        j = col[name]
        return [(r[j].strip() if j < len(r) else "") for r in rows]

    def numeric(name: str, dtype: type = float) -> np.ndarray:
        vals = column(name)
        try:
            return np.array([float(v) if v else np.nan for v in vals], dtype=np.float64)
        except ValueError as exc:
            raise TrajectoryError(f"non-numeric value: {exc}", file=path, field=name) from exc

    pose = np.column_stack([numeric(c) for c in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")]) if n else np.zeros((0, 7))
    index = numeric("index")
    segment = numeric("segment")
    if np.isnan(index).any():
        raise TrajectoryError("empty frame index", file=path, field="index", expected="an integer per row")
    return FrameTable(
        index=index.astype(np.int64),
        timestamps_s=numeric("timestamp"),
        state=np.array(column("state"), dtype=object),
        segment=np.where(np.isnan(segment), -1, segment).astype(np.int64),
        positions=pose[:, :3],
        quat_xyzw=pose[:, 3:],
        n_tracked_points=numeric("n_tracked_points"),
        process_ms=numeric("process_ms"),
    )


def write_frames_csv(path: str | Path, table: FrameTable) -> None:
    """Write a :class:`FrameTable` in the per-frame CSV layout (empty pose fields where there is no valid pose)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    valid = table.valid
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FRAMES_CSV_HEADER)
        for i in range(len(table)):
            pose = (
                [repr(float(v)) for v in (*table.positions[i], *table.quat_xyzw[i])] if valid[i] else [""] * 7
            )
            npts = table.n_tracked_points[i]
            pms = table.process_ms[i]
            w.writerow([int(table.index[i]), repr(float(table.timestamps_s[i])), table.state[i],
                        int(table.segment[i]), "" if np.isnan(npts) else int(npts),
                        "" if np.isnan(pms) else repr(float(pms)), *pose])
