"""Trajectory files in any of the supported formats: TUM (:mod:`harness.formats.tum`), KITTI poses
(:mod:`harness.formats.kitti`) and EuRoC ASL csv (:mod:`harness.formats.euroc`); the format is given or detected
from the first data line. Errors are :class:`~harness.errors.TrajectoryError` naming the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from harness.errors import TrajectoryError
from harness.formats.euroc import read_euroc_csv
from harness.formats.kitti import read_kitti
from harness.formats.text import check_text_file
from harness.formats.tum import read_tum
from harness.types.trajectory import Trajectory

TrajectoryFormat = Literal["tum", "kitti", "euroc"]
FORMATS: tuple[str, ...] = ("tum", "kitti", "euroc")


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
                              hint="drop the times option of this file (--est-times; --ref-times of eval traj), or "
                                   "pass its format as kitti (--est-format kitti; --ref-format of eval traj)")
    if fmt == "tum":
        return read_tum(path, allow_duplicates=allow_duplicates)
    if fmt == "kitti":
        return read_kitti(path, times_path, allow_duplicates=allow_duplicates)
    if fmt == "euroc":
        return read_euroc_csv(path, allow_duplicates=allow_duplicates)
    raise TrajectoryError(f"unknown trajectory format '{fmt}'", file=path, field="format", expected=", ".join(FORMATS))
