"""The library API of ``harness run``: a typed run specification in, a stored run record out.

``execute_run(spec)`` prepares the system's input, executes it through a backend with a timeout and memory limit,
collects and scores the output, writes the run directory ``<out_root>/<system>/<dataset>/<run-id>/`` and adds a
row to ``<out_root>/runs.sqlite``. A failing system never raises: the record's status says what happened.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harness.appearance.settings import Crop
from harness.errors import validated
from harness.progress import ProgressFn
from harness.settings import runs_root


class InputOptions(BaseModel):
    """How the dataset is cut and transformed before the system sees it (applied in this order)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    skip: int = Field(0, ge=0, description="Drop this many frames at the start.")
    start_s: float | None = Field(None, description="Keep frames from this time (seconds from the first frame).")
    end_s: float | None = Field(None, description="Keep frames up to this time (seconds from the first frame).")
    fps: float | None = Field(None, gt=0, description="Resample to this frame rate (Hz); None keeps every frame.")
    head: int | None = Field(None, gt=0, description="Keep at most this many frames.")
    crop: Crop = Field(Crop.none, description="Crop every image: none, top-half or bottom-half.")
    resize: tuple[int, int] | None = Field(None, description="Resize every image to (width, height) pixels.")
    camera: str | None = Field(None, description="Camera of a multi-camera dataset (see `harness dataset info`); "
                               "None reads its default camera.")
    rectify: bool = Field(False, description="Undistort every image to a pinhole camera with the same intrinsics "
                          "(a fisheye for a system without a fisheye model).")

    @field_validator("resize")
    @classmethod
    def _positive_size(cls, value: tuple[int, int] | None) -> tuple[int, int] | None:
        if value is not None and not all(0 < v <= 32768 for v in value):
            raise ValueError(f"resize to {value[0]}x{value[1]} pixels is impossible: expected (width, height), each "
                             "a whole number of pixels from 1 to 32768, e.g. input.resize=[640,480]")
        return value


class RunSpec(BaseModel):
    """Everything that defines one run. ``params`` are the system's own parameters (validated by its runner)."""

    model_config = ConfigDict(extra="forbid")

    system: str = Field(description="Registered system name, e.g. 'orbslam3'.")
    dataset: str = Field(description="Catalog name (e.g. 'synthetic_trail') or a dataset directory.")
    params: dict[str, Any] = Field(default_factory=dict, description="System parameters (see `harness systems`).")
    input: InputOptions = Field(default_factory=InputOptions, description="Cut/transform of the dataset.")
    backend: Literal["local", "docker"] = Field("local", description="Where the system runs.")
    timeout_s: float = Field(3600.0, gt=0, description="Wall-clock limit of the system process, seconds.")
    memory_limit_mb: int = Field(8192, gt=0, description="Resident memory limit of the system process, MiB.")
    cpus: float | None = Field(None, gt=0, description="CPU limit (docker) / thread hint (local).")
    repeat: int = Field(0, ge=0, description="Repetition index (results vary run to run: threads, RANSAC).")
    out_root: Path = Field(default_factory=runs_root, description="Output root holding runs and runs.sqlite.")
    vocab: Path | None = Field(None, description="ORB vocabulary (DBoW2 text) for ORB-based systems.")
    appearance: bool = Field(True, description="Join the dataset's appearance statistics into frames.csv.")
    rerun: bool = Field(False, description="Write recording.rrd (Rerun) into the run directory.")
    lost_below: float = Field(
        0.5, ge=0, le=1, description="Status 'lost' when the tracked fraction of frames is below this."
    )
    keep_input: bool = Field(False, description="Keep the materialised input images in the run's work/ dir.")

    @field_validator("system")
    @classmethod
    def _system_case(cls, value: str) -> str:
        from harness.run.systems import normalise_system

        return normalise_system(value)

    @field_validator("out_root", "vocab")
    @classmethod
    def _absolute(cls, value: Path | None) -> Path | None:
        return None if value is None else Path(value).expanduser().resolve()

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path | None = None) -> RunSpec:
        """Validate, turning a pydantic error into a :class:`ConfigError` naming the field."""
        return validated(cls, data, file=source)

    def params_hash(self) -> str:
        """sha256 (16 hex) of the canonical JSON of params and input options."""
        # options added later are left out while unset, so that the hashes of earlier runs stay the same
        later = {k for k in ("camera", "rectify") if getattr(self.input, k) == InputOptions.model_fields[k].default}
        inp = self.input.model_dump(mode="json", exclude=later)
        blob = json.dumps({"params": self.params, "input": inp}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def key(self, version: str | None = None) -> str:
        """Idempotency key (sha256, 24 hex): system, system version, dataset, parameter hash, vocabulary, backend,
        repeat. ``version`` defaults to the registered runner's version on the spec's backend."""
        if version is None:
            from harness.run.systems import get_runner

            version = get_runner(self.system).version(self.backend)
        parts = {
            "system": self.system,
            "version": version,
            "dataset": self.dataset,
            "params": self.params_hash(),
            "vocab": str(self.vocab) if self.vocab else None,
            "backend": self.backend,
            "repeat": self.repeat,
        }
        return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:24]


def default_backend(system: str) -> Literal["local", "docker"]:
    """The backend a system runs on unless told otherwise: its runner's first (docker for the classic systems)."""
    from harness.run.systems import get_runner

    first = get_runner(system).backends[0]
    return "docker" if first == "docker" else "local"


class RunRecord(BaseModel):
    """One finished run as stored in runs.sqlite and returned by :func:`execute_run`."""

    model_config = ConfigDict(extra="forbid")

    run_id: str
    key: str
    run_dir: Path
    status: str
    metrics: dict[str, Any]
    params: dict[str, Any]
    system: str
    dataset: str
    repeat: int
    version: str = "unknown"
    backend: str = "local"
    params_hash: str = ""
    created_at: float = Field(default_factory=time.time, description="Unix time the run finished.")
    vocabulary_sha256: str | None = None


def execute_run(spec: RunSpec, progress: ProgressFn | None = None) -> RunRecord:
    """Run ``spec`` once, write its run directory and store row, and return the record (never raises for a
    failing system; ``progress`` receives the generation of a synthetic dataset and the build of the default
    vocabulary when they happen, then the frames the system has processed, task ``<system> on <dataset> (repeat
    N)``; raises HarnessError for an unusable spec: unknown system/dataset, bad parameters, missing
    backend)."""
    from harness.run.execute import run_once

    return run_once(spec, progress)
