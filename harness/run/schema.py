"""The schema of a run directory ``<out_root>/<system>/<dataset>/<run-id>/`` (written, read and validated by
:mod:`harness.run.folder`).

``config.yaml`` and ``metrics.json`` are described by the pydantic models below (their JSON Schema is
:func:`run_dir_schema`); ``frames.csv`` by :data:`FRAME_COLUMNS` plus the appearance statistics columns.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from harness.calibration import CalibrationSource
from harness.errors import HarnessError
from harness.formats.run_frames import FRAME_COLUMNS as FRAME_COLUMNS
from harness.formats.run_frames import FRAMES as FRAMES
from harness.formats.run_frames import TRAJECTORY as TRAJECTORY
from harness.run.contract import FrameState, RunStatus
from harness.run.legacy import upgrade_config
from harness.run.resolved import ResolvedInput

CONFIG = "config.yaml"
KEYFRAMES = "keyframes.tum"
POINTS = "points.ply"
LOG = "log.txt"
METRICS = "metrics.json"
RECORDING = "recording.rrd"
WORK = "work"

#: frames.csv state: a driver state, or not_processed for frames the system never reported (crash, timeout)
FRAME_STATES = tuple(s.value for s in FrameState) + ("not_processed",)

REQUIRED_FILES = (CONFIG, FRAMES, TRAJECTORY, LOG, METRICS)
OPTIONAL_FILES = (KEYFRAMES, POINTS, RECORDING, WORK)


class RunDirError(HarnessError):
    """A run directory does not follow the schema."""


class RunMetrics(BaseModel):
    """``metrics.json``. Fractions are of the frames fed to the system; ATE in metres; None = not computable."""

    model_config = ConfigDict(extra="forbid")

    status: RunStatus
    failure: str | None = Field(None, description="Why the status is not ok (one line).")
    calibration: CalibrationSource | None = Field(
        None, description="Where the calibration came from: supplied, dataset, template or placeholder (a guess: "
        "fx = fy = width, centred); None in runs of an older harness.")
    n_frames: int = Field(ge=0, description="Frames fed to the system.")
    n_tracked: int = Field(ge=0, description="Frames with a valid pose.")
    tracked_fraction: float = Field(ge=0, le=1)
    init_frame: int | None = Field(None, description="Position of the first tracked frame in the fed stream.")
    n_losses: int = Field(ge=0)
    longest_tracked_run: int = Field(ge=0)
    longest_tracked_fraction: float = Field(ge=0, le=1)
    n_reinits: int = Field(ge=0)
    n_relocalisations: int = Field(ge=0)
    n_segments: int = Field(ge=0)
    ate_sim3_rmse: float | None = Field(None, description="Pooled per-segment Sim(3) ATE RMSE (m), with GT.")
    ate_coverage: float | None = Field(None, description="Frames in aligned segments / frames fed, with GT.")
    ate_n_matched: int | None = None
    scale_drift_pct_per_100m: float | None = Field(None, description="Scale change per 100 m (GPS, else GT).")
    scale_drift_ci95_pct_per_100m: list[float] | None = Field(None, description="95 % interval [lo, hi].")
    scale_drift_method: str | None = Field(None, description="How the headline drift was fitted: joint.")
    scale_drift_windowed_pct_per_100m: float | None = Field(None, description="Drift of the per-window scales.")
    scale_ratio_last_first: float | None = None
    return_outbound_scale_ratio: float | None = Field(
        None, description="Out and back: the return leg's length over the outbound leg's in the estimate, relative to "
        "the ground truth's (< 1: the return appears shorter; the turn found in the ground truth).")
    return_outbound_scale_ratio_ci95: list[float] | None = None
    return_outbound_scale_ratio_gps: float | None = Field(
        None, description="The same against GPS, where the GPS can tell (harness.traj.return_leg).")
    return_outbound_scale_ratio_gps_ci95: list[float] | None = None
    scale_drift_source: str | None = None
    gps_ape_sim3_rmse: float | None = None
    n_correct: int | None = Field(None, ge=0, description="Tracked frames within the correctness bound.")
    correct_fraction: float | None = Field(
        None, ge=0, le=1, description="Correct frames / frames fed (harness.traj.correct), with GT or GPS.")
    correct_of_tracked: float | None = Field(None, ge=0, le=1, description="Correct frames / tracked frames.")
    correct_reference: str | None = Field(None, description="What judged correctness: ground_truth or gps.")
    correct_bound_m: list[float] | None = Field(None, description="The bound of each aligned segment, metres.")
    scale_drift_gt_pct_per_100m: float | None = Field(None, description="Joint scale drift against ground truth.")
    scale_drift_gt_ci95_pct_per_100m: list[float] | None = None
    scale_drift_gps_pct_per_100m: float | None = Field(None, description="Joint scale drift against GPS.")
    scale_drift_gps_ci95_pct_per_100m: list[float] | None = None
    pacing: dict[str, Any] | None = Field(
        None, description="How frames were fed: mode lockstep or realtime (with playback_speed, idle_ratio); None for "
        "an offline system.")
    cpu_s: float | None = Field(None, ge=0, description="CPU time of the system (user + system), seconds.")
    load_average: float | None = Field(None, ge=0, description="1-minute load average when the run ended.")
    runtime_s: float = Field(ge=0, description="Wall-clock time of the system process, seconds.")
    ms_per_frame_median: float | None = Field(None, description="Median of the system's own per-frame time, ms.")
    peak_rss_mb: float | None = Field(None, description="Peak resident memory of the system process, MiB.")
    exit_code: int | None = None
    signal: int | None = None
    n_keyframes: int = Field(0, ge=0)
    n_map_points: int = Field(0, ge=0)
    score_notes: list[str] = Field(default_factory=list)
    system: dict[str, Any] = Field(default_factory=dict, description="System-specific facts (e.g. COLMAP models).")


class RunInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    run_id: str
    key: str
    repeat: int
    started_utc: str
    finished_utc: str


class SystemInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    version: str
    backend: str
    image: str | None = None
    argv: list[str]
    pacing: dict[str, Any] | None = None


class DatasetInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    path: str
    input: dict[str, Any]
    n_frames: int
    duration_s: float
    fps: float | None
    ground_truth: bool
    gps: bool
    camera: str | None = None  # the camera read from a multi-camera dataset
    ground_truth_positions_only: bool = False  # a 3-DoF reference: no rotation error is scored
    materialised: bool


class HarnessInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    version: str
    git_commit: str | None
    git_dirty: bool | None


class HostInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    hostname: str
    platform: str
    python: str
    cpu_count: int | None
    memory_gb: float | None


class RunConfig(BaseModel):
    """``config.yaml``: everything resolved; ``spec`` reruns the run as is (``harness run --config``). A config
    written by an earlier version reads as the current one (:func:`harness.run.legacy.upgrade_config`)."""

    model_config = ConfigDict(extra="forbid")

    run: RunInfo
    system: SystemInfo
    params: dict[str, Any]
    dataset: DatasetInfo
    calibration: dict[str, Any]
    resolved_inputs: dict[str, ResolvedInput] = Field(
        default_factory=dict, description="The files the system read beyond its dataset, by name (the runner's).")
    limits: dict[str, Any]
    appearance: dict[str, Any] | None
    harness: HarnessInfo
    host: HostInfo
    spec: dict[str, Any]

    @model_validator(mode="before")
    @classmethod
    def _earlier_version(cls, data: Any) -> Any:
        return upgrade_config(data)


def run_dir_schema() -> dict[str, Any]:
    """A JSON Schema document for the run directory: the files, and the schemas of config.yaml and metrics.json."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "harness run directory",
        "required_files": list(REQUIRED_FILES),
        "optional_files": list(OPTIONAL_FILES),
        "files": {
            CONFIG: RunConfig.model_json_schema(),
            METRICS: RunMetrics.model_json_schema(),
            FRAMES: {
                "type": "csv",
                "leading_columns": list(FRAME_COLUMNS),
                "state": list(FRAME_STATES),
                "then": "the appearance statistics (harness.appearance.STATISTICS) when the run joined them",
            },
            TRAJECTORY: "TUM: t tx ty tz qx qy qz qw, world-from-camera, every frame with a valid pose",
            KEYFRAMES: "TUM keyframe poses, when the system reports them",
            POINTS: "PLY map points x y z [red green blue]",
        },
    }
