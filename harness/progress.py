"""The one progress callback type of the library.

Every library function that reports progress takes ``progress: ProgressFn | None`` and calls it with a
:class:`ProgressEvent`; drawing it (bars, spinners) is the CLI's job (``harness/cli/progress.py``). Events of one
task share its ``task`` name, so a drawer keeps one bar per name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class ProgressEvent:
    """``done`` of ``total`` units of ``task`` (frames, images, archive members, bytes, runs); ``total`` is None
    when unknown. ``detail`` is an optional short note shown beside the bar; ``unit`` is ``"bytes"`` for byte
    counts (drawn as sizes), else None (a count)."""

    task: str
    done: int
    total: int | None = None
    detail: str | None = None
    unit: str | None = None


#: A progress callback: receives every event of every task it was handed to.
ProgressFn = Callable[[ProgressEvent], None]


def report(progress: ProgressFn | None, task: str, done: int, total: int | None = None,
           detail: str | None = None, unit: str | None = None) -> None:
    """Send ``ProgressEvent(task, done, total, detail, unit)`` to ``progress`` (nothing when it is None)."""
    if progress:
        progress(ProgressEvent(task, done, total, detail, unit))

