"""The layout of a sweep directory and reading it back.

    SWEEP_DIR/experiment.yaml   the resolved experiment (dataset paths absolute), rerunnable as is
    SWEEP_DIR/plan.json         every planned run: key, arm, repeat, system, dataset, params (written before runs)
    SWEEP_DIR/runs.sqlite       the results store (harness.run.store.ResultsStore), one row per finished run
    SWEEP_DIR/sessions.jsonl    one line per `harness sweep` that ran runs here: its wall-clock start and end
    SWEEP_DIR/runs/<run_id>/    each run's directory (written by harness.run.api.execute_run)
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from harness.errors import ExperimentError
from harness.experiments.config import Experiment, PlannedRun, parse_experiment

if TYPE_CHECKING:
    from harness.run.store import RunRecord

EXPERIMENT_FILE = "experiment.yaml"
PLAN_FILE = "plan.json"
STORE_FILE = "runs.sqlite"
SESSIONS_FILE = "sessions.jsonl"


@dataclass(frozen=True)
class PlanEntry:
    """One planned run as recorded in plan.json (independent of versions installed when the report is made)."""

    key: str
    arm_id: str
    repeat: int
    system: str
    dataset: str
    params: dict[str, Any]
    varied: tuple[str, ...]
    family: str = ""  # the experiment's dataset entry (a scene family's name; the dataset for a plain entry)
    scene: str = ""  # the scene's label in its family (seed3, or the sequence's folder name)


@dataclass(frozen=True)
class SweepSession:
    """One sweep invocation that ran runs in the folder: wall-clock start and end (Unix time, seconds), the runs
    it ran and found finished, its worker processes (0: in the sweep's own process) and the machine's CPUs."""

    started: float
    ended: float
    n_run: int
    n_skipped: int
    workers: int
    cpu_count: int

    @property
    def wall_s(self) -> float:
        return self.ended - self.started


def record_session(sweep_dir: Path, session: SweepSession) -> None:
    """Append ``session`` to the folder's sessions.jsonl (one JSON object a line, flushed to disk)."""
    with open(Path(sweep_dir) / SESSIONS_FILE, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(asdict(session)) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def read_sessions(sweep_dir: Path) -> list[SweepSession]:
    """The sessions recorded in the folder, oldest first ([] for a sweep made before they were recorded); a line
    that is not a session raises ExperimentError naming the file and the line."""
    path = Path(sweep_dir) / SESSIONS_FILE
    if not path.is_file():
        return []
    out = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            out.append(SweepSession(**json.loads(line)))
        except (json.JSONDecodeError, TypeError) as exc:
            fields = ", ".join(SweepSession.__dataclass_fields__)
            raise ExperimentError(f"line {n} is not a sweep session ({exc})", file=path,
                                  expected=f"a JSON object with {fields}") from exc
    return out


def store_path(sweep_dir: Path) -> Path:
    return Path(sweep_dir) / STORE_FILE


def open_store(path: Path, *, check: bool = False, readonly: bool | None = False) -> Any:
    """The ResultsStore on ``path`` (created with its schema if absent; ``readonly=None`` opens a store this
    process cannot write read-only); ``check`` runs ``PRAGMA quick_check`` first."""
    from harness.run.store import ResultsStore

    return ResultsStore(path, check=check, readonly=readonly)


def atomic_write_text(path: Path, text: str) -> None:
    """Write via a temp file in the same directory and rename, so a kill never leaves half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def resolved_experiment_data(experiment: Experiment, plan: list[PlannedRun]) -> dict[str, Any]:
    """The experiment as a mapping with its datasets as the runs will see them (absolute paths)."""
    data = experiment.model_dump(mode="json", exclude_none=True)
    seen: dict[tuple[str, str], str] = {}
    for run in plan:
        seen.setdefault((run.arm.dataset, run.scene), str(run.spec.dataset))
    out: list[Any] = []
    for entry in data["datasets"]:
        if isinstance(entry, str):
            out.append(seen.get((entry, Path(entry).name), entry))
        elif isinstance(entry["scenes"], list):
            out.append({**entry, "scenes": [seen.get((entry["name"], Path(d).name), d) for d in entry["scenes"]]})
        else:
            out.append(entry)
    data["datasets"] = out
    return data


def write_sweep_files(sweep_dir: Path, experiment: Experiment, plan: list[PlannedRun]) -> None:
    """experiment.yaml and plan.json (atomically)."""
    data = resolved_experiment_data(experiment, plan)
    atomic_write_text(sweep_dir / EXPERIMENT_FILE, yaml.safe_dump(data, sort_keys=False))
    entries = [
        {
            "key": run.key,
            "arm_id": run.arm.arm_id,
            "repeat": run.repeat,
            "system": run.arm.system,
            "dataset": str(run.spec.dataset),
            "family": run.arm.dataset,
            "scene": run.scene,
            "params": run.arm.params,
            "varied": list(run.arm.varied),
        }
        for run in plan
    ]
    atomic_write_text(sweep_dir / PLAN_FILE, json.dumps({"runs": entries}, indent=1, default=str))


def read_sweep_experiment(sweep_dir: Path) -> Experiment:
    path = Path(sweep_dir) / EXPERIMENT_FILE
    if not path.is_file():
        raise ExperimentError(
            "not a sweep directory: experiment.yaml is missing", file=sweep_dir,
            hint="run `harness sweep FILE --out DIR`",
        )
    from harness.formats.textfile import read_text_file
    from harness.formats.yamlio import load_yaml_text

    text = read_text_file(path, "experiment", ExperimentError)
    return parse_experiment(load_yaml_text(text, path, ExperimentError), source=path)


def read_plan(sweep_dir: Path) -> list[PlanEntry]:
    path = Path(sweep_dir) / PLAN_FILE
    if not path.is_file():
        raise ExperimentError("not a sweep directory: plan.json is missing", file=sweep_dir)
    try:
        runs = json.loads(path.read_text(encoding="utf-8"))["runs"]
        return [
            PlanEntry(
                key=r["key"], arm_id=r["arm_id"], repeat=int(r["repeat"]), system=r["system"], dataset=r["dataset"],
                params=dict(r["params"]), varied=tuple(r.get("varied", ())),
                # a plan written before scene families: every dataset is a family of one scene
                family=r.get("family", r["dataset"]), scene=r.get("scene", Path(r["dataset"]).name),
            )
            for r in runs
        ]
    except (KeyError, TypeError, ValueError) as exc:
        raise ExperimentError(f"plan.json is malformed: {exc}", file=path) from exc


@dataclass(frozen=True)
class SweepRun:
    """A planned run with its stored record (None while not finished)."""

    plan: PlanEntry
    record: RunRecord | None


@dataclass(frozen=True)
class FinishedRun:
    """A planned run that finished: its record is in the store."""

    plan: PlanEntry
    record: RunRecord


def run_status(run: FinishedRun) -> str:
    """The run's status as a string ("ok", "lost", ...)."""
    return str(getattr(run.record.status, "value", run.record.status))


def run_metric(run: FinishedRun, name: str) -> float:
    """The run's numeric metric ``name``; NaN when it did not report one (or reported a non-number)."""
    value = run.record.metrics.get(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan
    return float(value)


def finished_runs(runs: Iterable[SweepRun]) -> list[FinishedRun]:
    """The runs that have a record, in plan order."""
    return [FinishedRun(r.plan, r.record) for r in runs if r.record is not None]


def load_sweep_runs(sweep_dir: Path) -> list[SweepRun]:
    """Every planned run of a sweep with its record from the store."""
    sweep_dir = Path(sweep_dir)
    plan = read_plan(sweep_dir)
    if not store_path(sweep_dir).is_file():
        return [SweepRun(p, None) for p in plan]
    store = open_store(store_path(sweep_dir), readonly=None)
    try:
        return [SweepRun(p, store.get_by_key(p.key)) for p in plan]
    finally:
        close = getattr(store, "close", None)
        if close:
            close()


def sweep_samples(runs: list[SweepRun]) -> list[Any]:
    """The finished runs as :class:`harness.stats.arms.Sample` s (success: status ok)."""
    from harness.stats.arms import Sample

    out = []
    for run in runs:
        if run.record is None:
            continue
        status = str(getattr(run.record.status, "value", run.record.status))
        out.append(Sample(arm_id=run.plan.arm_id, status=status, metrics=dict(run.record.metrics),
                          success=status == "ok", scene=run.plan.scene or Path(run.plan.dataset).name))
    return out
