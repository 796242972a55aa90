"""Process-parallel statistics over chunks of the kept-frame stream that overlap by one frame.

Chunk k covers kept frames [start_k, stop_k); its worker also processes frame start_k - 1 so that the pair
(start_k - 1, start_k) is computed from the same two frames as in the serial run, and drops that frame's row. Every
statistic depends only on the two frames of its pair, so the concatenated rows equal the serial run exactly.

Workers are spawned fresh (OpenCV single-threaded in each) and receive the source Sequence and the settings by
pickling; a Sequence that cannot be pickled (e.g. one carrying crop closures) is inherited by forked workers
instead, which keep OpenCV's own threading (changing it after a fork deadlocks OpenCV).
"""

from __future__ import annotations

import itertools
import logging
import math
import multiprocessing as mp
import pickle
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor

import cv2

from harness.appearance.settings import AppearanceSettings, kept_frames
from harness.appearance.tracker import AppearanceTracker, FrameStats
from harness.datasets.sequence import Sequence
from harness.errors import HarnessError
from harness.progress import ProgressFn, report

log = logging.getLogger(__name__)


def appearance_task(seq: Sequence) -> str:
    """The progress task name of the statistics of ``seq`` (frames done of the kept frames)."""
    return f"appearance {seq.name}" if seq.name else "appearance"


MIN_CHUNK = 16
CHUNKS_PER_WORKER = 2  # few chunks: a sequential reader (video) decodes from the start to each chunk

_KEPT: Sequence | None = None  # the kept-frame sequence of this worker


def plan_chunks(n_frames: int, workers: int, min_chunk: int = MIN_CHUNK) -> list[tuple[int, int]]:
    """Split [0, n_frames) into contiguous chunks (start, stop): about ``CHUNKS_PER_WORKER`` per worker, each at
    least ``min_chunk`` frames (each chunk costs one extra frame's features)."""
    if n_frames <= 0:
        return []
    n_chunks = max(1, min(workers * CHUNKS_PER_WORKER, n_frames // max(min_chunk, 1)))
    size = math.ceil(n_frames / n_chunks)
    return [(a, min(a + size, n_frames)) for a in range(0, n_frames, size)]


def run_chunk(kept: Sequence, start: int, stop: int) -> list[FrameStats]:
    """Rows of kept frames [start, stop), computed with the one-frame overlap.

    The overlap is the last frame before the chunk that decodes: if that frame is unreadable (and the sequence
    allows skipping it), the worker steps back further, exactly as the serial run pairs across the gap.
    """
    first_index = int(kept.source_indices[start])
    lo = start
    while True:
        lo = max(lo - 1, 0)
        frames = iter(kept.skip(lo).head(stop - lo))
        first = next(frames, None)
        if first is None or first.index < first_index or lo == 0:
            break
    tracker = AppearanceTracker()
    rows = []
    for f in itertools.chain([first] if first is not None else [], frames):
        row = tracker.update(f.index, f.timestamp_s, f.image)
        if f.index >= first_index:
            rows.append(row)
    return rows


def _init_worker(seq: Sequence, settings: AppearanceSettings, set_threads: bool) -> None:
    global _KEPT
    if set_threads:
        cv2.setNumThreads(1)
    _KEPT = kept_frames(seq, settings)


def _worker_chunk(bounds: tuple[int, int]) -> list[FrameStats]:
    if _KEPT is None:  # pragma: no cover - only if the initializer did not run
        raise RuntimeError("worker has no sequence")
    return run_chunk(_KEPT, *bounds)


def _context(seq: Sequence) -> tuple[mp.context.BaseContext, bool]:
    """spawn when ``seq`` pickles (clean workers, OpenCV set to one thread), else fork (inherits ``seq``)."""
    try:
        pickle.dumps(seq)
    except Exception as exc:  # any pickling failure means: inherit instead
        if "fork" not in mp.get_all_start_methods():
            raise HarnessError(
                f"the sequence cannot be sent to worker processes ({exc})", hint="use --workers 1"
            ) from None
        log.info("sequence does not pickle (%s): forking workers", exc)
        return mp.get_context("fork"), False
    return mp.get_context("spawn"), True


def parallel_statistics(
    seq: Sequence, settings: AppearanceSettings, workers: int, progress: ProgressFn | None = None
) -> Iterator[FrameStats]:
    """Rows of every kept frame of ``seq`` in order, computed by ``workers`` processes (identical to serial)."""
    n = len(kept_frames(seq, settings))
    chunks = plan_chunks(n, workers)
    done = 0
    ctx, set_threads = _context(seq)
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(seq, settings, set_threads)
    ) as ex:
        futures: list[Future[list[FrameStats]]] = [ex.submit(_worker_chunk, c) for c in chunks]
        try:
            for fut in futures:
                rows = fut.result()
                done += len(rows)
                report(progress, appearance_task(seq), done, n)
                yield from rows
        finally:
            for fut in futures:
                fut.cancel()
