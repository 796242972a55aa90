"""The CLI's one progress display: draws the library's :class:`~harness.progress.ProgressEvent` s with rich, one
line per task name (a bar when the total is known, a spinner when it is not), on stderr."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.filesize import decimal
from rich.progress import (
    BarColumn,
    Progress,
    SpinnerColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from rich.text import Text

from harness.progress import ProgressEvent

_STATUS_COLOUR = {"ok": "green", "lost": "yellow", "late_init": "yellow", "not_initialised": "yellow",
                  "diverged": "yellow"}


class _SpinnerWhileUnknown(SpinnerColumn):
    """A spinner for a task whose total is unknown; blank beside a bar that has one."""

    def render(self, task: Task) -> Any:
        return super().render(task) if task.total is None else Text(" ")


class ProgressDisplay:
    """A context manager whose instance is a :data:`~harness.progress.ProgressFn`.

    ``transient`` removes the bars when done (run, generation, vocabulary); sweeps keep theirs. A sweep's events
    (:class:`~harness.experiments.sweep.run.SweepEvent`) show the status counts beside the bar and print a line for
    each run that raised.
    """

    def __init__(self, console: Console | None = None, transient: bool = True, enabled: bool = True):
        self.console = console or Console(stderr=True)
        self.enabled = enabled
        self._progress = Progress(
            _SpinnerWhileUnknown(), TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[count]}"),
            TimeElapsedColumn(), TextColumn("{task.fields[detail]}"), console=self.console, transient=transient,
        )  # fmt: skip
        self._tasks: dict[str, TaskID] = {}

    def __call__(self, event: ProgressEvent) -> None:
        detail = _sweep_detail(event) if hasattr(event, "counts") else (event.detail or "")
        count = _count(event)
        task = self._tasks.get(event.task)
        if task is None:
            task = self._tasks[event.task] = self._progress.add_task(event.task, total=event.total, detail=detail,
                                                                     count=count)  # fmt: skip
        self._progress.update(task, completed=event.done, total=event.total, detail=detail, count=count)
        message = getattr(event, "message", None)
        if getattr(event, "kind", None) == "error" and message:
            self._progress.console.print(f"[red]run {getattr(event, 'arm_id', '?')} failed to execute:[/red] "
                                         f"{message}", highlight=False)  # fmt: skip

    @property
    def _drawn(self) -> bool:
        """Whether the bars are drawn: on a terminal; elsewhere only bars that stay (a transient display on a
        pipe would leave nothing but a blank line before the command's own output)."""
        return self.enabled and (self.console.is_terminal or not self._progress.live.transient)

    def __enter__(self) -> ProgressDisplay:
        if self._drawn:
            self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._drawn:
            self._progress.stop()

    @property
    def callback(self) -> ProgressDisplay | None:
        """This display as a progress callback, or None when disabled (``--quiet``)."""
        return self if self.enabled else None

    def print(self, *objects: Any, **kwargs: Any) -> None:
        """Print above the bars (the display's console)."""
        self._progress.console.print(*objects, **kwargs)


def _count(event: ProgressEvent) -> str:
    """``done/total`` (sizes for bytes; ``done`` alone when the total is unknown)."""
    if event.unit == "bytes":
        return decimal(event.done) + ("" if event.total is None else f"/{decimal(event.total)}")
    return str(event.done) if event.total is None else f"{event.done}/{event.total}"


def _sweep_detail(event: Any) -> str:
    """The status counts of a sweep event, coloured, with the runs skipped as already finished."""
    counts: dict[str, int] = event.counts
    text = "  ".join(f"[{_STATUS_COLOUR.get(s, 'red')}]{s} {n}[/]" for s, n in sorted(counts.items()))
    skipped = event.done - sum(counts.values())
    if skipped:
        text += f"  [dim]skipped {skipped}[/]"
    return text
