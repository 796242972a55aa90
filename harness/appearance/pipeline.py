"""Library API: stream a Sequence through skip -> resample -> grey -> crop and compute the statistics."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.appearance.parallel import appearance_task, parallel_statistics, plan_chunks
from harness.appearance.settings import CONVENTIONS, AppearanceSettings, kept_frames
from harness.appearance.table import (
    AppearanceTable,
    summarise,
    write_appearance_csv,
    write_summary_json,
)
from harness.appearance.tracker import AppearanceTracker, FrameStats
from harness.datasets.sequence import Sequence
from harness.progress import ProgressFn, report

log = logging.getLogger(__name__)

APPEARANCE_CSV = "appearance.csv"
SUMMARY_JSON = "summary.json"


def iter_statistics(kept: Sequence, progress: ProgressFn | None = None) -> Iterator[FrameStats]:
    """Serial: one row per frame of ``kept`` (already prepared with :func:`kept_frames`), in order."""
    tracker = AppearanceTracker()
    n = len(kept)
    task = appearance_task(kept)
    for done, frame in enumerate(kept, 1):
        yield tracker.update(frame.index, frame.timestamp_s, frame.image)
        report(progress, task, done, n)


def stream_statistics(
    seq: Sequence, settings: AppearanceSettings, workers: int = 1, progress: ProgressFn | None = None
) -> Iterator[FrameStats]:
    """Rows for every kept frame of ``seq``; ``workers`` > 1 uses forked processes (identical output)."""
    kept = kept_frames(seq, settings)
    if workers > 1 and len(plan_chunks(len(kept), workers)) > 1:
        return parallel_statistics(seq, settings, workers, progress)
    return iter_statistics(kept, progress)


@dataclass(frozen=True)
class AppearanceResult:
    """The table, its summary (the content of summary.json) and where they were written (None if not)."""

    table: AppearanceTable
    summary: dict[str, Any]
    appearance_csv: Path | None = None
    summary_json: Path | None = None


def build_summary(seq: Sequence, settings: AppearanceSettings, table: AppearanceTable) -> dict[str, Any]:
    """summary.json: source, settings, the fixed conventions and per-statistic
    n/median/quartiles/p5/p95/min/max/mean."""
    return {
        "name": seq.name or Path(seq.source.path).name,
        "source": str(seq.source.path),
        "n_source_frames": len(seq),
        "n_frames": len(table),
        "n_contrast_undefined": int((table.values["contrast"] != table.values["contrast"]).sum()),
        "settings": settings.model_dump(mode="json"),
        "conventions": CONVENTIONS,
        "statistics": summarise(table),
    }


def run_appearance(
    seq: Sequence,
    settings: AppearanceSettings,
    out_dir: Path | None = None,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> AppearanceResult:
    """Compute the statistics of ``seq``; with ``out_dir``, write appearance.csv (streamed) and summary.json into it."""
    rows: list[FrameStats] = []

    def collect() -> Iterator[FrameStats]:
        for row in stream_statistics(seq, settings, workers, progress):
            rows.append(row)
            yield row

    appearance_csv = summary_json = None
    if out_dir is not None:
        appearance_csv = write_appearance_csv(Path(out_dir) / APPEARANCE_CSV, collect())
    else:
        for _ in collect():
            pass
    table = AppearanceTable.from_rows(rows)
    summary = build_summary(seq, settings, table)
    if out_dir is not None:
        summary_json = write_summary_json(Path(out_dir) / SUMMARY_JSON, summary)
    log.info("appearance statistics of %s: %d frames", summary["name"], len(table))
    return AppearanceResult(table, summary, appearance_csv, summary_json)
