"""The library API of ``harness run``: a typed run specification in, a stored run record out.

``execute_run(spec)`` prepares the system's input, executes it through a backend with a timeout and memory limit,
collects and scores the output, writes the run directory ``<out_root>/<system>/<dataset>/<run-id>/`` and adds a
row to ``<out_root>/runs.sqlite``. A failing system never raises: the record's status says what happened. The data
types live in :mod:`harness.run.model` (below the rest of the run core) and are re-exported here.
"""

from __future__ import annotations

from harness.progress import ProgressFn
from harness.run.execute import run_once
from harness.run.model import InputOptions, RunRecord, RunSpec, default_backend

__all__ = ["InputOptions", "RunRecord", "RunSpec", "default_backend", "execute_run"]


def execute_run(spec: RunSpec, progress: ProgressFn | None = None) -> RunRecord:
    """Run ``spec`` once, write its run directory and store row, and return the record (never raises for a
    failing system; ``progress`` receives the generation of a synthetic dataset and the build of a default file
    the system reads beyond its dataset (its runner's resolved inputs) when they happen, then the frames the system
    has processed, task ``<system> on <dataset> (repeat N)``; raises HarnessError for an unusable spec: unknown
    system/dataset, bad parameters, missing backend)."""
    return run_once(spec, progress)
