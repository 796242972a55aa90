"""The runner framework: what every system adapter implements and what every backend executes.

A run has three steps. :meth:`Runner.prepare` writes the system's native input (canonical image dir, settings
file) into a work directory and returns an :class:`ExecRequest`; a :class:`Backend` (``local`` child process or
``docker`` container) executes it and returns an :class:`ExecOutcome`; :meth:`Runner.collect` parses what the
system wrote into one :class:`SystemOutput`.

Driver output contract (shared by the python child of ``orbslam3`` and the C++ drivers of the container systems),
written INSIDE the work directory by the system process and flushed after every frame so that a crash keeps
everything up to the crash:

- ``driver_frames.csv``: header ``index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,qz,qw``;
  pose world-from-camera (metres, quaternion xyzw), empty pose fields when the frame has no valid pose; ``state``
  one of ``not_initialised, ok, recently_lost, lost``; ``segment`` increments at every reset / new map.
- ``keyframes.tum``: keyframe poses world-from-camera, TUM format (``t tx ty tz qx qy qz qw``).
- ``points.ply``: map points, ASCII or binary PLY with ``x y z [red green blue]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from harness.errors import RunnerError, validated
from harness.traj.trajectory import Trajectory
from runners.driver_io import (  # noqa: F401 - re-exported: the contract's names live here for adapters
    DRIVER_COLUMNS,
    DRIVER_FRAMES,
    DRIVER_HEADER,
    KEYFRAMES,
    POINTS,
    DriverFramesWriter,
    FrameState,
    quat_xyzw_from_matrix,
    write_tum,
)

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence


class RunStatus(str, Enum):
    """The one status every run ends with."""

    ok = "ok"
    not_initialised = "not_initialised"  # the system never produced a tracked frame
    lost = "lost"  # tracked fraction below the run's threshold
    crashed = "crashed"  # killed by a signal or non-zero exit code
    timeout = "timeout"  # wall-clock limit reached, process group killed
    oom = "oom"  # memory limit reached (allocation failure or watchdog kill)
    bad_output = "bad_output"  # the system exited but its output is missing or malformed


class BadOutputError(RunnerError):
    """The system's output files are missing or malformed (the run's status becomes ``bad_output``)."""


@dataclass
class ExecRequest:
    """What a backend executes. Paths in ``argv`` are HOST absolute paths: the docker backend bind-mounts every
    ``ro_paths`` entry read-only and ``workdir`` read-write at the same absolute path inside the container, so
    ``argv`` is identical for both backends. The process's working directory is ``workdir``."""

    argv: list[str]
    workdir: Path
    ro_paths: list[Path] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)
    image: str | None = None
    timeout_s: float = 3600.0
    memory_limit_mb: int = 8192
    cpus: float | None = None


@dataclass
class ExecOutcome:
    """How the process ended. ``signal`` is the terminating signal number (None for a normal exit); ``timed_out``
    and ``oom`` are set by the backend when it killed the process for that reason (``oom`` also for a detected
    allocation failure); ``wall_s`` seconds; ``peak_rss_mb`` the peak resident memory in MiB where measured."""

    exit_code: int | None
    signal: int | None
    timed_out: bool
    oom: bool
    wall_s: float
    peak_rss_mb: float | None
    stdout_path: Path
    stderr_path: Path


@runtime_checkable
class Backend(Protocol):
    """Executes an :class:`ExecRequest`. ``execute`` never raises for a failing system (the outcome records it);
    it raises :class:`RunnerError` / ``DockerError`` only when the backend itself is unusable."""

    name: str

    def execute(self, req: ExecRequest) -> ExecOutcome: ...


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


@dataclass
class SystemOutput:
    """Everything a system produced, in one form for every system.

    ``frames`` one record per frame the system reported (time order); ``keyframes`` world-from-camera keyframe
    poses or None; ``points`` (N,3) float64 map points in metres (world frame of the estimate) or None;
    ``colours`` (N,3) uint8 RGB or None; ``notes`` free-form facts for config/metrics (e.g. registered fraction,
    number of sub-models).
    """

    frames: list[FrameRecord]
    keyframes: Trajectory | None = None
    points: np.ndarray | None = None
    colours: np.ndarray | None = None
    notes: dict[str, object] = field(default_factory=dict)

    @property
    def n_tracked(self) -> int:
        return sum(1 for f in self.frames if f.tracked)

    def trajectory(self) -> Trajectory:
        """Every frame with a valid pose (world-from-camera)."""
        valid = [f for f in self.frames if f.pose_world_from_cam is not None]
        if not valid:
            return Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
        return Trajectory.from_matrices(
            np.array([f.timestamp_s for f in valid]), np.stack([f.pose_world_from_cam for f in valid])
        )


class OrbParams(BaseModel):
    """The ORB extractor parameters and vocabulary shared by ORB-SLAM2 and ORB-SLAM3 (defaults: their monocular
    examples)."""

    model_config = ConfigDict(extra="forbid")

    n_features: int = Field(1000, ge=100, le=20000, description="ORBextractor.nFeatures: ORB features per image.")
    scale_factor: float = Field(1.2, gt=1.0, le=2.0, description="ORBextractor.scaleFactor between pyramid levels.")
    n_levels: int = Field(8, ge=1, le=16, description="ORBextractor.nLevels: pyramid levels.")
    ini_th_fast: int = Field(20, ge=1, le=255, description="ORBextractor.iniThFAST: initial FAST threshold.")
    min_th_fast: int = Field(7, ge=1, le=255, description="ORBextractor.minThFAST: FAST threshold fallback.")
    vocab: Path | None = Field(
        None, description="DBoW2 text vocabulary (e.g. the official ORBvoc.txt); None uses the harness default."
    )
    playback_speed: float = Field(
        1.0, ge=0, le=100,
        description="Feed frames at this multiple of their real rate (1 = real time, as ORB-SLAM's examples do, so "
        "the mapping threads keep up); 0 feeds them as fast as tracking returns.",
    )
    idle_ratio: float = Field(
        1.0, ge=0, le=20,
        description="After each frame also wait at least this multiple of its tracking time, so local mapping gets "
        "CPU even when tracking is slower than real time (measured on 2 cores: with 0, i.e. pure real-time "
        "playback, ORB-SLAM3 lost synthetic_trail in 2 of 3 runs; with 1 it tracked 99.3 % in 3 of 3).",
    )

    def orb_settings(self) -> dict[str, float | int]:
        """The ``ORBextractor.*`` keys of the systems' settings files."""
        return {
            "nFeatures": self.n_features,
            "scaleFactor": self.scale_factor,
            "nLevels": self.n_levels,
            "iniThFAST": self.ini_th_fast,
            "minThFAST": self.min_th_fast,
        }


class OrbVocabularyMixin:
    """For runners whose parameters are :class:`OrbParams` (ORB-SLAM2, ORB-SLAM3): which DBoW2 vocabulary a run
    uses, recorded (path and sha256) in its config.yaml."""

    def vocabulary(self, params: OrbParams) -> Path:
        """params.vocab (e.g. the official ORBvoc.txt), else the harness default (built once on first use)."""
        from harness.vocab import resolve_vocabulary

        return resolve_vocabulary(params.vocab)

    def resolved_inputs(self, params: BaseModel) -> dict[str, object]:
        from harness.vocab import vocabulary_info

        assert isinstance(params, OrbParams)
        return {"vocabulary": vocabulary_info(self.vocabulary(params))}


def image_tag(system: str) -> str:
    """The default image tag of a system (what ``harness build --system S`` makes)."""
    from harness import __version__

    return f"forest-slam/{system}:{__version__}"


class Runner(ABC):
    """One SLAM system. Subclasses set the class variables and implement :meth:`prepare` (and :meth:`collect` when
    the system does not follow the driver output contract)."""

    name: ClassVar[str]
    Params: ClassVar[type[BaseModel]]  # extra="forbid", every field documented with its default
    backends: ClassVar[tuple[str, ...]] = ("local",)
    docker_image: ClassVar[str | None] = None
    description: ClassVar[str] = ""

    def version(self) -> str:
        """The system's version string (package version, image tag or binary version)."""
        return "unknown"

    def parse_params(self, values: dict | BaseModel | None) -> BaseModel:
        """Validate parameters; unknown keys or wrong types raise :class:`ConfigError` naming the field."""
        if isinstance(values, self.Params):
            return values
        valid = ", ".join(self.Params.model_fields)
        return validated(self.Params, dict(values or {}), prefix=f"{self.name}: ", expected=f"parameters among: {valid}")

    def unavailable_reason(self, backend: str = "local") -> str | None:
        """None when the system can run on ``backend`` here, else a one-line reason (missing wheel, binary, image)."""
        if backend not in self.backends:
            return f"{self.name} has no '{backend}' backend (available: {', '.join(self.backends)})"
        if backend == "docker":
            return self.docker_unavailable_reason()
        return None

    def docker_unavailable_reason(self) -> str | None:
        """None when the engine answers and this system's image is built, else how to get there."""
        from harness.docker_engine import engine_available, image_present

        engine = engine_available()
        if engine is not None:
            return engine
        if not image_present(self.docker_image or ""):
            return (f"image {self.docker_image} is not built: run `harness build --system {self.name}` (add "
                    "`--source PATH` to build from a local upstream source tree)")
        return None

    def resolved_inputs(self, params: BaseModel) -> dict[str, object]:
        """Extra facts to record in the run's config.yaml (e.g. which vocabulary file and its sha256)."""
        return {}

    @abstractmethod
    def prepare(self, seq: Sequence, params: BaseModel, workdir: Path) -> ExecRequest:
        """Write the native input and settings into ``workdir`` and return what to execute."""

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        """Parse the driver output contract files in ``workdir``; raise :class:`BadOutputError` if they are missing
        or malformed."""
        return collect_driver_output(workdir)


# -- driver output contract: readers ------------------------------------------------------------------------------


def _float_or_nan(text: str) -> float:
    return float(text) if text.strip() else math.nan


def read_driver_frames(path: Path) -> list[FrameRecord]:
    """Parse ``driver_frames.csv``. A truncated last line (the process died mid-write) is dropped; any other
    malformed row raises :class:`BadOutputError` naming the line."""
    from scipy.spatial.transform import Rotation

    if not path.is_file():
        raise BadOutputError("the system wrote no per-frame output", file=path, expected=DRIVER_HEADER)
    text = path.read_text(errors="replace")
    lines = text.split("\n")
    if not lines or lines[0].strip() != DRIVER_HEADER:
        raise BadOutputError("wrong header", file=path, field="header", expected=DRIVER_HEADER)
    # the last piece is empty after a final newline, or a row cut short by a crash: drop it either way
    body = lines[1:-1]
    records: list[FrameRecord] = []
    states = {s.value: s for s in FrameState}
    for lineno, line in enumerate(body, 2):
        if not line.strip():
            continue
        cols = line.split(",")
        if len(cols) != len(DRIVER_COLUMNS):
            raise BadOutputError(
                f"line {lineno}: {len(cols)} columns", file=path, expected=f"{len(DRIVER_COLUMNS)}: {DRIVER_HEADER}"
            )
        try:
            state = states[cols[2].strip()]
        except KeyError:
            raise BadOutputError(
                f"line {lineno}: unknown state '{cols[2]}'", file=path, field="state", expected=", ".join(states)
            ) from None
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
            q = arr[3:]
            if not np.all(np.isfinite(arr)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
                raise BadOutputError(
                    f"line {lineno}: invalid pose {pose_vals}", file=path, expected="finite tx..qw with a unit quaternion"
                )
            pose = np.eye(4)
            pose[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
            pose[:3, 3] = arr[:3]
        records.append(FrameRecord(index, t, state, pose, n_pts, ms, seg))
    for a, b in zip(records, records[1:]):
        if b.timestamp_s <= a.timestamp_s:
            raise BadOutputError(
                f"timestamps not increasing at frame {b.index} ({a.timestamp_s} then {b.timestamp_s})", file=path
            )
    return records


def read_tum_lenient(path: Path) -> Trajectory | None:
    """A TUM file as a Trajectory, None when absent or empty; a malformed file raises :class:`BadOutputError`."""
    if not path.is_file():
        return None
    rows = []
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise BadOutputError(f"line {lineno}: not numbers", file=path, expected="t tx ty tz qx qy qz qw") from None
        if len(vals) != 8 or not all(math.isfinite(v) for v in vals):
            raise BadOutputError(f"line {lineno}: {len(vals)} values", file=path, expected="8 finite values")
        rows.append(vals)
    if not rows:
        return None
    arr = np.asarray(rows)
    order = np.argsort(arr[:, 0], kind="stable")
    arr = arr[order]
    keep = np.concatenate([[True], np.diff(arr[:, 0]) > 0])
    arr = arr[keep]
    q = arr[:, 4:8] / np.linalg.norm(arr[:, 4:8], axis=1, keepdims=True)
    return Trajectory(arr[:, 0], arr[:, 1:4], q)


def collect_driver_output(workdir: Path) -> SystemOutput:
    """Read the three driver-contract files from ``workdir`` (missing keyframes/points are allowed)."""
    from runners.ply import read_ply

    frames = read_driver_frames(workdir / DRIVER_FRAMES)
    keyframes = read_tum_lenient(workdir / KEYFRAMES)
    points = colours = None
    if (workdir / POINTS).is_file():
        try:
            points, colours = read_ply(workdir / POINTS)
        except RunnerError as exc:
            raise BadOutputError(str(exc), file=workdir / POINTS) from None
    return SystemOutput(frames=frames, keyframes=keyframes, points=points, colours=colours)


