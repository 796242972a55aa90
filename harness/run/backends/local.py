"""The local backend: the system runs as a child process in its own process group.

Limits: a wall-clock timeout (the whole group is killed: SIGTERM, then SIGKILL after a grace period) and a memory
limit enforced by a watchdog that polls the resident memory of the child and its descendants (SIGKILL of the group
when the sum exceeds the limit), with ``RLIMIT_AS`` as a generous backstop (virtual size is far above resident size
for multi-threaded C++ systems, so it cannot be the limit itself). An allocation failure reported by the child
(Python ``MemoryError``, C++ ``std::bad_alloc``) also counts as out of memory. A crash or a hang of the child never
raises here: the outcome records it.

The run dies with the harness: the child gets a parent-death signal and a guard process ends its group should the
harness be killed (:mod:`harness.run.backends.guard`); an exception in the harness while it waits (Ctrl-C, SIGTERM
turned into KeyboardInterrupt) kills the group before it propagates.
"""

from __future__ import annotations

import logging
import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import psutil

from harness.errors import RunnerError
from harness.run.backends.guard import DeathGuard, die_with_parent
from harness.run.contract import ExecOutcome, ExecRequest

log = logging.getLogger(__name__)

OOM_MARKERS = ("MemoryError", "std::bad_alloc", "Cannot allocate memory", "out of memory")


def _tree_rss_bytes(root: psutil.Process, children: list[psutil.Process]) -> int:
    total = 0
    for proc in (root, *children):
        try:
            total += proc.memory_info().rss
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return total


def _vm_hwm_bytes(pid: int) -> int:
    """The process's resident high-water mark since exec (``VmHWM`` in /proc/PID/status), 0 if unreadable."""
    try:
        with open(f"/proc/{pid}/status", "rb") as fh:
            for line in fh:
                if line.startswith(b"VmHWM:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _kill_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _stderr_says_oom(path: Path, tail_bytes: int = 16384) -> bool:
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - tail_bytes))
            tail = fh.read().decode(errors="replace")
    except OSError:
        return False
    return any(marker in tail for marker in OOM_MARKERS)


class LocalBackend:
    """Runs :class:`ExecRequest` argv as a child process; ``poll_s`` is the watchdog period (seconds)."""

    name = "local"

    def __init__(self, poll_s: float = 0.05, grace_s: float = 2.0, backstop_factor: float = 4.0):
        self.poll_s = poll_s
        self.grace_s = grace_s
        self.backstop_factor = backstop_factor

    def execute(self, req: ExecRequest) -> ExecOutcome:
        workdir = Path(req.workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        stdout_path, stderr_path = workdir / "stdout.log", workdir / "stderr.log"
        env = {**os.environ, **req.env}
        if req.cpus:
            env.setdefault("OMP_NUM_THREADS", str(max(1, int(req.cpus))))
        limit_bytes = int(req.memory_limit_mb) * 1024 * 1024
        start = time.monotonic()
        with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err, DeathGuard() as guard:
            try:
                proc = subprocess.Popen(
                    req.argv, cwd=workdir, env=env, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                    start_new_session=True, preexec_fn=die_with_parent(),
                )  # fmt: skip
            except (FileNotFoundError, PermissionError) as exc:
                raise RunnerError(f"cannot start '{req.argv[0]}': {exc}", field="argv") from None
            guard.watch_group(proc.pid)
            try:
                backstop = int(max(limit_bytes * self.backstop_factor, limit_bytes + 4 * 1024**3))
                resource.prlimit(proc.pid, resource.RLIMIT_AS, (backstop, backstop))
            except (OSError, ValueError) as exc:  # the child may already have exited
                log.debug("prlimit failed: %s", exc)
            try:
                status, timed_out, killed_oom, peak, cpu_s = self._watch(proc, req.timeout_s, limit_bytes, start)
            except BaseException:  # interrupted: the system must not outlive the run
                _kill_group(proc.pid, signal.SIGKILL)
                proc.wait()
                raise
        wall = time.monotonic() - start
        exit_code = os.waitstatus_to_exitcode(status)
        sig = -exit_code if exit_code < 0 else None
        peak_mb = peak / (1024 * 1024) if peak else None
        oom = killed_oom or (not timed_out and exit_code != 0 and _stderr_says_oom(stderr_path))
        return ExecOutcome(
            exit_code=None if sig is not None else exit_code,
            signal=sig,
            timed_out=timed_out,
            oom=oom,
            wall_s=wall,
            peak_rss_mb=peak_mb,
            stdout_path=stdout_path,
            stderr_path=stderr_path,
            cpu_s=cpu_s,
        )

    def _watch(
        self, proc: subprocess.Popen, timeout_s: float, limit_bytes: int, start: float
    ) -> tuple[int, bool, bool, int, float]:
        """Poll until the child exits; kill its group on timeout or memory excess. Returns the wait status,
        timed_out, killed for memory, the peak resident bytes (sampled tree sum or the child's VmHWM) and the
        child's CPU time in seconds (user + system of all its threads and reaped children, from wait4)."""
        pid = proc.pid
        try:
            root = psutil.Process(pid)
        except psutil.NoSuchProcess:
            root = None
        children: list[psutil.Process] = []
        next_children = 0.0
        timed_out = killed_oom = False
        kill_deadline: float | None = None
        peak = 0
        poll = 0.005  # start fast so short runs end promptly, back off to poll_s
        while True:
            hwm = _vm_hwm_bytes(pid)  # read before reaping: gone afterwards
            wpid, status, usage = os.wait4(pid, os.WNOHANG)
            if wpid == pid:
                proc.returncode = os.waitstatus_to_exitcode(status)
                _kill_group(pid, signal.SIGKILL)  # leftover grandchildren of this run's group
                return status, timed_out, killed_oom, max(peak, hwm), usage.ru_utime + usage.ru_stime
            now = time.monotonic()
            if root is not None and kill_deadline is None:
                if now >= next_children:
                    try:
                        children = root.children(recursive=True)
                    except psutil.NoSuchProcess:
                        children = []
                    next_children = now + 0.5
                rss = _tree_rss_bytes(root, children)
                peak = max(peak, rss, _vm_hwm_bytes(pid))
                if rss > limit_bytes:
                    log.info("pid %d uses %.0f MiB > limit %.0f MiB: killing", pid, rss / 2**20, limit_bytes / 2**20)
                    killed_oom = True
                    _kill_group(pid, signal.SIGKILL)
                    kill_deadline = now
            if kill_deadline is None and now - start > timeout_s:
                log.info("pid %d exceeded %.1f s: killing its process group", pid, timeout_s)
                timed_out = True
                _kill_group(pid, signal.SIGTERM)
                kill_deadline = now + self.grace_s
            elif kill_deadline is not None and now >= kill_deadline:
                _kill_group(pid, signal.SIGKILL)
                kill_deadline = float("inf")
            time.sleep(poll)
            poll = min(self.poll_s, poll * 2)
