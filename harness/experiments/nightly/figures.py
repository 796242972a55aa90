"""Figures of the nightly history: one metric of one arm over the nights (matplotlib, Agg backend; the caller
selects it before importing pyplot).

Colours are Okabe and Ito's colour-blind-safe palette, and every mark that carries a verdict also differs by shape,
so nothing is told by colour alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.experiments.nightly.history import History

#: Okabe-Ito colours: runs, band, regression, improvement, median line.
RUN_COLOUR = "#0072B2"
BAND_COLOUR = "#56B4E9"
REGRESSED_COLOUR = "#D55E00"
IMPROVED_COLOUR = "#009E73"
MEDIAN_COLOUR = "#000000"
#: Figure size in inches at :data:`DPI`: 560 x 320 px, shown at the width of a page's grid cell.
FIG_SIZE = (5.6, 3.2)
DPI = 100

CAPTION = (
    "Each small blue dot is one run (a repeat) of that night's suite; the black line joins the nights' medians "
    "(for success_rate: the fraction of runs with status ok), the value the nightly judges. The shaded band is the "
    "tolerance band of the baseline that night was compared with (baseline median ± k·σ, the dashed line its "
    "median). A vermillion ring marks a regression (the median outside the band on the bad side), a green "
    "triangle an improvement, a vermillion cross a metric the night did not measure; a dotted vertical line marks "
    "a night saved as the baseline. For an arm run on several scenes the dots are the runs of every scene, the "
    "line joins the medians over scenes of the scenes' values, the verdict marked is the one over scenes, and no "
    "band is drawn: each scene has its own, in the table of scenes below."
)


@dataclass
class MetricSeries:
    """One metric of one arm over the nights (index i = the i-th recorded night); NaN where a night has no value."""

    arm_id: str
    metric: str
    nights: list[str]
    runs: list[list[float]] = field(default_factory=list)  # each night's run values
    median: list[float] = field(default_factory=list)  # what the nightly judged (NaN: no check that night)
    low: list[float] = field(default_factory=list)
    high: list[float] = field(default_factory=list)
    centre: list[float] = field(default_factory=list)
    verdict: list[str] = field(default_factory=list)  # "" on a night without a check
    saved: list[bool] = field(default_factory=list)  # the night became the baseline
    direction: str = ""  # "higher" or "lower" is better (from the checks)

    def marked(self, verdict: str) -> list[str]:
        """The nights whose check of this metric had ``verdict``."""
        return [n for n, v in zip(self.nights, self.verdict) if v == verdict]


def _finite(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return math.nan
    return float(value)


def metric_series(history: History, arm_id: str, metric: str) -> MetricSeries:
    """The values of ``metric`` for ``arm_id`` on every night of ``history``, with that night's band and verdict."""
    series = MetricSeries(arm_id, metric, [n.name for n in history.nights])
    for night in history.nights:
        runs = [r for r in night.runs if r.arm_id == arm_id]
        if metric == "success_rate":
            values = [1.0 if r.status == "ok" else 0.0 for r in runs]
        else:
            values = [v for r in runs if math.isfinite(v := _finite(r.metrics.get(metric)))]
        checks = [c for c in night.checks if c.arm_id == arm_id and c.metric == metric]
        judged = next((v for v in night.arm_verdicts if v.arm_id == arm_id and v.metric == metric), None)
        series.runs.append(values)
        band = (math.nan, math.nan, math.nan)
        if not checks:  # a night without a baseline to compare with: its own median, no band
            median = float(np.mean(values) if metric == "success_rate" else np.median(values)) if values else math.nan
            verdict = ""
        elif len(checks) == 1:  # one scene: its band
            check = checks[0]
            median, band, verdict = check.current_median, (check.low, check.high, check.baseline_median), check.verdict
        else:  # several scenes, each with its own band: the median over scenes and the verdict over scenes
            medians = [c.current_median for c in checks if math.isfinite(c.current_median)]
            median = float(np.median(medians)) if medians else math.nan
            verdict = judged.verdict if judged is not None else ""
        if checks:
            series.direction = checks[0].direction
        series.median.append(median)
        series.low.append(band[0])
        series.high.append(band[1])
        series.centre.append(band[2])
        series.verdict.append(verdict)
        series.saved.append(night.saved_as is not None)
    return series


def _short(night: str) -> str:
    """``20261224T021700Z`` -> ``12-24 02:17`` (the name as it is when it has another form)."""
    if len(night) >= 14 and night[8] == "T" and night[:8].isdigit():
        return f"{night[4:6]}-{night[6:8]}\n{night[9:11]}:{night[11:13]}"
    return night


def plot_metric_history(series: MetricSeries, path: Path, unit: str = "") -> Path:
    """Write ``path`` (PNG): the runs' values as dots, the nights' medians as a line, the band as a shaded strip,
    the verdicts as marks (see :data:`CAPTION`)."""
    import matplotlib.pyplot as plt

    x = np.arange(len(series.nights), dtype=float)
    fig, ax = plt.subplots(figsize=FIG_SIZE, dpi=DPI)
    try:
        low, high, centre = (np.asarray(v, dtype=float) for v in (series.low, series.high, series.centre))
        ax.fill_between(x, low, high, step="mid", color=BAND_COLOUR, alpha=0.3, linewidth=0, label="band")
        ax.step(x, centre, where="mid", color=BAND_COLOUR, linestyle="--", linewidth=1)
        rng = np.random.default_rng(0)  # a fixed sideways jitter so that equal values stay apart
        for i, values in enumerate(series.runs):
            if values:
                jitter = rng.uniform(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
                ax.scatter(x[i] + jitter, values, s=14, color=RUN_COLOUR, alpha=0.7, linewidths=0, zorder=3)
        median = np.asarray(series.median, dtype=float)
        ax.plot(x, median, color=MEDIAN_COLOUR, marker="o", markersize=4, linewidth=1.2, zorder=4)
        _mark_verdicts(ax, x, series, median)
        for i, saved in enumerate(series.saved):
            if saved:
                ax.axvline(x[i], color="#666666", linestyle=":", linewidth=1, zorder=1)
        ax.set_xticks(x, [_short(n) for n in series.nights], fontsize=7)
        if len(x) > 12:  # at most about 12 labels; every night keeps its marks
            step = math.ceil(len(x) / 12)
            for i, label in enumerate(ax.get_xticklabels()):
                label.set_visible(i % step == 0 or i == len(x) - 1)
        ax.set_xlim(-0.5, len(x) - 0.5)
        ax.set_title(f"{series.metric}" + (f" ({unit})" if unit else ""), fontsize=10)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="y", color="#dddddd", linewidth=0.6)
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path


def _mark_verdicts(ax: Any, x: np.ndarray, series: MetricSeries, median: np.ndarray) -> None:
    """A ring on each regression, a triangle on each improvement, a cross at the band's bad edge when missing."""
    for i, verdict in enumerate(series.verdict):
        if verdict == "regressed":
            ax.scatter([x[i]], [median[i]], s=140, facecolors="none", edgecolors=REGRESSED_COLOUR,
                       linewidths=2, zorder=5)  # fmt: skip
        elif verdict == "improved":
            ax.scatter([x[i]], [median[i]], s=60, marker="^", color=IMPROVED_COLOUR, zorder=5)
        elif verdict == "missing":
            edge = series.high[i] if series.direction == "lower" else series.low[i]
            y = edge if math.isfinite(edge) else 0.0
            ax.scatter([x[i]], [y], s=80, marker="X", color=REGRESSED_COLOUR, zorder=5)
