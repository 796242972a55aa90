"""A sweep report's ``runs.csv``: one row per finished run with what a table of results quotes.

Columns :data:`RUN_TABLE_COLUMNS`: the arm, system, dataset, repeat and the parameters that vary (``params``, as
``key=value;...``), the status and ``failure``, then ``tracked_fraction``, ``correct_fraction``, ``ate_sim3_rmse``
(m), ``scale_drift_pct_per_100m``, ``runtime_s`` and ``cpu_s`` (s), ``load_average`` and ``pacing``. Empty cells where
a value is unknown. Files in the repository that docs quote (``experiments/results/``) are in this format, so a
test can check every number a document cites against its file.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

RUN_TABLE = "runs.csv"
RUN_TABLE_MD = "runs.md"
RUN_TABLE_COLUMNS = (
    "arm", "system", "dataset", "repeat", "params", "status", "failure", "tracked_fraction", "correct_fraction",
    "ate_sim3_rmse", "scale_drift_pct_per_100m", "runtime_s", "cpu_s", "load_average", "pacing", "calibration",
)  # fmt: skip
#: The header of a table written before the calibration column (read with it empty).
_OLDER_COLUMNS = RUN_TABLE_COLUMNS[:-1]
_FLOATS = ("tracked_fraction", "correct_fraction", "ate_sim3_rmse", "scale_drift_pct_per_100m", "runtime_s", "cpu_s",
           "load_average")  # fmt: skip


@dataclass(frozen=True)
class RunRow:
    """One row of ``runs.csv``; None where the run reported no value."""

    arm: str
    system: str
    dataset: str
    repeat: int
    params: str
    status: str
    failure: str
    tracked_fraction: float | None
    correct_fraction: float | None
    ate_sim3_rmse: float | None
    scale_drift_pct_per_100m: float | None
    runtime_s: float | None
    cpu_s: float | None
    load_average: float | None
    pacing: str
    calibration: str = ""


def run_row(arm: str, system: str, dataset: str, repeat: int, params: dict[str, Any], status: str,
            metrics: dict[str, Any]) -> RunRow:  # fmt: skip
    """The row of one run from its plan entry and its ``metrics.json``."""
    pacing = metrics.get("pacing") or {}
    values = {k: _number(metrics.get(k)) for k in _FLOATS}
    return RunRow(arm=arm, system=system, dataset=dataset, repeat=repeat,
                  params=";".join(f"{k}={v}" for k, v in sorted(params.items())), status=status,
                  failure=str(metrics.get("failure") or ""), pacing=str(pacing.get("mode", "")),
                  calibration=str(metrics.get("calibration") or ""), **values)  # fmt: skip


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def write_run_table(path: Path, rows: Iterable[RunRow]) -> Path:
    """Write ``runs.csv`` (floats with 6 significant digits)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(RUN_TABLE_COLUMNS)
        for r in rows:
            cells = [getattr(r, c) for c in RUN_TABLE_COLUMNS]
            w.writerow(["" if v is None else f"{v:.6g}" if isinstance(v, float) else v for v in cells])
    return path


def read_run_table(path: Path) -> list[RunRow]:
    """Read ``runs.csv``; HarnessError naming the file and line on a wrong header or cell."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) not in (RUN_TABLE_COLUMNS, _OLDER_COLUMNS):
        raise HarnessError("not a run table: wrong header", file=path, expected=",".join(RUN_TABLE_COLUMNS))
    header = tuple(rows[0])
    out = []
    for lineno, row in enumerate(rows[1:], 2):
        if len(row) != len(header):
            raise HarnessError(f"line {lineno}: {len(row)} cells", file=path, expected=str(len(header)))
        cell = {"calibration": "", **dict(zip(header, row))}
        try:
            values: dict[str, Any] = {k: (float(cell[k]) if cell[k] else None) for k in _FLOATS}
            repeat = int(cell["repeat"])
        except ValueError:
            raise HarnessError(f"line {lineno}: a number column holds text", file=path) from None
        out.append(RunRow(arm=cell["arm"], system=cell["system"], dataset=cell["dataset"], repeat=repeat,
                          params=cell["params"], status=cell["status"], failure=cell["failure"],
                          pacing=cell["pacing"], calibration=cell["calibration"], **values))  # fmt: skip
    return out


def _ate(metres: float | None) -> str:
    if metres is None:
        return "-"
    return f"{metres * 1000:.3g} mm" if metres < 1.0 else f"{metres:.3g} m"


def _cell(r: RunRow) -> str:
    def frac(v: float | None) -> str:
        return "-" if v is None else f"{v:.3f}"

    fractions = f"tracked {frac(r.tracked_fraction)}, correct {frac(r.correct_fraction)}"
    guessed = " (placeholder calibration)" if r.calibration == "placeholder" else ""
    return f"{r.status}{guessed}, {fractions}, ATE {_ate(r.ate_sim3_rmse)}"


def run_table_markdown(rows: list[RunRow]) -> str:
    """A markdown table of runs by arm (system and varied parameters) and dataset: one cell per run with its status
    (marked when its calibration was a placeholder), tracked and correct fractions and ATE (repeats of one cell: one
    line each)."""
    arms = list(dict.fromkeys((r.system, r.params) for r in rows))
    datasets = list(dict.fromkeys(r.dataset for r in rows))
    lines = ["| system | " + " | ".join(f"`{d}`" for d in datasets) + " |", "|---" * (len(datasets) + 1) + "|"]
    for system, params in arms:
        label = f"{system} ({params.replace(';', ', ')})" if params else system
        cells = ["<br>".join(_cell(r) for r in rows if (r.system, r.params, r.dataset) == (system, params, d)) or "-"
                 for d in datasets]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
