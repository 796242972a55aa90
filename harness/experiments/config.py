"""Experiment files: systems x datasets x parameter grid x repeats, declared once as pydantic models.

An experiment YAML names the systems and datasets to run, a parameter grid expanded as a cartesian product or
zipped element-wise, how many repeats of each arm (SLAM is nondeterministic run to run), and the run limits.
:func:`load_experiment` validates it (unknown keys refused, errors naming the file and the field) and
:meth:`Experiment.plan` expands it into :class:`PlannedRun` s, one per (arm, repeat), whose ``arm_id`` and
``spec`` (a :class:`harness.run.api.RunSpec`) are stable: the same file always gives the same keys.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator
from pydantic_core import ErrorDetails

from harness.errors import ConfigError, FieldValueError, HarnessError, closest
from harness.experiments.paper_claims import DensityClaim, FamilyClaim, LegClaim, PaperClaim, SystemsClaim
from harness.experiments.scenes import (
    DatasetEntry,
    Scene,
    SceneFamily,
    entry_scenes,
    family_name,
    resolve_dataset,
    scene_repeats,
)
from harness.run.api import InputOptions, RunSpec
from harness.run.model import MAX_MEMORY_MB

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


class GridMode(str, Enum):
    """How the parameter grid is expanded."""

    cartesian = "cartesian"  # every combination of the listed values
    zipped = "zipped"  # the i-th values of every list together (all lists must have the same length)


class Direction(Enum):
    """Whether a larger value of a metric is better or worse (used for verdicts and regression bands)."""

    higher = "higher"
    lower = "lower"


class RegressionConfig(BaseModel):
    """Tolerance bands of the nightly regression (see docs/experiments.md, "Regression bands").

    For each arm and metric the band is ``baseline median +- k * max(sigma, floor)`` where ``sigma = IQR / 1.349``
    over the baseline's repeats (the normal-consistent robust standard deviation) and ``floor =
    max(abs_floor[metric], rel_floor[metric] * |baseline median|)`` keeps a band from collapsing to zero when the
    baseline's repeats happen to agree.
    """

    model_config = ConfigDict(extra="forbid")

    k: float = Field(default=3.0, gt=0, description="Band half-width in robust standard deviations.")
    rel_floor: float = Field(default=0.05, ge=0, description="Smallest sigma as a fraction of |baseline median|.")
    rel_floors: dict[str, float] = Field(
        default_factory=dict, description="Per-metric rel_floor (built in: ATE and scale drift 0.25)."
    )
    abs_floor: dict[str, float] = Field(
        default_factory=dict,
        description="Smallest sigma per metric, in the metric's unit (e.g. tracked_fraction: 0.02).",
    )
    metrics: list[str] | None = Field(
        default=None, description="Metrics compared (default: the experiment's metrics with a known direction)."
    )

    @field_validator("abs_floor", "rel_floors")
    @classmethod
    def _non_negative(cls, value: dict[str, float]) -> dict[str, float]:
        for key, floor in value.items():
            if floor < 0:
                raise ValueError(f"floor of {key!r} is {floor}; expected >= 0")
        return value


DEFAULT_MARGINS: dict[str, float] = {
    "success_rate": 0.1, "tracked_fraction": 0.05, "correct_fraction": 0.05, "longest_tracked_fraction": 0.05,
}
"""The study's equivalence margins unless the experiment states its own (StudyConfig.margins)."""


class StudyConfig(BaseModel):
    """The paper-study section of ``harness report`` (harness.experiments.study.build): findings against the paper's
    claims, leg-coloured trajectories over GPS and ground truth, point clouds, scale drift, the verdict of the two
    values of ``compare``, the appearance statistics of ``appearance_datasets`` and the feature-count search of
    ``failure_maps``."""

    model_config = ConfigDict(extra="forbid")

    compare: str | None = Field(
        default="n_features",
        description="Grid parameter whose two values are tested against each other per system and dataset"
        " (Fisher's exact test on successes, the exact Mann-Whitney test on each of `metrics`); null: none."
    )
    metrics: list[str] = Field(
        default_factory=lambda: ["tracked_fraction", "correct_fraction"], min_length=1,
        description="Run metrics whose two values of `compare` are tested (those the runs report); the first is "
        "the one shown beside the ok counts."
    )
    margins: dict[str, float] = Field(
        default_factory=lambda: dict(DEFAULT_MARGINS),
        description="Metric -> the equivalence margin (its unit) within which a paired comparison may say \"no "
        "difference\": the effect's 95 % interval must lie inside +-margin. Defaults: 0.05 for the fractions of "
        "frames (5 of 100 frames, under one second of a clip), 0.1 for success_rate (the difference of the share of "
        "scenes ok: one scene in ten); a metric without a margin is never called equivalent."
    )
    holm: bool = Field(
        True, description="Judge the study's verdicts on Holm-adjusted p over all its tests (one family); false: "
        "unadjusted, and the report says so."
    )
    appearance_datasets: list[str] = Field(
        default_factory=list, description="Catalog names or dataset paths (relative to the file) whose appearance "
        "statistics are compared (the paper's Fig. 3 and 4); a path that does not exist is skipped with a note."
    )
    failure_maps: list[str] = Field(
        default_factory=list, description="Failure maps (`harness failure-map --compare ...`) whose search for the "
        "lighting and wind where the compared values differ is shown: a name is $HARNESS_RUNS/failure_map/<name>, a "
        "path is relative to the file; one that is not there is skipped with a note."
    )
    names: dict[str, str] = Field(
        default_factory=dict, description="Registered system name -> how the paper names it (in labels)."
    )
    analogues: dict[str, str] = Field(
        default_factory=dict, description="Synthetic preset -> the paper's dataset it stands for (its claims are "
        "judged on the runs of the catalog entries made from that preset)."
    )
    claims: list[PaperClaim] = Field(
        default_factory=list, description="What the paper saw of each system on its datasets; the first claim "
        "matching an arm is its claim; without claims the findings say none is stated."
    )
    return_leg: list[LegClaim] = Field(default_factory=list, description="The paper's words on the return legs.")
    loop_closure: SystemsClaim | None = Field(
        None, description="The systems the paper says did not recognise previously visited places."
    )
    density: DensityClaim | None = Field(None, description="Which system's map the paper found denser.")
    ground: SystemsClaim | None = Field(
        None, description="The systems whose tracked features the paper found mostly on the ground."
    )
    families: FamilyClaim | None = Field(None, description="Feature-based against direct methods.")


def _refuse_repeated(key: str, values: list[Any]) -> None:
    """A grid list giving one value twice would plan the same arm twice: refused, naming the key and the value."""
    seen: list[Any] = []
    for v in values:
        if v in seen:
            raise FieldValueError(key, f"grid parameter {key.split('.')[-1]!r} lists the value {v!r} twice")
        seen.append(v)


class Experiment(BaseModel):
    """One experiment: every field is a key of the YAML file."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(..., pattern=NAME_PATTERN, description="Identifier used for the sweep directory and baselines.")
    description: str = Field("", description="Free text shown in reports.")
    systems: list[str] = Field(..., min_length=1, description="Registered system names (`harness systems`).")
    datasets: list[DatasetEntry] = Field(
        ..., min_length=1, description="Catalog names (`harness datasets` lists them) or dataset paths (relative "
        "to the file), each one scene, or scene families ({name, scenes, synth}: harness.experiments.scenes)."
    )
    params: dict[str, Any] = Field(default_factory=dict, description="System parameters common to every arm.")
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="Parameter name -> list of values; each combination is one arm."
    )
    system_grid: dict[str, dict[str, list[Any]]] = Field(
        default_factory=dict, description="System -> its own grid, used instead of `grid` for that system (e.g. "
        "feature counts for the ORB systems only; the other systems run `grid`)."
    )
    system_scenes: dict[str, int] = Field(
        default_factory=dict, description="System -> the most scenes of each family it runs on (the first ones), "
        "for a system too costly to run on every scene; the others run on all."
    )
    mode: GridMode = Field(GridMode.cartesian, description="cartesian: every combination; zipped: element-wise.")
    repeats: int = Field(1, ge=1, le=1000, description="Runs of every arm on every scene (they measure a system's "
                         "own nondeterminism; the replicates of a comparison are scenes).")
    timeout_s: float = Field(600.0, gt=0, description="Wall-clock limit of one run, seconds.")
    memory_limit_mb: int = Field(4096, gt=0, le=MAX_MEMORY_MB, description="Memory limit of one run, MiB.")
    backend: Literal["local", "docker"] | None = Field(
        None, description="Where the systems run; unset: each system's first backend (the first of its backends in "
        "`harness systems`)."
    )
    appearance: bool = Field(True, description="Compute the appearance statistics of every run's frames.")
    rerun: bool = Field(False, description="Write a rerun .rrd recording per run.")
    inputs: dict[str, Path] = Field(
        default_factory=dict, description="Declared input -> file (relative to the file), set for every arm whose "
        "system declares that input (`harness params SYSTEM` marks them); unset: each system's default."
    )
    lost_below: float = Field(
        0.5, ge=0, le=1, description="A run's status is 'lost' when its tracked fraction is below this."
    )
    input: InputOptions = Field(
        default_factory=InputOptions, description="Cut/transform of every dataset (skip, head, fps, crop, resize; "
        "calibration: a calibration YAML, relative to the file, used instead of every dataset's own)."
    )
    # refused by default: a sweep or nightly exists to produce numbers that are compared, and a guessed focal
    # length makes tracking, ATE and drift depend on the guess; a single `harness run` still may (it says so)
    allow_placeholder_calibration: bool = Field(
        False, description="Run datasets that have no calibration on the placeholder (fx = fy = width, centred); "
        "false refuses them before any run starts (give input.calibration instead)."
    )
    cpus: float | None = Field(None, gt=0, description="CPU limit (docker) / thread hint (local) of one run.")
    metrics: list[str] | None = Field(
        None, description="Metrics summarised and compared (default: every numeric metric the runs report)."
    )
    directions: dict[str, Direction] = Field(
        default_factory=dict, description="Metric -> higher|lower is better, added to the built-in table."
    )
    alpha: float = Field(0.05, gt=0, lt=1, description="Significance level of the pairwise Mann-Whitney U tests.")
    holm: bool = Field(False, description="Verdicts on Holm-adjusted p-values over all the report's comparisons.")
    bootstrap: int = Field(2000, ge=100, le=100000, description="Bootstrap resamples for the CI of median differences.")
    seed: int = Field(0, description="Seed of the bootstrap.")
    regression: RegressionConfig = Field(default_factory=RegressionConfig, description="Nightly tolerance bands.")
    study: StudyConfig | None = Field(
        None, description="Add the paper-study section to `harness report` (harness.experiments.study.build)."
    )
    _source: str | None = PrivateAttr(None)  # the file it was read from (named in errors)

    @property
    def source(self) -> str | None:
        return self._source

    @field_validator("systems")
    @classmethod
    def _system_case(cls, value: list[str]) -> list[str]:
        from harness.run.systems import normalise_system

        return [normalise_system(v) for v in value]

    @field_validator("systems", "datasets")
    @classmethod
    def _unique(cls, value: list[Any]) -> list[Any]:
        names = [family_name(v) for v in value]
        dupes = sorted({v for v in names if names.count(v) > 1})
        if dupes:
            raise ValueError(f"duplicate entries {dupes}")
        return value

    @field_validator("grid")
    @classmethod
    def _grid_lists(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in value.items():
            if not values:
                raise ValueError(f"grid parameter {key!r} has no values")
            _refuse_repeated(key, values)
        return value

    @field_validator("system_scenes")
    @classmethod
    def _system_scenes(cls, value: dict[str, int]) -> dict[str, int]:
        from harness.run.systems import normalise_system

        return {normalise_system(system): n for system, n in value.items()}

    @field_validator("system_grid")
    @classmethod
    def _system_grids(cls, value: dict[str, dict[str, list[Any]]]) -> dict[str, dict[str, list[Any]]]:
        from harness.run.systems import normalise_system

        out: dict[str, dict[str, list[Any]]] = {}
        for system, grid in value.items():
            empty = [k for k, values in grid.items() if not values]
            if empty:
                raise ValueError(f"system_grid.{system}: grid parameter {empty[0]!r} has no values")
            for key, values in grid.items():
                _refuse_repeated(f"{system}.{key}", values)
            out[normalise_system(system)] = grid
        return out

    @model_validator(mode="before")
    @classmethod
    def _input_at_top(cls, data: Any) -> Any:
        """A top-level key that is a declared input of one of the systems (as earlier versions had one) is refused
        pointing to ``inputs``."""
        if isinstance(data, dict):
            stray = [str(k) for k in data if k not in cls.model_fields]
            for key in stray:
                if any(key in _declared(system) for system in data.get("systems") or ()):
                    raise FieldValueError(key, f"'{key}' is a system input: write it under inputs ({{{key}: PATH}})")
        return data

    @model_validator(mode="after")
    def _consistent(self) -> Experiment:
        for name in self.inputs:
            if not any(name in _declared(system) for system in self.systems):
                declared = "; ".join(f"{s}: {', '.join(_declared(s)) or 'none'}" for s in self.systems)
                raise FieldValueError(f"inputs.{name}", f"no system of the experiment declares the input '{name}' "
                                      f"(declared inputs: {declared})")  # fmt: skip
        grids = {"grid": self.grid, **{f"system_grid.{s}": g for s, g in self.system_grid.items()}}
        for where, grid in grids.items():
            if self.mode is GridMode.zipped and grid:
                lengths = {k: len(v) for k, v in grid.items()}
                if len(set(lengths.values())) > 1:
                    raise ValueError(f"mode 'zipped' needs {where} lists of one length, got {lengths}")
            overlap = sorted(set(self.params) & set(grid))
            if overlap:
                raise ValueError(f"parameters {overlap} are both in 'params' and in '{where}'")
        for where, named in (("system_grid", self.system_grid), ("system_scenes", self.system_scenes)):
            stray = sorted(set(named) - set(self.systems))
            if stray:
                raise ValueError(f"{where} names {stray}, which are not in 'systems' {self.systems}")
        low = {s: n for s, n in self.system_scenes.items() if n < 1}
        if low:
            raise ValueError(f"system_scenes must be at least 1 scene, got {low}")
        return self

    # -- expansion -------------------------------------------------------------------------------------------

    def grid_for(self, system: str | None = None) -> dict[str, list[Any]]:
        """The grid of ``system``: its ``system_grid`` entry when it has one, else ``grid``."""
        if system is not None and system in self.system_grid:
            return self.system_grid[system]
        return self.grid

    def grid_points(self, system: str | None = None) -> list[dict[str, Any]]:
        """Parameter dicts of every arm of ``system`` (common params plus one point of its grid), in file order."""
        grid = self.grid_for(system)
        keys = list(grid)
        if not keys:
            combos: list[tuple[Any, ...]] = [()]
        elif self.mode is GridMode.cartesian:
            combos = list(itertools.product(*(grid[k] for k in keys)))
        else:
            combos = list(zip(*(grid[k] for k in keys)))
        return [{**self.params, **dict(zip(keys, combo))} for combo in combos]

    def arms(self) -> list[Arm]:
        """Every (system, dataset, params) arm, systems outermost."""
        return [
            Arm(system=s, dataset=family_name(d), params=p, varied=tuple(self.grid_for(s)))
            for s in self.systems
            for d in self.datasets
            for p in self.grid_points(s)
        ]

    def plan(self, out_root: Path, base_dir: Path | None = None) -> list[PlannedRun]:
        """Expand into one :class:`PlannedRun` per arm, scene and repeat (scenes, then repeats innermost). Dataset
        paths are resolved against ``base_dir`` (the file's directory); generated scenes are not made here
        (:func:`harness.experiments.scenes.ensure_scenes`)."""
        runs: list[PlannedRun] = []
        arms = self.arms()
        ids = [a.arm_id for a in arms]
        clash = sorted({i for i in ids if ids.count(i) > 1})
        if clash:
            raise ConfigError(f"two datasets give the same arm {clash[0]}", file=self.source, field="datasets",
                              hint="give dataset directories distinct names")
        scenes = self.scenes(base_dir)
        entries = {family_name(d): d for d in self.datasets}
        for arm in arms:
            for index, scene in enumerate(scenes[arm.dataset][: self.system_scenes.get(arm.system)]):
                for repeat in range(scene_repeats(entries[arm.dataset], index, self.repeats)):
                    spec = self._spec(arm, scene.dataset, repeat, out_root, base_dir)
                    runs.append(PlannedRun(arm=arm, repeat=repeat, spec=spec, scene=scene.label))
        return runs

    def scenes(self, base_dir: Path | None = None) -> dict[str, list[Scene]]:
        """Family name -> its scenes, in file order (a plain dataset entry is a family of one scene)."""
        return {family_name(d): entry_scenes(d, base_dir) for d in self.datasets}

    def _arm_params(self, arm: Arm, base_dir: Path | None) -> dict[str, Any]:
        """The arm's system parameters, with the experiment's ``inputs`` its system declares (relative to the file,
        made absolute) over the arm's own."""
        declared = _declared(arm.system)
        paths = {name: path.expanduser() if base_dir is None else base_dir / path.expanduser()
                 for name, path in self.inputs.items() if name in declared}  # fmt: skip
        return {**arm.params, **{name: str(path.resolve()) for name, path in paths.items()}}

    def _spec(self, arm: Arm, dataset: str, repeat: int, out_root: Path, base_dir: Path | None) -> RunSpec:
        from harness.run.api import default_backend

        try:
            return RunSpec(
                system=arm.system,
                dataset=dataset,
                params=self._arm_params(arm, base_dir),
                backend=self.backend or default_backend(arm.system),
                timeout_s=self.timeout_s,
                memory_limit_mb=self.memory_limit_mb,
                repeat=repeat,
                out_root=out_root,
                appearance=self.appearance,
                rerun=self.rerun,
                lost_below=self.lost_below,
                input=self.input,
                cpus=self.cpus,
            )
        except ValidationError as exc:  # a value the run layer refuses
            raise ConfigError(
                f"arm {arm.arm_id} is not a valid run: {exc.errors()[0]['msg']}", file=self.source
            ) from exc

    def direction(self, metric: str) -> Direction | None:
        """Whether higher or lower is better for ``metric`` (file overrides, then the built-in table)."""
        if metric in self.directions:
            return self.directions[metric]
        return default_direction(metric)


@dataclass(frozen=True)
class Arm:
    """One cell of the experiment: a system on a dataset or scene family with one parameter set (its runs are one
    per scene and repeat)."""

    system: str
    dataset: str
    params: dict[str, Any]
    varied: tuple[str, ...] = ()

    @property
    def arm_id(self) -> str:
        """Readable and stable: ``system/dataset/key=value,...`` with only the grid parameters, sorted."""
        return f"{self.system}/{Path(self.dataset).name}/{varied_label(self.params, self.varied) or 'default'}"

    @property
    def params_hash(self) -> str:
        return params_hash(self.params)


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: its arm, repeat index and the RunSpec handed to the run function."""

    arm: Arm
    repeat: int
    spec: RunSpec
    scene: str = ""  # the scene's label within the arm's family (harness.experiments.scenes.Scene.label)

    @property
    def key(self) -> str:
        return str(self.spec.key())


# -- metric directions ---------------------------------------------------------------------------------------

# The run store's metric names (harness.run.store.METRIC_COLUMNS) first, then name tokens for anything else.
_KNOWN: dict[str, Direction] = {
    "tracked_fraction": Direction.higher,
    "correct_fraction": Direction.higher,
    "longest_tracked_fraction": Direction.higher,
    "n_tracked": Direction.higher,
    "ate_coverage": Direction.higher,
    "success_rate": Direction.higher,
    "n_losses": Direction.lower,
    "init_frame": Direction.lower,
    "ate_sim3_rmse": Direction.lower,
    "scale_drift_pct_per_100m": Direction.lower,
    "runtime_s": Direction.lower,
    "ms_per_frame_median": Direction.lower,
    "peak_rss_mb": Direction.lower,
}
_HIGHER = ("tracked", "success", "coverage", "keyframes", "n_points", "fps", "inlier")
_LOWER = ("ate_", "rpe", "error", "drift", "wall_s", "runtime", "_ms", "ms_per", "rss", "memory", "reset", "loss",
          "lost", "init_frame", "segments")


def default_direction(metric: str) -> Direction | None:
    """Built-in direction: the run store's metrics by name, else by name tokens (errors, times, memory, losses and
    resets lower; tracked fraction, coverage and map sizes higher); unknown names get none (no better/worse
    verdict, only higher/lower)."""
    if metric in _KNOWN:
        return _KNOWN[metric]
    name = metric.lower()
    if any(token in name for token in _HIGHER):
        return Direction.higher
    if any(token in name for token in _LOWER):
        return Direction.lower
    return None


# -- loading -------------------------------------------------------------------------------------------------


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment YAML; raise :class:`ConfigError` naming the file and the field."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("experiment file not found", file=path, hint="pass the path of an experiments/*.yaml file")
    from harness.formats.textfile import read_text_file
    from harness.formats.yamlio import load_yaml_text

    data = load_yaml_text(read_text_file(path, "experiment", ConfigError), path, ConfigError)
    inp = data.get("input") if isinstance(data, dict) else None
    if isinstance(inp, dict) and isinstance(inp.get("calibration"), str):  # relative to the file, as datasets are
        data = {**data, "input": {**inp, "calibration": str(path.resolve().parent / Path(inp["calibration"]))}}
    experiment = parse_experiment(data, source=path)
    if experiment.study is not None:
        base = path.resolve().parent
        experiment.study = experiment.study.model_copy(update={
            "appearance_datasets": [resolve_dataset(d, base) for d in experiment.study.appearance_datasets],
            "failure_maps": [resolve_dataset(d, base) for d in experiment.study.failure_maps],
        })  # fmt: skip
    return experiment


def parse_experiment(data: Any, source: str | Path = "<experiment>") -> Experiment:
    """Validate an already parsed mapping (``source`` names it in errors)."""
    if not isinstance(data, dict):
        raise ConfigError("the experiment must be a mapping of keys", file=source, expected="a YAML mapping")
    try:
        experiment = Experiment.model_validate(data)
        experiment._source = str(source)
        return experiment
    except ValidationError as exc:
        err = exc.errors()[0]
        cause = err.get("ctx", {}).get("error")
        # a dataset entry's union branch (its discriminator tag) is not a key of the file
        err["loc"] = tuple(p for i, p in enumerate(err["loc"]) if not (i == 2 and err["loc"][0] == "datasets"))
        loc = (*err["loc"], cause.field) if isinstance(cause, FieldValueError) else err["loc"]
        field = ".".join(str(p) for p in loc) or None
        message = _message(err)
        expected = hint = None
        if err["type"] == "extra_forbidden":
            known = sorted(_known_fields(err["loc"]))
            expected = "one of " + ", ".join(known)
            hint = closest(str(err["loc"][-1]), known) or None
        more = f" ({len(exc.errors()) - 1} more error(s))" if len(exc.errors()) > 1 else ""
        raise ConfigError(message + more, file=source, field=field, expected=expected, hint=hint) from None


def _message(err: ErrorDetails) -> str:
    if err["type"] == "extra_forbidden":
        return "unknown key"
    if err["type"] == "missing":
        return "required key is missing"
    text = str(err["msg"])
    return text.removeprefix("Value error, ")


def _declared(system: Any) -> tuple[str, ...]:
    """The inputs ``system`` declares; none for a name that is not a system (refused elsewhere, naming it)."""
    from harness.run.spec import declared_inputs
    from harness.run.systems import normalise_system

    try:
        return declared_inputs(normalise_system(str(system)))
    except HarnessError:
        return ()


def _known_fields(loc: tuple[Any, ...]) -> list[str]:
    model: type[BaseModel] = Experiment
    if loc[0] == "datasets":
        return list(SceneFamily.model_fields)
    for part in loc[:-1]:
        field = model.model_fields.get(str(part))
        annotation = getattr(field, "annotation", None) if field else None
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            model = annotation
        else:
            break
    return list(model.model_fields)


def params_hash(params: dict[str, Any]) -> str:
    """12 hex digits of SHA-256 over the canonical JSON of ``params`` (sorted keys)."""
    blob = json.dumps(params, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def varied_label(params: dict[str, Any], varied: Sequence[str]) -> str:
    """``key=value,...`` of the varied parameters, sorted by key ("" when none is varied): an arm's label."""
    return ",".join(f"{k}={_fmt(params[k])}" for k in sorted(varied) if k in params)


def _fmt(value: Any) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, str) else value
    return re.sub(r"\s+", "", text)
