"""The contract between a run and a system: what every adapter in ``runners/`` implements and every backend executes.

A run has three steps. :meth:`Runner.prepare` writes the system's native input (canonical image dir, settings
file) into a work directory and returns an :class:`ExecRequest`; a :class:`Backend` (``local`` child process or
``docker`` container) executes it and returns an :class:`ExecOutcome`; :meth:`Runner.collect` parses what the
system wrote into one :class:`SystemOutput`. Adapters import this module; the core never imports an adapter (it
reaches the registry through :mod:`harness.run.systems`). What the core needs to know of a system besides its code
(image, log messages, native files, capabilities) is the runner's ``declaration``, plain data of
:mod:`harness.run.declaration`.

Driver output contract (shared by the python children of ``orbslam3``/``pycolmap``/``colmap`` and the C++ drivers
of the container systems), written INSIDE the work directory by the system process and flushed after every frame
so that a crash keeps everything up to the crash:

- ``driver_frames.csv`` (:mod:`harness.formats.driver_frames`): one row per frame, pose world-from-camera (metres,
  quaternion xyzw), ``state`` one of ``not_initialised, ok, recently_lost, lost``, ``segment`` incremented at every
  reset / new map.
- ``keyframes.tum``: keyframe poses world-from-camera, TUM format (``t tx ty tz qx qy qz qw``).
- ``points.ply``: map points, ASCII or binary PLY with ``x y z [red green blue]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Generic, Protocol, TypeVar, cast

import numpy as np
from pydantic import BaseModel

from harness.errors import BadOutputError, ConfigError, RunnerError, TrajectoryError, validated
from harness.formats.driver_frames import (
    DRIVER_FRAMES,
    KEYFRAMES,
    POINTS,
    FrameRecord,
    FrameState,
    read_driver_frames,
)
from harness.run.declaration import SystemDeclaration
from harness.types.trajectory import Trajectory

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence
    from harness.progress import ProgressFn
    from harness.run.resolved import ResolvedInput

__all__ = [
    "DRIVER_FRAMES",
    "KEYFRAMES",
    "POINTS",
    "Backend",
    "BadOutputError",
    "ExecOutcome",
    "ExecRequest",
    "FrameRecord",
    "FrameState",
    "RunStatus",
    "SYSTEM_OUTCOMES",
    "Runner",
    "SystemDeclaration",
    "SystemOutput",
    "collect_driver_output",
    "image_tag",
    "read_driver_frames",
    "read_native_tum",
]


class RunStatus(str, Enum):
    """The one status every run ends with."""

    ok = "ok"
    not_initialised = "not_initialised"  # the system never produced a tracked frame
    lost = "lost"  # tracked fraction below the run's threshold, and tracking stopped at least once
    late_init = "late_init"  # tracked fraction below the threshold, but only because it initialised late: every
    # frame from its first tracked one to the end was tracked, in one map
    diverged = "diverged"  # tracked, but most tracked poses are off the reference (harness.traj.correct)
    crashed = "crashed"  # killed by a signal or non-zero exit code
    timeout = "timeout"  # wall-clock limit reached, process group killed
    oom = "oom"  # memory limit reached (allocation failure or watchdog kill)
    bad_output = "bad_output"  # the system exited but its output is missing or malformed


#: The statuses that are outcomes of the system itself; the others are failures of the run (infrastructure, limits,
#: output).
SYSTEM_OUTCOMES: tuple[str, ...] = (RunStatus.ok.value, RunStatus.not_initialised.value, RunStatus.lost.value,
                                    RunStatus.late_init.value, RunStatus.diverged.value)


@dataclass
class ExecRequest:
    """What a backend executes. Paths in ``argv`` are HOST absolute paths: the docker backend bind-mounts every
    ``ro_paths`` entry read-only and ``workdir`` read-write and rewrites the paths in ``argv``/``env`` to where it
    mounted them, so ``argv`` is the same for both backends. The process's working directory is ``workdir``."""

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
    allocation failure); ``wall_s`` seconds; ``peak_rss_mb`` the peak resident memory in MiB where measured;
    ``cpu_s`` the CPU time (user + system, all threads) the system used, seconds, where measured."""

    exit_code: int | None
    signal: int | None
    timed_out: bool
    oom: bool
    wall_s: float
    peak_rss_mb: float | None
    stdout_path: Path
    stderr_path: Path
    cpu_s: float | None = None


class Backend(Protocol):
    """Executes an :class:`ExecRequest`. ``execute`` never raises for a failing system (the outcome records it);
    it raises :class:`RunnerError` / ``DockerError`` only when the backend itself is unusable."""

    name: str

    def execute(self, req: ExecRequest) -> ExecOutcome: ...


@dataclass
class SystemOutput:
    """Everything a system produced, in one form for every system.

    ``frames`` one record per frame the system reported (time order); ``keyframes`` world-from-camera keyframe
    poses or None; ``points`` (N,3) float64 map points in metres (world frame of the estimate) or None;
    ``colours`` (N,3) uint8 RGB or None; ``notes`` free-form facts for config/metrics (e.g. registered fraction,
    number of sub-models); ``gave_up`` why the system stopped before the last frame by its own decision (DSO ends
    its loop on ``LOST!!``, as its own example does), None when it saw every frame: the frames it never saw then
    count as not tracked instead of making the output bad.
    """

    frames: list[FrameRecord]
    keyframes: Trajectory | None = None
    points: np.ndarray | None = None
    colours: np.ndarray | None = None
    notes: dict[str, object] = field(default_factory=dict)
    gave_up: str | None = None

    @property
    def n_tracked(self) -> int:
        return sum(1 for f in self.frames if f.tracked)

    def trajectory(self) -> Trajectory:
        """Every frame with a valid pose (world-from-camera)."""
        valid = [(f.timestamp_s, f.pose_world_from_cam) for f in self.frames if f.pose_world_from_cam is not None]
        if not valid:
            return Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
        return Trajectory.from_matrices(np.array([t for t, _ in valid]), np.stack([p for _, p in valid]))


def image_tag(system: str) -> str:
    """The default image tag of a system (what ``harness build --system S`` makes)."""
    from harness import __version__

    return f"forest-slam/{system}:{__version__}"


P = TypeVar("P", bound=BaseModel)


class Runner(ABC, Generic[P]):
    """One SLAM system, generic over its parameter model ``P``.

    Subclasses set the class variables and implement :meth:`build_request` (and :meth:`collect` when the system
    does not follow the driver output contract). ``declaration`` holds the system's image, log messages, native
    files and capabilities; a runner that declares an image gets ``docker_image`` = :func:`image_tag` of its name.
    :meth:`prepare` is the one template every run goes through: validate the parameters, make the work directory,
    adapt the sequence (:meth:`adapt_sequence`), write it in the canonical layout and let the adapter write its
    settings and command line.
    """

    name: ClassVar[str]
    Params: ClassVar[type[BaseModel]]  # the model P: extra="forbid", every field documented with its default
    backends: ClassVar[tuple[str, ...]] = ("local",)
    docker_image: ClassVar[str | None] = None
    description: ClassVar[str] = ""
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.declaration.image is not None and "name" in vars(cls) and "docker_image" not in vars(cls):
            cls.docker_image = image_tag(cls.name)

    def version(self, backend: str = "local") -> str:
        """The version of the system as ``backend`` runs it: the image's pinned upstream ref for docker, the
        package or binary version (:meth:`local_version`) for local. Part of a run's key, so a local run never
        records an image's version."""
        if backend != "docker":
            return self.local_version()
        try:
            from harness.docker_engine import LABEL_REF, image_labels

            labels = image_labels(self.docker_image or "")
        except Exception:  # no engine: the version is unknown, not an error
            labels = None
        if not labels:
            return f"{self.name}-image-missing"
        return f"{self.name}-{labels.get(LABEL_REF, 'unknown')}"

    def local_version(self) -> str:
        """The version of the locally installed system (package version, binary version)."""
        return "unknown"

    def parse_params(self, values: dict | BaseModel | None) -> P:
        """Validate parameters; unknown keys or wrong types raise :class:`ConfigError` naming the field."""
        if isinstance(values, self.Params):
            return cast(P, values)
        if isinstance(values, BaseModel):
            values = values.model_dump()
        valid = ", ".join(self.Params.model_fields)
        model = validated(self.Params, dict(values or {}), prefix=f"{self.name}: ",
                          expected=f"parameters among: {valid}")
        for name, value in model.model_dump().items():  # a system fed nan or inf would crash or run meaningless
            if isinstance(value, float) and not math.isfinite(value):
                raise ConfigError(f"{self.name}: {name} = {value} is not allowed", field=name,
                                  expected="a finite number")  # fmt: skip
        return cast(P, model)

    def pacing(self, params: P) -> dict[str, Any] | None:
        """How the system is fed frames (``mode``: lockstep or realtime, with its settings), recorded in every run's
        config.yaml and metrics.json; None for a system that reads the whole sequence at once (COLMAP)."""
        return None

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

    def resolved_inputs(self, params: P, progress: ProgressFn | None = None) -> dict[str, ResolvedInput]:
        """The files the system will read beyond its dataset, by name, resolved from ``params`` (a default made on
        first use is made now, its making reported to ``progress``); recorded in the run's config.yaml
        (``resolved_inputs``) and store row. None by default."""
        return {}

    def prepare(self, seq: Sequence, params: P | dict | None, workdir: Path) -> ExecRequest:
        """Write the native input and settings into ``workdir`` and return what to execute."""
        from harness.run.inputs import materialise_canonical

        p = self.parse_params(params)
        workdir = Path(workdir).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        seq = self.adapt_sequence(seq, p)
        input_dir = materialise_canonical(seq, workdir)
        return self.build_request(seq, p, workdir, input_dir)

    def adapt_sequence(self, seq: Sequence, params: P) -> Sequence:
        """The sequence as this system must see it (e.g. cropped to a size it accepts); unchanged by default."""
        return seq

    @abstractmethod
    def build_request(self, seq: Sequence, params: P, workdir: Path, input_dir: Path) -> ExecRequest:
        """Write the system's settings into ``workdir`` (absolute, exists) for the canonical ``input_dir`` and
        return what to execute."""

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        """Parse the driver output contract files in ``workdir``; raise :class:`BadOutputError` if they are missing
        or malformed."""
        return collect_driver_output(workdir)


def _bad_output(exc: TrajectoryError, what: str | None = None) -> BadOutputError:
    message = f"{what}: {exc.message}" if what else exc.message
    return BadOutputError(message, file=exc.file, field=exc.field, expected=exc.expected)


def read_native_tum(path: Path, what: str | None = None, *, frame_id: bool = False) -> Trajectory | None:
    """A system's own TUM-like trajectory (camera-to-world): None when absent or empty, sorted, repeated times
    dropped; a malformed file raises :class:`BadOutputError` (prefixed with ``what``, e.g. the file's role)."""
    from harness.formats.tum import read_tum

    try:
        return read_tum(path, lenient=True, frame_id=frame_id)
    except TrajectoryError as exc:
        raise _bad_output(exc, what) from None


def collect_driver_output(workdir: Path) -> SystemOutput:
    """Read the three driver-contract files from ``workdir`` (missing keyframes/points are allowed)."""
    from harness.formats.ply import read_ply

    frames = read_driver_frames(workdir / DRIVER_FRAMES)
    keyframes = read_native_tum(workdir / KEYFRAMES)
    points = colours = None
    if (workdir / POINTS).is_file():
        try:
            points, colours = read_ply(workdir / POINTS)
        except RunnerError as exc:
            raise BadOutputError(str(exc), file=workdir / POINTS) from None
    return SystemOutput(frames=frames, keyframes=keyframes, points=points, colours=colours)
