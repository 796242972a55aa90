"""The data types of a run: the run specification in (:class:`RunSpec`, with its :class:`InputOptions`) and the
stored run record out (:class:`RunRecord`). Below everything else of the run core: besides settings, errors and
the crop names they import only the readers of earlier versions' specs (:mod:`harness.run.legacy`) and the
registry's access (:mod:`harness.run.systems`), whose one import of the registry is made when first asked."""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from harness.appearance.settings import Crop
from harness.errors import validated
from harness.run.legacy import key_slots, upgrade_spec
from harness.run.systems import get_runner, normalise_system
from harness.settings import runs_root

#: The largest memory limit, MiB (1 PiB): far above any machine, and its bytes (times the local backend's backstop
#: factor) still fit the signed 64-bit number setrlimit and docker take.
MAX_MEMORY_MB = 1 << 30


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
    calibration: Path | None = Field(None, description="Calibration YAML (docs/datasets.md) used instead of the "
                                     "dataset's own, for any dataset (`harness run --calibration FILE`).")

    @field_validator("calibration")
    @classmethod
    def _absolute_calibration(cls, value: Path | None) -> Path | None:
        return None if value is None else Path(value).expanduser().resolve()

    @field_validator("resize")
    @classmethod
    def _positive_size(cls, value: tuple[int, int] | None) -> tuple[int, int] | None:
        if value is not None and not all(0 < v <= 32768 for v in value):
            raise ValueError(f"resize to {value[0]}x{value[1]} pixels is impossible: expected (width, height), each "
                             "a whole number of pixels from 1 to 32768, e.g. input.resize=[640,480]")
        return value


class RunSpec(BaseModel):
    """Everything that defines one run. ``params`` are the system's own parameters (validated by its runner).

    A spec written by an earlier version (a system input at its top level) reads as the current one
    (:func:`harness.run.legacy.upgrade_spec`)."""

    model_config = ConfigDict(extra="forbid")

    system: str = Field(description="Registered system name (`harness systems` lists them).")
    dataset: str = Field(description="Catalog name (e.g. 'synthetic_trail') or a dataset directory.")
    params: dict[str, Any] = Field(default_factory=dict, description="System parameters (see `harness systems`).")
    input: InputOptions = Field(default_factory=InputOptions, description="Cut/transform of the dataset.")
    backend: Literal["local", "docker"] = Field("local", description="Where the system runs.")
    timeout_s: float = Field(3600.0, gt=0, description="Wall-clock limit of the system process, seconds.")
    memory_limit_mb: int = Field(8192, gt=0, le=MAX_MEMORY_MB,
                                 description="Resident memory limit of the system process, MiB (at most 1 PiB).")
    cpus: float | None = Field(None, gt=0, description="CPU limit (docker) / thread hint (local).")
    repeat: int = Field(0, ge=0, description="Repetition index (results vary run to run: threads, RANSAC).")
    out_root: Path = Field(default_factory=runs_root, description="Output root holding runs and runs.sqlite.")
    appearance: bool = Field(True, description="Join the dataset's appearance statistics into frames.csv.")
    rerun: bool = Field(False, description="Write recording.rrd (Rerun) into the run directory.")
    lost_below: float = Field(
        0.5, ge=0, le=1, description="Status 'lost' (or 'late_init', docs/running.md) when the tracked fraction "
        "of frames is below this."
    )
    keep_input: bool = Field(False, description="Keep the materialised input images in the run's work/ dir.")

    @model_validator(mode="before")
    @classmethod
    def _earlier_version(cls, data: Any) -> Any:
        return upgrade_spec(data)

    @field_validator("system")
    @classmethod
    def _system_case(cls, value: str) -> str:
        return normalise_system(value)

    @field_validator("out_root")
    @classmethod
    def _absolute(cls, value: Path) -> Path:
        return Path(value).expanduser().resolve()

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path | None = None) -> RunSpec:
        """Validate, turning a pydantic error into a :class:`ConfigError` naming the field."""
        return validated(cls, data, file=source)

    def params_hash(self) -> str:
        """sha256 (16 hex) of the canonical JSON of params and input options (the parameters with a key slot of
        their own, :func:`harness.run.legacy.key_slots`, left out; a calibration file by the sha256 of its bytes)."""
        # options added later are left out while unset, so that the hashes of earlier runs stay the same
        later = {k for k in ("camera", "rectify", "calibration")
                 if getattr(self.input, k) == InputOptions.model_fields[k].default}
        inp = self.input.model_dump(mode="json", exclude=later)
        if self.input.calibration is not None:  # its content, not its name: an edited file is another run
            inp["calibration"] = _file_sha256(self.input.calibration)
        params, _ = key_slots(self.params)
        blob = json.dumps({"params": params, "input": inp}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def key(self, version: str | None = None) -> str:
        """Idempotency key (sha256, 24 hex): system, system version, dataset, parameter hash, the key slots of
        :func:`harness.run.legacy.key_slots`, backend, repeat. ``version`` defaults to the registered runner's
        version on the spec's backend."""
        if version is None:
            version = get_runner(self.system).version(self.backend)
        _, slots = key_slots(self.params)
        parts = {
            "system": self.system,
            "version": version,
            "dataset": self.dataset,
            "params": self.params_hash(),
            **slots,
            "backend": self.backend,
            "repeat": self.repeat,
        }
        return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:24]


def _file_sha256(path: Path) -> str:
    """sha256 (hex) of the file's bytes; its path when it cannot be read (the run refuses it when it opens)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return str(path)


def default_backend(system: str) -> Literal["local", "docker"]:
    """The backend a system runs on unless told otherwise: its runner's first (docker for the classic systems)."""
    first = get_runner(system).backends[0]
    return "docker" if first == "docker" else "local"


class RunRecord(BaseModel):
    """One finished run as stored in runs.sqlite and returned by :func:`harness.run.api.execute_run`."""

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
    input_sha256: dict[str, str] = Field(
        default_factory=dict, description="sha256 of each file the run read beyond its dataset, by the name of its "
        "entry in config.yaml's resolved_inputs.")
