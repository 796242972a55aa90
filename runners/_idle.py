"""Lockstep for a system that cannot say when its back end is done: wait until all its other threads are idle.

The pyorbslam3 wheel exposes no local-mapping state, so the ORB-SLAM3 child uses this generic rule after each
frame: every thread of the process other than the caller's (and the ones it names, e.g. an image prefetcher) must
be off the CPU and not runnable, and together have used at most ``busy_fraction`` of the CPU over ``window_s``.
ORB-SLAM3's mapping threads poll their queues (``usleep(3000)`` in LocalMapping::Run, ``usleep(5000)`` in
LoopClosing::Run), so a window of 10 ms sees each wake at least once: a queued keyframe is noticed and its
processing shows as a runnable thread or as CPU time. A thread that is runnable but waiting for a core (a loaded
machine) counts as busy, which is what makes the rule independent of the machine's load.

Per-thread CPU time comes from the Linux per-thread CPU-time clock (``clock_gettime`` on the clock id the kernel
derives from a thread id, nanoseconds); the run state from ``/proc/self/task/<tid>/stat``.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass

_TASKS = "/proc/self/task"


def thread_cpu_clock(tid: int) -> int:
    """The clock id of thread ``tid``'s CPU time (Linux: CPUCLOCK_SCHED | CPUCLOCK_PERTHREAD_MASK on ~tid << 3)."""
    return ((~tid) << 3) | 6


def _thread_sample(tid: int) -> tuple[int, bool] | None:
    """(CPU time in ns, runnable) of a thread of this process, None when it has gone."""
    try:
        with open(f"{_TASKS}/{tid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
        return time.clock_gettime_ns(thread_cpu_clock(tid)), state == b"R"
    except (OSError, IndexError):
        return None


@dataclass
class IdleWaitStats:
    """What the waits cost: seconds waited, number of waits, and waits that gave up at ``max_wait_s``."""

    waited_s: float = 0.0
    n_waits: int = 0
    gave_up: int = 0


class ThreadIdleWaiter:
    """Blocks until the process's other threads are idle (module docstring). ``exclude``: thread ids (native)
    never waited for besides the caller's own."""

    def __init__(self, exclude: Iterable[int] = (), *, window_s: float = 0.010, busy_fraction: float = 0.05,
                 poll_s: float = 0.001, max_wait_s: float = 60.0) -> None:
        self.exclude = set(exclude)
        self.window_s, self.busy_fraction, self.poll_s, self.max_wait_s = window_s, busy_fraction, poll_s, max_wait_s
        self.stats = IdleWaitStats()

    def _sample(self) -> tuple[dict[int, int], bool]:
        own = self.exclude | {threading.get_native_id()}
        cpu: dict[int, int] = {}
        running = False
        for name in os.listdir(_TASKS):
            tid = int(name)
            if tid in own:
                continue
            sample = _thread_sample(tid)
            if sample is not None:
                cpu[tid], runnable = sample
                running |= runnable
        return cpu, running

    def wait(self) -> float:
        """Wait until idle (at most ``max_wait_s``, then give up and count it); returns the seconds waited."""
        start = time.perf_counter()
        window_start, base = start, self._sample()[0]
        while True:
            time.sleep(self.poll_s)
            now = time.perf_counter()
            cpu, running = self._sample()
            if running:
                window_start, base = now, cpu
            elif now - window_start >= self.window_s:
                used_ns = sum(cpu[t] - base.get(t, cpu[t]) for t in cpu)
                if used_ns <= self.busy_fraction * (now - window_start) * 1e9:
                    break
                window_start, base = now, cpu
            if now - start > self.max_wait_s:
                self.stats.gave_up += 1
                break
        waited = time.perf_counter() - start
        self.stats.waited_s += waited
        self.stats.n_waits += 1
        return waited
