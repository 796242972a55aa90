"""The driver output contract's per-frame file (``driver_frames.csv``), numpy only at import time: system child
processes import it, so it stays light (no pydantic, no scipy). See :mod:`harness.run.contract` for the contract.

Header :data:`DRIVER_HEADER`; pose world-from-camera (metres, quaternion xyzw), empty pose fields when the frame
has no valid pose; ``state`` one of :class:`FrameState`; ``segment`` increments at every reset / new map. The file is
flushed after every frame, so a crash leaves at most its last line cut short.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from harness.types.frames import FrameTable

DRIVER_FRAMES = "driver_frames.csv"
KEYFRAMES = "keyframes.tum"
POINTS = "points.ply"
DRIVER_COLUMNS = (
    "index",
    "timestamp",
    "state",
    "segment",
    "n_tracked_points",
    "process_ms",
    "tx",
    "ty",
    "tz",
    "qx",
    "qy",
    "qz",
    "qw",
)
DRIVER_HEADER = ",".join(DRIVER_COLUMNS)
QUAT_NORM_TOL = 1e-3  # a pose quaternion whose |norm - 1| is beyond this is refused


class FrameState(str, Enum):
    """Per-frame tracking state in ``driver_frames.csv``."""

    not_initialised = "not_initialised"
    ok = "ok"
    recently_lost = "recently_lost"
    lost = "lost"


def quat_xyzw_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a 3x3 rotation matrix (Shepperd's method; numpy only, so that
    driver processes need not import scipy)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array([0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s])
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = np.array([(r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = np.array([(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def matrix_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (x, y, z, w), normalised first (numpy only)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass(frozen=True)
class FrameRecord:
    """One processed frame: source ``index``, ``timestamp_s``, ``state``, ``pose_world_from_cam`` (4x4, metres)
    or None when the frame has no valid pose, ``n_tracked_points``, ``process_ms`` (the system's own time for this
    frame, milliseconds; NaN if unknown) and ``segment`` (map id, incremented at every reset / new map)."""

    index: int
    timestamp_s: float
    state: FrameState
    pose_world_from_cam: np.ndarray | None
    n_tracked_points: int
    process_ms: float
    segment: int = 0

    @property
    def tracked(self) -> bool:
        return self.state is FrameState.ok and self.pose_world_from_cam is not None


class DriverFramesWriter:
    """Appends rows to ``driver_frames.csv``, flushed after every frame."""

    def __init__(self, path: Path):
        self._fh = open(path, "w", buffering=1)  # noqa: SIM115 - held for the writer's life, closed by close()
        self._fh.write(DRIVER_HEADER + "\n")
        self._fh.flush()

    def write(
        self,
        index: int,
        timestamp_s: float,
        state: FrameState | str,
        segment: int,
        n_tracked_points: int,
        process_ms: float,
        pose_world_from_cam: np.ndarray | None,
    ) -> None:
        """One frame; ``pose_world_from_cam`` a 4x4 (metres) or None (no valid pose)."""
        position = quat = None
        if pose_world_from_cam is not None and np.all(np.isfinite(pose_world_from_cam)):
            m = np.asarray(pose_world_from_cam, dtype=float)
            position, quat = m[:3, 3], quat_xyzw_from_matrix(m[:3, :3])
        self.write_row(index, timestamp_s, state, segment, n_tracked_points, process_ms, position, quat)

    def write_row(
        self,
        index: int,
        timestamp_s: float,
        state: FrameState | str,
        segment: int,
        n_tracked_points: float,
        process_ms: float,
        position: np.ndarray | None,
        quat_xyzw: np.ndarray | None,
    ) -> None:
        """One frame from its position (3,) and quaternion xyzw (4,); None or a non-finite value: no valid pose.
        A NaN ``n_tracked_points`` (unknown) is written as an empty cell."""
        state = FrameState(state).value
        pose_txt = ",,,,,,"
        if position is not None and quat_xyzw is not None:
            vals = (*np.asarray(position, dtype=float), *np.asarray(quat_xyzw, dtype=float))
            if all(math.isfinite(v) for v in vals):
                pose_txt = ",".join(f"{v:.9g}" for v in vals)
        npts = "" if isinstance(n_tracked_points, float) and math.isnan(n_tracked_points) else int(n_tracked_points)
        self._fh.write(f"{index},{timestamp_s:.9f},{state},{segment},{npts},{process_ms:.3f},{pose_txt}\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> DriverFramesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_frames_table(path: Path, table: FrameTable) -> Path:
    """Write a whole :class:`~harness.types.frames.FrameTable` as ``driver_frames.csv`` (empty pose fields where
    there is no valid pose, an empty ``n_tracked_points`` where it is NaN)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    valid = table.valid
    with DriverFramesWriter(path) as w:
        for i in range(len(table)):
            w.write_row(int(table.index[i]), float(table.timestamps_s[i]), str(table.state[i]), int(table.segment[i]),
                        float(table.n_tracked_points[i]), float(table.process_ms[i]),
                        table.positions[i] if valid[i] else None, table.quat_xyzw[i] if valid[i] else None)
    return path


def _float_or_nan(text: str) -> float:
    return float(text) if text.strip() else math.nan


def read_driver_frames(path: Path, *, whole: bool = False) -> list[FrameRecord]:
    """Parse ``driver_frames.csv`` (quaternions normalised; ``n_tracked_points`` 0 when empty). A truncated last
    line (the system died mid-write) is dropped, unless ``whole`` (a file that must be complete: a line without its
    newline is read, and one cut short is an error); any other malformed row raises
    :class:`~harness.errors.BadOutputError` naming the line."""
    from harness.errors import BadOutputError

    path = Path(path)
    if not path.is_file():
        raise BadOutputError("the system wrote no per-frame output", file=path, expected=DRIVER_HEADER)
    lines = path.read_text(errors="replace").split("\n")
    if not lines or lines[0].strip() != DRIVER_HEADER:
        raise BadOutputError("wrong header", file=path, field="header", expected=DRIVER_HEADER)
    states = {s.value: s for s in FrameState}
    records: list[FrameRecord] = []
    # the last piece is empty after a final newline, or a row cut short by a crash: drop it unless whole
    for lineno, line in enumerate(lines[1:] if whole else lines[1:-1], 2):
        if not line.strip():
            continue
        cols = line.split(",")
        if len(cols) != len(DRIVER_COLUMNS):
            raise BadOutputError(f"line {lineno}: {len(cols)} columns", file=path,
                                 expected=f"{len(DRIVER_COLUMNS)}: {DRIVER_HEADER}")
        try:
            state = states[cols[2].strip()]
        except KeyError:
            raise BadOutputError(f"line {lineno}: unknown state '{cols[2]}'", file=path, field="state",
                                 expected=", ".join(states)) from None
        try:
            index, t, seg = int(cols[0]), float(cols[1]), int(cols[3])
            n_pts = int(float(cols[4])) if cols[4].strip() else 0
            ms = _float_or_nan(cols[5])
            pose_vals = [_float_or_nan(c) for c in cols[6:]]
        except ValueError as exc:
            raise BadOutputError(f"line {lineno}: {exc}", file=path) from None
        pose = None
        if not all(math.isnan(v) for v in pose_vals):
            arr = np.asarray(pose_vals)
            if not np.all(np.isfinite(arr)) or abs(np.linalg.norm(arr[3:]) - 1.0) > QUAT_NORM_TOL:
                raise BadOutputError(f"line {lineno}: invalid pose {pose_vals}", file=path,
                                     expected="finite tx..qw with a unit quaternion")
            pose = np.eye(4)
            pose[:3, :3] = matrix_from_quat_xyzw(arr[3:])
            pose[:3, 3] = arr[:3]
        records.append(FrameRecord(index, t, state, pose, n_pts, ms, seg))
    for a, b in zip(records, records[1:]):
        if b.timestamp_s <= a.timestamp_s:
            raise BadOutputError(
                f"timestamps not increasing at frame {b.index} ({a.timestamp_s} then {b.timestamp_s})", file=path
            )
    return records


def frames_table(records: list[FrameRecord]) -> FrameTable:
    """The records as a :class:`~harness.types.frames.FrameTable` (NaN pose where there is none)."""
    from harness.types.frames import FrameTable

    n = len(records)
    pose = np.full((n, 7), np.nan)
    for i, r in enumerate(records):
        if r.pose_world_from_cam is not None:
            pose[i, :3] = r.pose_world_from_cam[:3, 3]
            pose[i, 3:] = quat_xyzw_from_matrix(r.pose_world_from_cam[:3, :3])
    return FrameTable(
        index=np.array([r.index for r in records], dtype=np.int64),
        timestamps_s=np.array([r.timestamp_s for r in records], dtype=np.float64),
        state=np.array([r.state.value for r in records], dtype=object),
        segment=np.array([r.segment for r in records], dtype=np.int64),
        positions=pose[:, :3],
        quat_xyzw=pose[:, 3:],
        n_tracked_points=np.array([r.n_tracked_points for r in records], dtype=np.float64),
        process_ms=np.array([r.process_ms for r in records], dtype=np.float64),
    )


def read_frames_table(path: Path) -> FrameTable:
    """:func:`read_driver_frames` of a whole file as a :class:`~harness.types.frames.FrameTable`, for scoring a
    driver's file: errors are :class:`~harness.errors.TrajectoryError` (a binary file is refused before parsing)."""
    from harness.errors import BadOutputError, TrajectoryError
    from harness.formats.text import check_text_file

    path = Path(path)
    check_text_file(path, expected=DRIVER_HEADER)
    try:
        return frames_table(read_driver_frames(path, whole=True))
    except BadOutputError as exc:
        raise TrajectoryError(exc.message, file=path, field=exc.field, expected=exc.expected) from None

