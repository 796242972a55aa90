"""The per-frame appearance table (appearance.csv), its summary (summary.json) and the as-of join onto other frame
times."""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.appearance.names import COLUMNS, STATISTICS
from harness.appearance.tracker import FrameStats
from harness.errors import DatasetError

SUMMARY_FIELDS = ("n", "median", "q1", "q3", "p5", "p95", "min", "max", "mean")


@dataclass(frozen=True)
class AppearanceTable:
    """Columns of appearance.csv as arrays: ``index`` int64 (-1 for no frame), ``timestamp_s`` float64 seconds, and one
    float64 array per statistic in ``values`` with NaN where the CSV cell is empty."""

    index: np.ndarray
    timestamp_s: np.ndarray
    values: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.index)

    def column(self, name: str) -> np.ndarray:
        if name == "index":
            return self.index
        if name == "timestamp":
            return self.timestamp_s
        return self.values[name]

    def row(self, i: int) -> dict[str, float | int | None]:
        """Row ``i`` with the appearance.csv column names; None for empty cells."""
        out: dict[str, float | int | None] = {
            "index": int(self.index[i]) if self.index[i] >= 0 else None,
            "timestamp": None if math.isnan(self.timestamp_s[i]) else float(self.timestamp_s[i]),
        }
        for name in STATISTICS:
            v = float(self.values[name][i])
            out[name] = None if math.isnan(v) else (int(v) if name == "sift_matches" else v)
        return out

    def rows(self) -> list[dict[str, float | int | None]]:
        return [self.row(i) for i in range(len(self))]

    @classmethod
    def from_rows(cls, rows: Iterable[FrameStats]) -> AppearanceTable:
        rows = list(rows)
        nan = float("nan")
        values = {
            name: np.array([nan if getattr(r, name) is None else float(getattr(r, name)) for r in rows],
                           dtype=np.float64)
            for name in STATISTICS
        }
        return cls(
            index=np.array([r.index for r in rows], dtype=np.int64),
            timestamp_s=np.array([r.timestamp_s for r in rows], dtype=np.float64),
            values=values,
        )


def _cell(name: str, value: float | None) -> str:
    if value is None:
        return ""
    if name in ("index", "sift_matches"):
        return str(int(value))
    return repr(float(value))  # shortest repr that round-trips exactly


def format_row(row: FrameStats) -> list[str]:
    return [_cell(c, v) for c, v in row.as_dict().items()]


def write_appearance_csv(path: Path, rows: Iterable[FrameStats]) -> Path:
    """Write appearance.csv atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(COLUMNS)
            for row in rows:
                writer.writerow(format_row(row))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_appearance_csv(path: Path) -> AppearanceTable:
    """Read an appearance.csv written by :func:`write_appearance_csv` (exact round trip of every value)."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError("appearance table not found", file=path,
                           expected="appearance.csv from `harness appearance run`")
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or tuple(header) != COLUMNS:
            raise DatasetError(
                f"unexpected header {header}", file=path, field="header", expected=",".join(COLUMNS)
            )
        cols: list[list[float]] = [[] for _ in COLUMNS]
        for lineno, rec in enumerate(reader, 2):
            if len(rec) != len(COLUMNS):
                raise DatasetError(f"line {lineno}: {len(rec)} fields", file=path, expected=f"{len(COLUMNS)} fields")
            for j, cell in enumerate(rec):
                try:
                    cols[j].append(float(cell) if cell else math.nan)
                except ValueError:
                    raise DatasetError(
                        f"line {lineno}: '{cell}' is not a number", file=path, field=COLUMNS[j]
                    ) from None
    if any(math.isnan(v) for v in cols[0]) or any(math.isnan(v) for v in cols[1]):
        raise DatasetError("empty index or timestamp", file=path, field="index/timestamp")
    return AppearanceTable(
        index=np.array(cols[0], dtype=np.int64),
        timestamp_s=np.array(cols[1], dtype=np.float64),
        values={name: np.array(cols[j + 2], dtype=np.float64) for j, name in enumerate(STATISTICS)},
    )


def describe(values: np.ndarray) -> dict[str, float | int | None]:
    """n, median, q1, q3, p5, p95, min, max, mean of the non-NaN values (numpy linear percentiles); None if n = 0."""
    v = values[~np.isnan(values)]
    if len(v) == 0:
        return {"n": 0, **{k: None for k in SUMMARY_FIELDS[1:]}}
    p5, q1, median, q3, p95 = np.percentile(v, [5, 25, 50, 75, 95])
    return {
        "n": len(v),
        "median": float(median),
        "q1": float(q1),
        "q3": float(q3),
        "p5": float(p5),
        "p95": float(p95),
        "min": float(v.min()),
        "max": float(v.max()),
        "mean": float(v.mean()),
    }


def summarise(table: AppearanceTable) -> dict[str, dict[str, float | int | None]]:
    """Per statistic, :func:`describe` of its column."""
    return {name: describe(table.values[name]) for name in STATISTICS}


def write_summary_json(path: Path, summary: dict[str, Any]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)
    return path


def join_by_timestamp(table: AppearanceTable, timestamps_s: np.ndarray, tolerance_s: float = 1e-6) -> AppearanceTable:
    """As-of join: for each query time, the row of the last kept frame with timestamp <= t (+ ``tolerance_s``).

    The result has one row per query, aligned with ``timestamps_s``; its ``index`` and ``timestamp_s`` are those of
    the matched appearance frame (-1 and NaN before the first kept frame, where every statistic is NaN). With a table
    computed on every frame (``fps=None, skip=0``) each frame of the same sequence matches itself.
    """
    t = np.asarray(timestamps_s, dtype=np.float64)
    pos = np.searchsorted(table.timestamp_s, t + tolerance_s, side="right") - 1
    found = pos >= 0
    safe = np.where(found, pos, 0)
    nan = np.full(len(t), np.nan)
    if len(table) == 0:
        return AppearanceTable(np.full(len(t), -1, dtype=np.int64), nan, {n: nan.copy() for n in STATISTICS})
    return AppearanceTable(
        index=np.where(found, table.index[safe], -1),
        timestamp_s=np.where(found, table.timestamp_s[safe], np.nan),
        values={n: np.where(found, table.values[n][safe], np.nan) for n in STATISTICS},
    )
