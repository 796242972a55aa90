"""The failure map's grid and what is read back from it: the configuration (systems x lighting x wind, repeats,
run limits, the loss model's horizon and window, an optional two-valued parameter to compare), the grid's
sequences, every planned run's outcome, the cells of the grid table and the per-cell comparisons. Shared by
:mod:`harness.experiments.failure_map.run` (which runs it) and its figures and documents."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harness.appearance.names import FIG3
from harness.errors import validated
from harness.experiments.failure_map import loss_model as lm
from harness.experiments.sweep.run import RETRYABLE_STATUSES
from harness.run.model import MAX_MEMORY_MB
from harness.stats.arms import FeatureVerdict
from harness.synth.presets import SynthParams

#: Per-sequence statistics drawn against the tracked fraction (medians over the sequence's frames): the paper's
#: primary ones that lighting and wind move (contrast change follows luminance change).
SEQUENCE_STATS: tuple[str, ...] = tuple(s for s in FIG3 if s != "contrast_change")


class FailureMapConfig(BaseModel):
    """What ``harness failure-map`` maps: systems, the preset, the lighting x wind grid, repeats, run limits, and
    the per-frame loss model's horizon and window (frames)."""

    model_config = ConfigDict(extra="forbid")

    systems: list[str] = Field(..., min_length=1, description="Registered system names.")
    preset: str = Field("forest", description="Synthetic preset giving every parameter but lighting and wind.")
    lighting: list[float] = Field(
        [0.0, 0.25, 0.5, 0.75, 1.0], min_length=1, description="Lighting-change values, 0..1."
    )
    wind: list[float] = Field([0.0, 0.5, 1.0], min_length=1, description="Wind values, 0..1.")
    repeats: int = Field(3, ge=1, le=1000, description="Runs of every system on every sequence.")
    frames: int | None = Field(None, ge=10, description="Frames per sequence (default: the generator's 300).")
    size: tuple[int, int] | None = Field(None, description="Image size (width, height) in pixels (default 640x480).")
    fps: float | None = Field(None, gt=0, description="Frame rate, Hz (default 15).")
    seed: int = Field(0, ge=0, description="World seed: the same scene and path at every grid point.")
    backend: Literal["auto", "local", "docker"] = Field(
        "auto", description="auto: local when every system runs locally here, else docker."
    )
    params: dict[str, Any] = Field(default_factory=dict, description="System parameters common to every run.")
    timeout_s: float = Field(600.0, gt=0, description="Wall-clock limit of one run, seconds.")
    memory_limit_mb: int = Field(4096, gt=0, le=MAX_MEMORY_MB, description="Memory limit of one run, MiB.")
    lost_below: float = Field(0.5, ge=0, le=1, description="Run status 'lost' below this tracked fraction.")
    horizon: int = Field(lm.DEFAULT_HORIZON, ge=1, description="Loss model: a loss within this many frames.")
    window: int = Field(lm.DEFAULT_WINDOW, ge=0, description="Loss model: statistics averaged over t-window..t.")
    ridge: float = Field(lm.DEFAULT_RIDGE, ge=0, description="Loss model: ridge penalty on the coefficients.")
    bootstrap: int = Field(lm.DEFAULT_BOOTSTRAP, ge=0, le=100000, description="Loss model: cluster resamples.")
    compare: dict[str, list[Any]] = Field(
        default_factory=dict,
        description="At most one system parameter with two values, e.g. {n_features: [1000, 3000]}: every run of "
        "the map is made at both (arm A the first value, B the second) and every cell compares them.",
    )
    alpha: float = Field(0.05, gt=0, lt=1, description="Significance level of the per-cell comparison.")
    holm: bool = Field(True, description="Judge the per-cell comparisons on Holm-adjusted p over every test of the "
                       "map (one family); false: unadjusted, and the report says so.")

    @field_validator("lighting", "wind")
    @classmethod
    def _unit_values(cls, value: list[float]) -> list[float]:
        bad = [v for v in value if not 0.0 <= v <= 1.0]
        if bad:
            raise ValueError(f"values must be in 0..1, got {bad}")
        if len(set(value)) != len(value):
            raise ValueError(f"duplicate values in {value}")
        return [float(v) for v in value]

    @field_validator("systems")
    @classmethod
    def _unique(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value):
            raise ValueError(f"duplicate systems in {value}")
        return value

    @field_validator("compare")
    @classmethod
    def _two_values(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        if len(value) > 1:
            raise ValueError(f"one parameter to compare, got {sorted(value)}")
        for name, values in value.items():
            if len(values) != 2 or values[0] == values[1]:
                raise ValueError(f"{name}: two different values to compare, got {values}")
        return value

    @property
    def compare_param(self) -> str | None:
        """The compared parameter, or None when the map compares nothing."""
        return next(iter(self.compare), None)

    @property
    def compare_values(self) -> tuple[Any, Any]:
        """The compared values (A, B), or (None, None) when the map compares nothing."""
        param = self.compare_param
        return (None, None) if param is None else (self.compare[param][0], self.compare[param][1])

    def arms(self) -> list[Arm]:
        """What the map has one panel, cell and loss model of: each system, or each system at each compared value."""
        param = self.compare_param
        if param is None:
            return [Arm(system) for system in self.systems]
        return [Arm(system, param, value) for system in self.systems for value in self.compare_values]


def parse_config(data: dict[str, Any], source: str | Path | None = None) -> FailureMapConfig:
    """Validate a mapping into :class:`FailureMapConfig` (ConfigError naming the field)."""
    return validated(FailureMapConfig, data, file=source)


@dataclass(frozen=True)
class Arm:
    """A system, at one value of the compared parameter when the map compares one."""

    system: str
    param: str | None = None
    value: Any = None

    @property
    def label(self) -> str:
        return self.system if self.param is None else f"{self.system} {self.param}={self.value}"


@dataclass(frozen=True)
class GridPoint:
    """One synthetic sequence of the grid and where it lives."""

    lighting: float
    wind: float
    params: SynthParams
    path: Path

    @property
    def name(self) -> str:
        return self.path.name


@dataclass
class SequenceSummary:
    """A grid sequence with the median (and quartiles) of every appearance statistic over its frames."""

    name: str
    lighting: float
    wind: float
    path: str
    n_frames: int
    statistics: dict[str, dict[str, float | int | None]]

    def median(self, stat: str) -> float:
        v = self.statistics.get(stat, {}).get("median")
        return float(v) if v is not None else math.nan


@dataclass
class RunSummary:
    """One planned run of the map: where it stands and what it measured."""

    system: str
    arm: str  # Arm.label
    lighting: float
    wind: float
    sequence: str
    repeat: int
    key: str
    status: str | None  # None while not finished
    tracked_fraction: float | None
    run_dir: str | None


@dataclass
class Cell:
    """One (system, lighting, wind) cell: tracked fractions over the usable repeats (infrastructure failures,
    i.e. crashed/timeout/oom/bad_output, are counted but not in the median)."""

    system: str
    arm: str  # Arm.label
    lighting: float
    wind: float
    sequence: str
    n_planned: int
    n_finished: int
    statuses: dict[str, int]
    tracked: list[float]
    median: float | None
    q1: float | None
    q3: float | None


@dataclass
class CellComparison:
    """Arm B against arm A of one system at one grid point (usable runs only): Fisher's exact test on the status-ok
    counts and the exact Mann-Whitney test on tracked fraction. ``holds``: both significant at alpha (Holm-adjusted
    over the map unless the config says otherwise) and B ahead on both (more runs ok, higher median tracked
    fraction)."""

    lighting: float
    wind: float
    sequence: str
    verdict: FeatureVerdict
    holds: bool

    def to_dict(self) -> dict[str, Any]:
        """As ``failure_map.json`` holds it: the verdict by :meth:`FeatureVerdict.to_dict`."""
        return {"lighting": self.lighting, "wind": self.wind, "sequence": self.sequence,
                "verdict": self.verdict.to_dict(), "holds": self.holds}  # fmt: skip


def usable(run: RunSummary) -> bool:
    """A finished run whose outcome is the system's (not an infrastructure failure)."""
    return run.status is not None and run.status not in RETRYABLE_STATUSES
