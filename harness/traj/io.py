"""Trajectory files: KITTI (+ times file), EuRoC ASL csv, and the format dispatch over them and TUM
(:mod:`harness.formats.tum`).

Conventions (identical to evo's readers): lines starting with ``#`` are comments; KITTI rows are the first 3 rows
of the 4x4 world-from-camera matrix, row-major, with timestamps from a separate times file
(:mod:`harness.formats.times`; the frame index when there is none); EuRoC rows are
``t_ns, px, py, pz, qw, qx, qy, qz[, ...]`` (nanoseconds, quaternion w first). Every reader validates the result
(finite values, strictly increasing timestamps) and raises :class:`TrajectoryError` naming the file.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Literal

import numpy as np

from harness.errors import HarnessError, TrajectoryError
from harness.formats.text import check_text_file, check_unit_quaternions, load_matrix
from harness.formats.times import read_times, write_times
from harness.formats.tum import read_tum
from harness.traj.trajectory import Trajectory

log = logging.getLogger(__name__)

TrajectoryFormat = Literal["tum", "kitti", "euroc"]
FORMATS: tuple[str, ...] = ("tum", "kitti", "euroc")
ROTATION_TOL = 1e-3  # max |R R^T - I| beyond this is refused (KITTI's 7 significant digits give about 1e-6)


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


def read_kitti(
    path: str | Path, times_path: str | Path | None = None, *, allow_duplicates: bool = False
) -> Trajectory:
    """Read a KITTI poses file (12 values per line: rows 1-3 of the world-from-camera matrix).

    Timestamps come from ``times_path`` (one per line, same count) or are the frame indices 0, 1, 2, ...
    """
    path = Path(path)
    mat, lines = load_matrix(path, None, 12, True, "12 values per line: the first 3 rows of a 4x4 pose")
    if times_path is not None:
        try:
            t = read_times(times_path, increasing=False)
        except HarnessError as exc:
            raise TrajectoryError(exc.message, file=times_path, field=exc.field, expected=exc.expected) from None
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
        write_times(times_path, traj.timestamps_s, fmt="%.17g")


def read_euroc_csv(path: str | Path, *, allow_duplicates: bool = False) -> Trajectory:
    """Read an EuRoC ASL csv (``t_ns, px, py, pz, qw, qx, qy, qz, ...``); seconds = ns / 1e9 as in evo."""
    path = Path(path)
    mat, lines = load_matrix(path, ",", 8, False, "at least 8 comma-separated values: t_ns, p xyz, q wxyz")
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
    check_text_file(path)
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
