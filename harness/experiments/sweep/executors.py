"""Where a sweep's runs execute: a spawn process pool (whose workers die with the sweep), a Dask cluster, or
this process; each runs the injected run function on one RunSpec (:func:`harness.run.api.execute_run` by default).
A pool worker leaves a marker per run (its pid) under the sweep's ``.running`` folder, so that the run a dead
worker had is known."""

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
from pathlib import Path
from typing import Any, Protocol

from harness.errors import ExperimentError
from harness.experiments.config import PlannedRun

log = logging.getLogger(__name__)

RUNNING_DIR = ".running"  # one marker per run on a pool worker (its pid), to tell which run a dead worker had
RunFn = Callable[[Any], Any]  # RunSpec -> RunRecord


class Executor(Protocol):
    def submit(self, run: PlannedRun) -> Any: ...
    def completed(self, futures: list[Any]) -> Iterator[Any]: ...
    def result(self, future: Any) -> Any: ...
    def stop(self, futures: list[Any]) -> None: ...
    def rebuild(self) -> None: ...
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
    docker_backend = sys.modules.get("harness.run.backends.docker")  # imported only if this process ran a container
    if docker_backend is not None:
        docker_backend.remove_running_containers()
    partial = sys.modules.get("harness.run.partial")  # the unfinished run folder of the run it was stopped in
    if partial is not None:
        partial.remove_held()


def _pool_worker_init(parent_pid: int) -> None:
    """Initializer of local pool workers: Ctrl-C goes to the sweep process only (it stops the workers); SIGTERM
    from the sweep kills this worker's SLAM process tree first; a worker whose sweep died (SIGKILL) does the same
    within a second instead of lingering."""

    def die(signum: int, frame: Any) -> None:
        _kill_descendants()
        if _CURRENT_MARKER:  # ended by the sweep or its broken pool: this run was not the cause
            Path(_CURRENT_MARKER[0]).unlink(missing_ok=True)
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


class WorkerDied(Exception):
    """A pool worker died (killed by the OOM killer or a signal) while the pool had this run: ``started`` says
    whether the run was on the worker that died (else it was queued or on a worker the broken pool ended)."""

    def __init__(self, reason: str, started: bool) -> None:
        super().__init__(reason)
        self.reason, self.started = reason, started


#: The marker of the run on this pool worker (empty between runs): removed when the worker is told to die.
_CURRENT_MARKER: list[str] = []


def _pool_task(run_fn: RunFn, spec: Any, marker: str) -> Any:
    """The task body on a pool worker: ``marker`` (a file) names this worker's pid while the run is on it; it is
    left behind only by a worker that died of something else than the sweep's SIGTERM."""
    Path(marker).write_text(str(os.getpid()))
    _CURRENT_MARKER[:] = [marker]
    try:
        return call_run_fn(run_fn, spec)
    finally:
        _CURRENT_MARKER.clear()
        Path(marker).unlink(missing_ok=True)


class PoolExecutor:
    """concurrent.futures process pool with the spawn start method (no inherited locks or CUDA/threads state).

    A worker that dies breaks the pool: the run it had is reported as :class:`WorkerDied` with ``started`` (its
    marker names the dead pid), the others as not started, and :meth:`rebuild` starts a new pool for them."""

    def __init__(self, workers: int, run_fn: RunFn, marker_dir: Path) -> None:
        self.run_fn, self.workers, self.marker_dir = run_fn, workers, marker_dir
        marker_dir.mkdir(parents=True, exist_ok=True)
        self.pool = self._new_pool()
        self._seen: dict[int, Any] = {}  # pid -> multiprocessing.Process of every worker of this pool
        self._markers: dict[int, Path] = {}

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_pool_worker_init,
            initargs=(os.getpid(),),
        )

    def submit(self, run: PlannedRun) -> cf.Future:
        marker = self.marker_dir / run.key
        marker.unlink(missing_ok=True)
        fut = self.pool.submit(_pool_task, self.run_fn, run.spec, str(marker))
        self._markers[id(fut)] = marker
        self._seen.update(getattr(self.pool, "_processes", {}) or {})
        return fut

    def completed(self, futures: list[Any]) -> Iterator[Any]:
        return cf.as_completed(futures)

    def result(self, future: Any) -> Any:
        marker = self._markers.pop(id(future), None)
        try:
            return future.result()
        except cf.process.BrokenProcessPool:
            raise self._died(marker) from None

    def _died(self, marker: Path | None) -> WorkerDied:
        """Whether ``marker``'s run was on the worker that died (its marker is still there once every worker of
        the broken pool has exited: the others remove theirs when the pool ends them), and how it died."""
        self._seen.update(getattr(self.pool, "_processes", {}) or {})
        for proc in self._seen.values():
            proc.join(timeout=10)
        try:
            pid = int(marker.read_text()) if marker is not None and marker.is_file() else None
        except (OSError, ValueError):
            pid = None
        if marker is not None:
            marker.unlink(missing_ok=True)
        proc = self._seen.get(pid) if pid is not None else None
        how = _exit_text(proc.exitcode) if proc is not None and proc.exitcode is not None else "it vanished"
        reason = f"the sweep's pool worker running it died ({how}: the out-of-memory killer, or a kill from outside)"
        return WorkerDied(reason, started=proc is not None)

    def rebuild(self) -> None:
        """A new pool in place of a broken one (its workers are gone: the broken pool ended them)."""
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool, self._seen = self._new_pool(), {}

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


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


class DaskExecutor:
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

    def rebuild(self) -> None:
        return None

    def stop(self, futures: list[Any]) -> None:
        try:
            self.client.cancel(futures, force=True)
        finally:
            self.close()

    def close(self) -> None:
        self.client.close()


class InProcessExecutor:
    """workers=0: run in this process, one after another (debugging; no isolation of the harness code)."""

    def __init__(self, run_fn: RunFn) -> None:
        self.run_fn = run_fn

    def submit(self, run: PlannedRun) -> LazyFuture:
        return LazyFuture(lambda: call_run_fn(self.run_fn, run.spec))

    def completed(self, futures: list[Any]) -> Iterator[Any]:
        return iter(futures)

    def result(self, future: Any) -> Any:
        return future.get()

    def stop(self, futures: list[Any]) -> None:
        return None

    def rebuild(self) -> None:
        return None

    def close(self) -> None:
        return None


class LazyFuture:
    def __init__(self, fn: Callable[[], Any]) -> None:
        self.fn = fn

    def get(self) -> Any:
        return self.fn()


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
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



def make_executor(workers: int, scheduler: Any | None, run_fn: RunFn, sweep_dir: Path) -> Executor:
    if scheduler is not None:
        return DaskExecutor(scheduler, run_fn)
    if workers == 0:
        return InProcessExecutor(run_fn)
    return PoolExecutor(workers, run_fn, sweep_dir / RUNNING_DIR)


