"""KITTI odometry poses (``poses/NN.txt``): 12 values a line, the first 3 rows of the 4x4 world-from-camera matrix,
row-major (metres); lines starting with ``#`` are comments (evo's conventions). The file has no timestamps: they
come from a times file (:mod:`harness.formats.times`), or are the frame indices 0, 1, 2, ... when there is none.

:func:`read_kitti` is the one reader: finite values, rotation blocks that are rotations (KITTI's 7 significant
digits are projected onto SO(3)), strictly increasing timestamps. Errors are :class:`~harness.errors.TrajectoryError`
naming the file; callers that report another class convert it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import HarnessError, TrajectoryError
from harness.formats.text import load_matrix
from harness.formats.times import read_times, write_times
from harness.types.trajectory import Trajectory

EXPECTED = "12 values per line: the first 3 rows of a 4x4 pose"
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


def read_kitti(
    path: str | Path, times_path: str | Path | None = None, *, allow_duplicates: bool = False
) -> Trajectory:
    """Read a KITTI poses file (module docstring). Timestamps come from ``times_path`` (one per line, same count)
    or are the frame indices 0, 1, 2, ..."""
    path = Path(path)
    mat, lines = load_matrix(path, None, 12, True, EXPECTED)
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
