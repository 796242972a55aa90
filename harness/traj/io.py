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


QUAT_NORM_TOL = 1e-3  # |norm - 1| beyond this is refused, not normalised silently
ROTATION_TOL = 1e-3  # max |R R^T - I| beyond this is refused (KITTI's 7 significant digits give about 1e-6)


def _check_text_file(path: Path) -> None:
    """Refuse a missing path, a directory or a binary file (an image, an archive) with a clean error."""
    if path.is_dir():
        raise TrajectoryError("is a directory, not a trajectory file", file=path,
                              expected="a text file (tum, kitti or euroc)", hint="pass the trajectory file inside it")
    if not path.is_file():
        raise TrajectoryError("file does not exist", file=path, hint="check the path")
    with path.open("rb") as f:
        head = f.read(4096)
    if b"\x00" in head or head.startswith((b"\x89PNG", b"\xff\xd8", b"PK\x03\x04", b"\x1f\x8b")):
        raise TrajectoryError("is a binary file, not a trajectory", file=path,
                              expected="a text file (tum, kitti or euroc)", hint="check the path")
    try:
        head.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not just a multi-byte character cut at the end of the block
            raise TrajectoryError(f"is not UTF-8 text (byte {exc.start})", file=path,
                                  expected="a text file (tum, kitti or euroc)") from None


def _load_matrix(path: Path, delimiter: str | None, n_cols: int, exact: bool, what: str
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The numbers of the data lines (comments and blank lines skipped) and each row's 1-based line number."""
    _check_text_file(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read: {exc}", file=path) from exc
    numbered = [(k, ln) for k, ln in enumerate(text.splitlines(), 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise TrajectoryError("contains no poses", file=path, expected=what, hint="check the file is not empty")
    lines = [ln for _, ln in numbered]
    try:
        mat = np.loadtxt(lines, delimiter=delimiter, ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise TrajectoryError(f"cannot parse numbers: {exc}", file=path, expected=what) from exc
    if (exact and mat.shape[1] != n_cols) or mat.shape[1] < n_cols:
        raise TrajectoryError(f"rows have {mat.shape[1]} values", file=path, expected=what,
                              hint="check the format option (--ref-format / --est-format)")
    return mat, np.array([k for k, _ in numbered], dtype=np.int64)


def check_unit_quaternions(quat: np.ndarray, line_numbers: np.ndarray, path: Path, tol: float = QUAT_NORM_TOL) -> None:
    """Refuse quaternions whose norm differs from 1 by more than ``tol`` (a scaled or corrupt rotation), naming the
    first bad line and the count; smaller deviations (rounding of the written digits) are normalised as evo does."""
    q = np.asarray(quat, dtype=np.float64)
    norms = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = ~(np.abs(norms - 1.0) <= tol)  # NaN counts as bad only when finite checks did not catch it first
    bad &= np.isfinite(norms)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise TrajectoryError(
            f"{int(bad.sum())} of {len(q)} quaternions are not unit (first: line {int(line_numbers[i])}, norm "
            f"{norms[i]:.6g})", file=path, field="quaternion", expected=f"|norm - 1| <= {tol:g}",
            hint="write normalised quaternions (qx qy qz qw); a scaled quaternion is not normalised silently")


def check_rotation_matrices(rot: np.ndarray, line_numbers: np.ndarray, path: Path, tol: float = ROTATION_TOL) -> None:
    """Refuse 3x3 blocks that are not rotations (max |R R^T - I| > ``tol``, or a reflection), naming the first bad
    line and the count."""
    r = np.asarray(rot, dtype=np.float64)
    err = np.abs(np.einsum("nij,nkj->nik", r, r) - np.eye(3)).max(axis=(1, 2))
    bad = (err > tol) | (np.linalg.det(r) < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "a reflection (det < 0)" if err[i] <= tol else f"not orthonormal (max |R R^T - I| = {err[i]:.3g})"
        raise TrajectoryError(
            f"{int(bad.sum())} of {len(r)} rotations are not rotation matrices (first: line {int(line_numbers[i])}, "
            f"{what})", file=path, field="rotation", expected=f"orthonormal rotations, max |R R^T - I| <= {tol:g}",
            hint="the 12 values of a line are the first 3 rows of [R|t], row-major; a scaled R is not normalised "
                 "silently")


def is_untimed(path: str | Path, fmt: str | None, times_path: str | Path | None) -> bool:
    """True when a trajectory file has no timestamps of its own: KITTI without a times file (frame indices)."""
    return times_path is None and (fmt or detect_format(path)) == "kitti"


def check_index_pairing(ref: Trajectory, ref_path: str | Path, est: Trajectory, est_path: str | Path) -> None:
    """Two trajectories without timestamps are paired by line index: refuse it unless they have as many poses."""
    if len(ref) != len(est):
        raise TrajectoryError(
            f"{len(ref)} poses in {ref_path} but {len(est)} in {est_path}, and neither has timestamps (KITTI poses are "
            "paired by line index)", file=est_path, field="poses", expected="as many poses in both files",
            hint="pass the times files (--ref-times / --est-times) so that poses are matched by time")


def read_tum(path: str | Path, *, allow_duplicates: bool = False) -> Trajectory:
    """Read a TUM file (``t tx ty tz qx qy qz qw`` per line, seconds, world-from-camera).

    Duplicate timestamps are kept with a warning (evo accepts them, and real files have them) unless
    ``allow_duplicates=False``; decreasing timestamps and non-finite values are always an error.
    """
    path = Path(path)
    mat, lines = _load_matrix(path, None, 8, True, "8 values per line: timestamp tx ty tz qx qy qz qw")
    check_unit_quaternions(mat[:, 4:8], lines, path)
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
    mat, _ = _load_matrix(path, None, 1, False, "one timestamp in seconds per line")
    return mat[:, 0]


def read_kitti(
    path: str | Path, times_path: str | Path | None = None, *, allow_duplicates: bool = False
) -> Trajectory:
    """Read a KITTI poses file (12 values per line: rows 1-3 of the world-from-camera matrix).

    Timestamps come from ``times_path`` (one per line, same count) or are the frame indices 0, 1, 2, ...
    """
    path = Path(path)
    mat, lines = _load_matrix(path, None, 12, True, "12 values per line: the first 3 rows of a 4x4 pose")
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
    check_rotation_matrices(poses[:, :, :3], lines, path)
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
    mat, lines = _load_matrix(path, ",", 8, False, "at least 8 comma-separated values: t_ns, p xyz, q wxyz")
    check_unit_quaternions(mat[:, 4:8], lines, path)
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
    _check_text_file(path)
    with path.open(encoding="utf-8-sig", errors="replace") as f:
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
    if times_path is not None and fmt != "kitti":
        raise TrajectoryError(f"a times file ({times_path}) is given for a {fmt} trajectory, which has its own "
                              "timestamps", file=path, field="times", expected="a times file only for KITTI poses",
                              hint="drop --ref-times / --est-times for this file, or pass the format kitti")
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
    if not path.is_file() and not path.is_dir():
        raise TrajectoryError("file does not exist", file=path, hint="check the run directory")
    _check_text_file(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            rows_all = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"is not a CSV text file: {exc}", file=path,
                              expected="a header line " + ",".join(FRAMES_CSV_HEADER)) from None
    reader = iter(rows_all)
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
