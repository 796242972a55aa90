"""Run an experiment: every (arm, repeat) once, idempotently, on a local process pool or a Dask cluster.

- Idempotent: each run has a key (``RunSpec.key()``: system, system/image version, dataset, parameter hash,
  repeat). Keys already in the sweep's store are skipped; with ``retry_failed`` the runs whose status is an
  infrastructure failure (crashed, timeout, oom, bad_output) are redone. ``lost`` and ``not_initialised`` are
  outcomes of the SLAM system, not failures of the harness, and are never retried (retrying them would bias the
  statistics towards lucky repeats).
- Interrupt-safe: only this (the sweep) process writes the store, one transaction per finished run, as soon as it
  finishes. Ctrl-C or SIGTERM cancels the queued runs and stops the running ones; SIGKILL loses at most the runs
  in flight. No finished run is lost and no row is half written; rerunning continues where it stopped.
- Executors: ``workers=N`` is a ``ProcessPoolExecutor`` with the spawn start method; ``scheduler=ADDRESS`` (or a
  ``distributed`` cluster object) submits one Dask task per run. The run function is injected (``run_fn``), by
  default :func:`harness.run.api.execute_run`; it runs where the task runs and must be importable there.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from harness.errors import ExperimentError, HarnessError
from harness.experiments.config import Experiment, PlannedRun, load_experiment
from harness.experiments.sweepdir import (
    EXPERIMENT_FILE,
    open_store,
    read_sweep_experiment,
    store_path,
    write_sweep_files,
)
from harness.progress import ProgressEvent, ProgressFn

log = logging.getLogger(__name__)

RUNS_DIR = "runs"  # run directories (and execute_run's own index runs/runs.sqlite) under the sweep dir
RETRYABLE_STATUSES = frozenset({"crashed", "timeout", "oom", "bad_output"})

RunFn = Callable[[Any], Any]  # RunSpec -> RunRecord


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


class _Executor(Protocol):
    def submit(self, run: PlannedRun) -> Any: ...
    def completed(self, futures: list[Any]) -> Iterator[Any]: ...
    def result(self, future: Any) -> Any: ...
    def stop(self, futures: list[Any]) -> None: ...
    def close(self) -> None: ...


def call_run_fn(run_fn: RunFn, spec: Any) -> Any:
    """The task body on a worker: run one spec (top-level so that spawn and Dask can pickle it)."""
    return run_fn(spec)


def _kill_descendants() -> None:
    """SIGKILL every process below this one (a system started in its own session is still our descendant) and
    remove the containers this process runs (they belong to the Docker engine, not to us)."""
    try:
        import psutil

        for child in psutil.Process().children(recursive=True):
            try:
                child.kill()
            except psutil.Error:  # already gone
                continue
    except Exception:  # best effort while dying: nothing to report to
        pass
    docker_backend = sys.modules.get("harness.backends.docker")  # imported only if this process ran a container
    if docker_backend is not None:
        docker_backend.remove_running_containers()


def _pool_worker_init(parent_pid: int) -> None:
    """Initializer of local pool workers: Ctrl-C goes to the sweep process only (it stops the workers); SIGTERM
    from the sweep kills this worker's SLAM process tree first; a worker whose sweep died (SIGKILL) does the same
    within a second instead of lingering."""

    def die(signum: int, frame: Any) -> None:
        _kill_descendants()
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, die)

    def watch_parent() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                _kill_descendants()
                os._exit(1)

    threading.Thread(target=watch_parent, name="sweep-parent-watch", daemon=True).start()


def default_run_fn() -> RunFn:
    from harness.run.api import execute_run

    return execute_run


class _PoolExecutor:
    """concurrent.futures process pool with the spawn start method (no inherited locks or CUDA/threads state)."""

    def __init__(self, workers: int, run_fn: RunFn) -> None:
        self.run_fn = run_fn
        self.pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_pool_worker_init,
            initargs=(os.getpid(),),
        )

    def submit(self, run: PlannedRun) -> cf.Future:
        return self.pool.submit(call_run_fn, self.run_fn, run.spec)

    def completed(self, futures: list[Any]) -> Iterator[Any]:
        return cf.as_completed(futures)

    def result(self, future: Any) -> Any:
        return future.result()

    def stop(self, futures: list[Any]) -> None:
        for fut in futures:
            fut.cancel()
        # terminate the workers running a task: an interrupted sweep must not leave SLAM processes behind
        for proc in list(getattr(self.pool, "_processes", {}).values()):
            if proc.is_alive():
                proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self.pool.shutdown(wait=True)


class _DaskExecutor:
    """One Dask task per run on a distributed cluster (``pure=False``: every repeat is its own task)."""

    def __init__(self, scheduler: Any, run_fn: RunFn) -> None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - dask is an optional dependency
            raise ExperimentError(
                "--scheduler needs dask[distributed]", hint="pip install 'forest-slam-harness[dist]'"
            ) from exc
        self.run_fn = run_fn
        try:
            self.client = Client(scheduler, timeout="20s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ExperimentError(
                f"cannot reach the Dask scheduler {scheduler}: {exc}",
                field="scheduler",
                hint="start one with `dask scheduler` and workers with `dask worker tcp://HOST:8786`",
            ) from exc

    def submit(self, run: PlannedRun) -> Any:
        return self.client.submit(
            call_run_fn, self.run_fn, run.spec, key=f"harness-run-{run.key}-{time.time_ns()}", pure=False, retries=0
        )

    def completed(self, futures: list[Any]) -> Iterator[Any]:
        from distributed import as_completed

        return iter(as_completed(futures, loop=self.client.loop))

    def result(self, future: Any) -> Any:
        return future.result()

    def stop(self, futures: list[Any]) -> None:
        try:
            self.client.cancel(futures, force=True)
        finally:
            self.close()

    def close(self) -> None:
        self.client.close()


class _InProcessExecutor:
    """workers=0: run in this process, one after another (debugging; no isolation of the harness code)."""

    def __init__(self, run_fn: RunFn) -> None:
        self.run_fn = run_fn

    def submit(self, run: PlannedRun) -> _LazyFuture:
        return _LazyFuture(lambda: call_run_fn(self.run_fn, run.spec))

    def completed(self, futures: list[Any]) -> Iterator[Any]:
        return iter(futures)

    def result(self, future: Any) -> Any:
        return future.get()

    def stop(self, futures: list[Any]) -> None:
        return None

    def close(self) -> None:
        return None


class _LazyFuture:
    def __init__(self, fn: Callable[[], Any]) -> None:
        self.fn = fn

    def get(self) -> Any:
        return self.fn()


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """In the main thread, turn SIGTERM into KeyboardInterrupt for the duration (restored afterwards)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def plan_sweep(experiment: Experiment, sweep_dir: Path, base_dir: Path | None = None) -> list[PlannedRun]:
    """Expand the experiment for this sweep directory (run dirs under it) and refuse, before anything is written
    or run: unknown systems, parameters of any grid point that the system's Params model refuses (unknown name,
    wrong type; with did-you-mean suggestions), and datasets that do not exist or whose first frame does not
    match their calibration."""
    from harness.run.systems import canonical_system

    for system in experiment.systems:
        try:
            canonical_system(system)
        except HarnessError as exc:
            raise ExperimentError(str(exc.message), file=experiment.source, field="systems", expected=exc.expected,
                                  hint=exc.hint) from None  # fmt: skip
    check_grid_params(experiment)
    plan = experiment.plan(sweep_dir, base_dir=base_dir)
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
    from harness.datasets.catalog import CATALOG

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


def _catalog_data_present(name: str) -> bool:
    """False for a synthetic catalog dataset not generated yet (the first run generates it, with its progress);
    True for everything else (an unprepared dataset is refused by opening it)."""
    from harness.datasets.catalog import dataset_dir, parse_name

    parsed = parse_name(name)
    if parsed is None:
        return True
    entry, _ = parsed
    return entry.format != "synthetic" or dataset_dir(entry).exists()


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
    store = open_store(store_path(sweep_dir), check=True)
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
        executor = _make_executor(workers, scheduler, run_fn or default_run_fn())  # fails fast: no scheduler
        report: ProgressFn = progress or (lambda event: None)
        report(_event("start", len(plan), skipped, dict(result.counts)))
        _execute(todo, store, executor, result, report)
    finally:
        close = getattr(store, "close", None)
        if close:
            close()
    return result


def _make_executor(workers: int, scheduler: Any | None, run_fn: RunFn) -> _Executor:
    if scheduler is not None:
        return _DaskExecutor(scheduler, run_fn)
    if workers == 0:
        return _InProcessExecutor(run_fn)
    return _PoolExecutor(workers, run_fn)


def _execute(todo: list[PlannedRun], store: Any, executor: _Executor, result: SweepResult, report: ProgressFn) -> None:
    """Submit everything, commit each record as it arrives; on interrupt stop the rest and re-raise."""
    total = result.planned
    futures: list[Any] = []
    by_future: dict[int, PlannedRun] = {}
    try:
        with _sigterm_as_interrupt():
            for run in todo:
                fut = executor.submit(run)
                futures.append(fut)
                by_future[id(fut)] = run
            for fut in executor.completed(futures):
                run = by_future[id(fut)]
                try:
                    record = executor.result(fut)
                except Exception as exc:
                    message = f"{type(exc).__name__}: {exc}"
                    log.error("run %s (%s, repeat %d) raised %s", run.key, run.arm.arm_id, run.repeat, message,
                              exc_info=exc)
                    result.errors.append((run.key, message))
                    report(_event("error", total, result.skipped + result.executed, dict(result.counts),
                                      run.key, run.arm.arm_id, "error", message))
                    continue
                try:
                    store.add(record)  # one transaction: the run is durable from here on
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
                report(_event("done", total, result.skipped + result.executed, dict(result.counts),
                                  run.key, run.arm.arm_id, status))
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            result.interrupted = True
            log.warning("sweep interrupted: %d run(s) finished, %d not run", result.executed, result.remaining)
        executor.stop(futures)
        raise
    executor.close()
    report(_event("end", total, result.skipped + result.executed, dict(result.counts)))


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
