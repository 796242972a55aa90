"""Run an experiment: every (arm, repeat) once, idempotently, on a local process pool or a Dask cluster.

- Idempotent: each run has a key (``RunSpec.key()``: system, system/image version, dataset, parameter hash,
  repeat). Keys already in the sweep's store are skipped; with ``retry_failed`` the runs whose status is an
  infrastructure failure (crashed, timeout, oom, bad_output) are redone. ``lost``, ``late_init`` and
  ``not_initialised`` are outcomes of the SLAM system, not failures of the harness, and are never retried
  (retrying them would bias the statistics towards lucky repeats).
- Interrupt-safe: only this (the sweep) process writes the store, one transaction per finished run, as soon as it
  finishes. Ctrl-C or SIGTERM cancels the queued runs and stops the running ones; SIGKILL loses at most the runs
  in flight. No finished run is lost and no row is half written; rerunning continues where it stopped.
- Executors: ``workers=N`` is a ``ProcessPoolExecutor`` with the spawn start method; ``scheduler=ADDRESS`` (or a
  ``distributed`` cluster object) submits one Dask task per run. The run function is injected (``run_fn``), by
  default :func:`harness.run.api.execute_run`; it runs where the task runs and must be importable there.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.errors import ExperimentError, HarnessError
from harness.experiments.config import Experiment, PlannedRun, load_experiment
from harness.experiments.sweep.executors import (
    Executor,
    RunFn,
    WorkerDied,
    default_run_fn,
    make_executor,
    sigterm_as_interrupt,
)
from harness.experiments.sweep.sweepdir import (
    EXPERIMENT_FILE,
    SweepSession,
    open_store,
    read_sweep_experiment,
    record_session,
    store_path,
    write_sweep_files,
)
from harness.progress import ProgressEvent, ProgressFn

log = logging.getLogger(__name__)

RUNS_DIR = "runs"  # run directories (and execute_run's own index runs/runs.sqlite) under the sweep dir
LOCK_FILE = ".sweep.lock"  # held by the one sweep running in the folder
RETRYABLE_STATUSES = frozenset({"crashed", "timeout", "oom", "bad_output"})


@dataclass(frozen=True, kw_only=True)
class SweepEvent(ProgressEvent):
    """The progress event of a sweep (task 'sweep', ``done`` runs finished or skipped of ``total`` planned):
    ``kind`` is 'start', 'skip', 'done', 'error' or 'end'; ``counts`` the runs executed so far per status; the run
    it is about (``key``, ``arm_id``, its ``status`` or the ``message`` it raised) for 'done' and 'error'."""

    task: str = "sweep"
    kind: str
    counts: dict[str, int]
    key: str | None = None
    arm_id: str | None = None
    status: str | None = None
    message: str | None = None

    @property
    def finished(self) -> int:
        """Runs finished or skipped so far (``done``)."""
        return self.done


def _event(kind: str, total: int, finished: int, counts: dict[str, int], key: str | None = None,
           arm_id: str | None = None, status: str | None = None, message: str | None = None) -> SweepEvent:
    return SweepEvent(done=finished, total=total, kind=kind, counts=counts, key=key, arm_id=arm_id, status=status,
                      message=message)  # fmt: skip


@dataclass
class SweepResult:
    """Outcome of one sweep invocation."""

    sweep_dir: Path
    planned: int
    skipped: int
    executed: int = 0
    counts: dict[str, int] = field(default_factory=dict)  # status -> runs executed in this invocation
    errors: list[tuple[str, str]] = field(default_factory=list)  # (key, message) of runs whose run_fn raised
    interrupted: bool = False

    @property
    def remaining(self) -> int:
        return self.planned - self.skipped - self.executed


def plan_sweep(experiment: Experiment, sweep_dir: Path, base_dir: Path | None = None) -> list[PlannedRun]:
    """Expand the experiment for this sweep directory (run dirs under it) and refuse, before anything is written
    or run: unknown systems, parameters of any grid point that the system's Params model refuses (unknown name,
    wrong type; with did-you-mean suggestions), datasets that do not exist or whose first frame does not match
    their calibration, and datasets without a calibration unless ``allow_placeholder_calibration``. The generated
    scenes of synthetic scene families are made first (each once, then reused)."""
    from harness.run.systems import canonical_system

    for system in experiment.systems:
        try:
            canonical_system(system)
        except HarnessError as exc:
            raise ExperimentError(str(exc.message), file=experiment.source, field="systems", expected=exc.expected,
                                  hint=exc.hint) from None  # fmt: skip
    check_grid_params(experiment)
    plan = experiment.plan(sweep_dir, base_dir=base_dir)
    from harness.experiments.scenes import ensure_scenes

    ensure_scenes([scene for scenes in experiment.scenes(base_dir).values() for scene in scenes])
    datasets = sorted({str(run.spec.dataset) for run in plan})
    _check_datasets(experiment, datasets)
    for dataset in datasets:
        _check_dataset_opens(experiment, dataset)
    return plan


def check_grid_params(experiment: Experiment) -> None:
    """Validate every grid point's parameters against each system's pydantic Params model; the first refusal is
    raised as ExperimentError naming the file and ``grid.KEY`` or ``params.KEY``."""
    from harness.errors import closest
    from harness.run.systems import get_runner

    for system in experiment.systems:
        runner = get_runner(system)
        names = list(runner.Params.model_fields)
        grid = experiment.grid_for(system)
        grid_field = f"system_grid.{system}" if system in experiment.system_grid else "grid"
        for point in experiment.grid_points(system):
            unknown = [k for k in point if k not in names]
            if unknown:
                key = unknown[0]
                where = grid_field if key in grid else "params"
                raise ExperimentError(
                    f"{system} has no parameter '{key}'", file=experiment.source, field=f"{where}.{key}",
                    expected="one of: " + ", ".join(names), hint=closest(key, names) or None,
                )  # fmt: skip
            try:
                runner.parse_params(point)
            except HarnessError as exc:
                key = (exc.field or "").split(".")[0]
                where = grid_field if key in grid else "params"
                value = point.get(key, "?")
                raise ExperimentError(
                    f"{system}: value {value!r} refused: {exc.message.removeprefix(f'{system}: ')}",
                    file=experiment.source, field=f"{where}.{key}" if key else where,
                ) from None


def _check_datasets(experiment: Experiment, datasets: list[str]) -> None:
    """A dataset path must exist and a name must be in the catalog (its data may still need preparing)."""
    from harness.catalog.named import CATALOG

    for dataset in datasets:
        if Path(dataset).is_absolute():
            if not Path(dataset).exists():
                raise ExperimentError(f"dataset path {dataset} does not exist", file=experiment.source,
                                      field="datasets")
        elif dataset.split(":")[0] not in CATALOG:
            raise ExperimentError(f"unknown dataset '{dataset}'", file=experiment.source, field="datasets",
                                  expected="a path or one of " + ", ".join(sorted(CATALOG)))


def _check_dataset_opens(experiment: Experiment, dataset: str) -> None:
    """Open the dataset as the runs will (with the experiment's input options) and decode its first frame, so a
    calibration that does not match the images is refused before the sweep starts. A catalog dataset whose data is
    not there yet (generated or prepared on first use) is left to the first run."""
    from harness.run.execute import open_input

    if not _catalog_data_present(dataset):
        return
    try:
        seq = open_input(dataset, experiment.input)
        for _ in seq:
            break
    except HarnessError as exc:
        raise ExperimentError(f"dataset '{dataset}': {exc}", file=experiment.source, field="datasets") from None
    if seq.calibration.placeholder and not experiment.allow_placeholder_calibration:
        raise ExperimentError(
            f"dataset '{dataset}' has no calibration: its runs would use a placeholder (fx = fy = width, centred)",
            file=experiment.source, field="allow_placeholder_calibration",
            expected="a dataset with a calibration", hint="give input.calibration: FILE (or prepare the dataset "
            "with --calibration FILE), or set allow_placeholder_calibration: true to run on the guess",
        )  # fmt: skip


def _catalog_data_present(name: str) -> bool:
    """False for a synthetic catalog dataset not generated yet (the first run generates it, with its progress);
    True for everything else (an unprepared dataset is refused by opening it)."""
    from harness.catalog.named import dataset_dir, parse_name

    parsed = parse_name(name)
    if parsed is None:
        return True
    entry, _ = parsed
    return not entry.generated or dataset_dir(entry).exists()


def select_todo(plan: list[PlannedRun], store: Any, retry_failed: bool) -> tuple[list[PlannedRun], int]:
    """Runs still to do, and how many were skipped as finished."""
    todo: list[PlannedRun] = []
    skipped = 0
    seen: set[str] = set()
    for run in plan:
        key = run.key
        if key in seen:
            raise ExperimentError(f"two planned runs share the key {key} ({run.arm.arm_id}, repeat {run.repeat})")
        seen.add(key)
        record = store.get_by_key(key)
        if record is None or (retry_failed and _status(record) in RETRYABLE_STATUSES):
            todo.append(run)
        else:
            skipped += 1
    return todo, skipped


def run_sweep(
    experiment: Experiment | str | Path,
    out_dir: str | Path,
    *,
    workers: int = 1,
    scheduler: Any | None = None,
    resume: bool = True,
    retry_failed: bool = False,
    progress: ProgressFn | None = None,
    run_fn: RunFn | None = None,
    base_dir: Path | None = None,
) -> SweepResult:
    """Run every planned run of ``experiment`` not yet finished in ``out_dir``.

    ``experiment`` is a model or a YAML path (dataset paths relative to it). ``workers`` sizes the local process
    pool (0 runs in this process); ``scheduler`` (a ``tcp://host:port`` address or a distributed cluster) uses Dask
    instead. ``resume=False`` refuses a directory that already holds runs. ``progress`` receives a
    :class:`SweepEvent` at the start, per finished run and at the end. Raises ExperimentError for an unusable
    experiment or directory; a failing system is a status, never an exception.
    """
    if not isinstance(experiment, Experiment):
        path = Path(experiment)
        experiment = load_experiment(path)
        base_dir = base_dir or path.resolve().parent
    if workers < 0:
        raise ExperimentError(f"workers must be >= 0, got {workers}", field="workers")
    sweep_dir = Path(out_dir).resolve()
    _check_same_experiment(sweep_dir, experiment)
    plan = plan_sweep(experiment, sweep_dir / RUNS_DIR, base_dir)
    from harness.run.safety import check_output_root

    check_output_root(sweep_dir)  # creates it: every check that needs no directory has passed
    lock = _lock_sweep_dir(sweep_dir)
    from harness.run.partial import reclaim_partials

    reclaim_partials(sweep_dir / RUNS_DIR)  # unfinished folders of runs whose harness or worker was killed
    try:
        store = open_store(store_path(sweep_dir), check=True)
    except BaseException:
        os.close(lock)
        raise
    try:
        todo, skipped = select_todo(plan, store, retry_failed)
        if not resume and skipped:
            raise ExperimentError(
                f"{skipped} run(s) of this experiment are already stored",
                file=sweep_dir,
                hint="pass --resume to continue the sweep, or choose another --out directory",
            )
        write_sweep_files(sweep_dir, experiment, plan)
        result = SweepResult(sweep_dir=sweep_dir, planned=len(plan), skipped=skipped)
        executor = make_executor(workers, scheduler, run_fn or default_run_fn(), sweep_dir)  # fails fast
        report: ProgressFn = progress or (lambda event: None)
        report(_event("start", len(plan), skipped, dict(result.counts)))
        started = time.time()
        try:
            _execute(todo, store, executor, result, report)
        finally:
            if result.executed:
                record_session(sweep_dir, SweepSession(started, time.time(), result.executed, skipped, workers,
                                                       os.cpu_count() or 1))
    finally:
        close = getattr(store, "close", None)
        if close:
            close()
        os.close(lock)
    return result


def _lock_sweep_dir(sweep_dir: Path) -> int:
    """Hold the sweep folder's lock (a descriptor; released when closed or when this process dies); a folder another
    sweep is running in is refused in one line."""
    from harness.filelock import lock_now

    path = sweep_dir / LOCK_FILE
    path.touch()
    fd = lock_now(path)
    if fd is None:
        try:
            holder = f" (pid {int(path.read_text())})"
        except (OSError, ValueError):
            holder = ""
        raise ExperimentError(f"another sweep is running in this folder{holder}", file=sweep_dir,
                              hint="wait for it to finish, or choose another --out directory")  # fmt: skip
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    return fd


def _execute(todo: list[PlannedRun], store: Any, executor: Executor, result: SweepResult, report: ProgressFn) -> None:
    """Submit everything, commit each record as it arrives; on interrupt stop the rest and re-raise. A dead pool
    worker's run is recorded ``crashed`` and the runs it took down with the pool are submitted again to a new one."""
    futures: list[Any] = []
    try:
        with sigterm_as_interrupt():
            queue = list(todo)
            while queue:
                by_future: dict[int, PlannedRun] = {}
                futures = []
                for run in queue:
                    fut = executor.submit(run)
                    futures.append(fut)
                    by_future[id(fut)] = run
                queue = []
                for fut in executor.completed(futures):
                    run = by_future[id(fut)]
                    try:
                        record = executor.result(fut)
                    except WorkerDied as exc:
                        if not exc.started:
                            queue.append(run)
                            continue
                        log.warning("run %s (%s, repeat %d): %s", run.key, run.arm.arm_id, run.repeat, exc.reason)
                        record = _dead_worker_record(run, exc.reason)
                    except Exception as exc:
                        _report_error(run, exc, result, report)
                        continue
                    _store_record(store, run, record, result, report)
                if queue:
                    log.info("a pool worker died: %d run(s) submitted again to a new pool", len(queue))
                    executor.rebuild()
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            result.interrupted = True
            log.info("sweep interrupted: %d run(s) finished, %d not run", result.executed, result.remaining)
        executor.stop(futures)
        raise
    executor.close()
    report(_event("end", result.planned, result.skipped + result.executed, dict(result.counts)))


def _report_error(run: PlannedRun, exc: Exception, result: SweepResult, report: ProgressFn) -> None:
    message = f"{type(exc).__name__}: {exc}"
    log.error("run %s (%s, repeat %d) raised %s", run.key, run.arm.arm_id, run.repeat, message, exc_info=exc)
    result.errors.append((run.key, message))
    report(_event("error", result.planned, result.skipped + result.executed, dict(result.counts), run.key,
                  run.arm.arm_id, "error", message))  # fmt: skip


def _store_record(store: Any, run: PlannedRun, record: Any, result: SweepResult, report: ProgressFn) -> None:
    """Commit one finished run's row (durable from here on) and count it."""
    try:
        store.add(record)
    except HarnessError as exc:
        from harness.run.store import rebuild_hint

        raise ExperimentError(
            f"run {getattr(record, 'run_id', run.key)} finished and its directory "
            f"{getattr(record, 'run_dir', '?')} is complete, but the sweep store refused its row: "
            f"{exc.message}", file=store_path(result.sweep_dir), hint=rebuild_hint(result.sweep_dir),
        ) from None
    status = _status(record)
    result.executed += 1
    result.counts[status] = result.counts.get(status, 0) + 1
    report(_event("done", result.planned, result.skipped + result.executed, dict(result.counts), run.key,
                  run.arm.arm_id, status))  # fmt: skip


def _dead_worker_record(run: PlannedRun, reason: str) -> Any:
    """The ``crashed`` record of a run whose pool worker died, its run folder written by the run package like any
    other (:func:`harness.run.crashed.write_crashed_run`; the system's own output died with the worker's
    unfinished folder; a rebuild reads the folder back like any other)."""
    from harness.run.crashed import write_crashed_run

    return write_crashed_run(run.spec, run.key, run.repeat, reason)


def _status(record: Any) -> str:
    status = getattr(record, "status", None)
    return str(getattr(status, "value", status))


def _check_same_experiment(sweep_dir: Path, experiment: Experiment) -> None:
    if not (sweep_dir / EXPERIMENT_FILE).is_file():
        return
    existing = read_sweep_experiment(sweep_dir)
    if existing.name != experiment.name:
        raise ExperimentError(
            f"the directory holds the sweep of experiment '{existing.name}', not '{experiment.name}'",
            file=sweep_dir / EXPERIMENT_FILE,
            field="name",
            hint="choose another --out directory",
        )
