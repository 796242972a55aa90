"""The study's sections on the return leg (Fig. 2b) and on scale drift, from :mod:`harness.experiments.study.legs`:
the per-arm summary with the verdict on the paper's words, the ratio of every run against ground truth and GPS
beside the top-down figure of each out-and-back scene, and the drift per 100 m against both references, the
figure drawing exactly the values the table shows ("cannot tell" counted as such, never drawn as a value)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from harness.experiments.config import StudyConfig
from harness.experiments.document import Section, slug
from harness.experiments.study.common import CANNOT_TELL
from harness.experiments.study.legs import DriftEntry, LegEntry, LegStudy
from harness.numbers import interval, number_or_na
from harness.traj.api import MIN_DRIFT_DISTANCE_M
from harness.traj.return_leg import (
    DRIFT_TELL_PCT,
    GROUND_TRUTH,
    MAX_DRIFT_WIDTH_PCT,
    MEASURED,
    MIN_EXTENT_OVER_GPS_ERROR,
    MIN_LEG_COVER,
    MIN_LEG_POINTS,
)

#: The experiment that measures the return leg when a sweep has no out-and-back scene.
RETURN_EXPERIMENT = "experiments/paper_return.yaml"
REFERENCE_NAMES = {GROUND_TRUTH: "ground truth", "gps": "GPS"}
REF_COLOURS = {GROUND_TRUTH: "#0072B2", "gps": "#E69F00"}


def traj_figure_path(fig_dir: Path, scene_name: str) -> Path:
    """Where the study draws a scene's top-down legs figure (``study_traj_<scene>.png``)."""
    return fig_dir / f"study_traj_{slug(scene_name)}.png"


def _arm_label(arm_id: str) -> str:
    """"system params (family)" of an arm id system/family/params."""
    parts = arm_id.split("/")
    return f"{parts[0]} {parts[-1]}" + (f" ({'/'.join(parts[1:-1])})" if len(parts) > 2 else "")


def leg_section(legs: LegStudy, study: StudyConfig, figures: Sequence[Path], out_dir: Path, fig_dir: Path,
                drawn: list[Path]) -> Section:
    """The return-leg section: the rule, the summary, the ratio figure and table, and the top-down figures of the
    out-and-back scenes (``figures``: those the study drew; ``drawn`` gets the ratio figure)."""
    sec = Section("Study: the return leg against the outbound leg (Fig. 2b)")
    if not legs.out_and_back:
        sec.para(f"This experiment has no out-and-back scene: the return leg is measured by {RETURN_EXPERIMENT}.")
        return sec
    words = "; ".join(f"{c.system}: '{c.quote}' = ratio below {c.ratio_below:g} ({c.reading})"
                      for c in study.return_leg) or "none stated in the experiment"
    sec.para(
        "Per run, the return leg's length over the outbound leg's in the estimate, each relative to the reference "
        "(< 1: the return appears shorter), of the longest tracked segment: one Sim(3) with a scale per leg, the "
        "turn found in the ground truth; against the ground truth and against the GPS, each with the fit's 95 % "
        "interval (Huber sandwich inflated by the residuals' autocorrelation time). Cannot tell: the segment does "
        f"not span the turn or covers less than {100 * MIN_LEG_COVER:g} % of a leg, fewer than {MIN_LEG_POINTS} "
        f"reference points on a leg, or (GPS) a tracked outbound extent below {MIN_EXTENT_OVER_GPS_ERROR:g} times "
        f"the GPS error. The paper's words in numbers: {words}. Per arm and reference: agrees when every run's "
        "interval lies below the threshold, differs when every one lies above, else cannot tell; the ground truth "
        "decides.")
    header = ["arm", "against", "runs measured", "median ratio", "range", "below / above / straddle / cannot tell",
              "paper", "verdict"]
    sec.add_table(header, [[
        _arm_label(s.arm_id), REFERENCE_NAMES.get(s.reference, s.reference), f"{s.n_measured}/{s.n_runs}",
        number_or_na(s.median_ratio), interval(s.min_ratio, s.max_ratio),
        f"{s.n_below} / {s.n_above} / {s.n_straddle} / {s.n_cannot_tell}",
        f"{s.quote} (below {s.threshold:g})" if math.isfinite(s.threshold) else s.quote, f"{s.verdict}: {s.why}",
    ] for s in legs.summaries])  # fmt: skip
    path = fig_dir / "study_return_leg.png"
    thresholds = {c.system: c.ratio_below for c in study.return_leg}
    interval_figure(legs.ratios, [e.ratio for e in legs.ratios], thresholds, "return/outbound ratio", 1.0, path)
    drawn.append(path)
    sec.figure(path, "return/outbound ratio per run with its 95 % interval, against ground truth and GPS "
                     "(the paper's thresholds dashed; runs that cannot tell counted under each arm)", out_dir)
    sec.add_table(["arm", "scene", "repeat", "status", "against", "outbound / return tracked [m]", "ratio",
                   "95 % interval", "note"], [[
        _arm_label(e.arm_id), e.scene, str(e.repeat), e.run_status, REFERENCE_NAMES.get(e.reference, e.reference),
        f"{e.outbound_m:.0f} / {e.return_m:.0f}",
        number_or_na(e.ratio) if e.status == MEASURED else CANNOT_TELL, interval(e.ci_low, e.ci_high) if e.status ==
        MEASURED else "-", e.reason or "-",
    ] for e in legs.ratios])  # fmt: skip
    for dataset, scene in legs.out_and_back.items():
        fig = traj_figure_path(fig_dir, Path(dataset).name)
        if fig in figures:
            sec.figure(fig, f"{scene} ({Path(dataset).name}): outbound (blue) and return (orange) legs of every run "
                            "against ground truth and GPS, top-down", out_dir)
    return sec


def drift_section(drifts: Sequence[DriftEntry], out_dir: Path, fig_dir: Path, drawn: list[Path]) -> Section:
    """Scale drift per 100 m of every run against ground truth and GPS: one figure and one table of the same
    values; "cannot tell" where the interval says nothing."""
    sec = Section("Study: scale drift per 100 m against ground truth and GPS")
    sec.para(
        "Joint scale drift of each run's longest tracked segment (log-scale linear in the distance travelled, one "
        "Sim(3), every reference point at once), % per 100 m of the reference path, with its 95 % interval, against "
        "the ground truth and against the GPS on the same path. Cannot tell: the segment spans less than "
        f"{MIN_DRIFT_DISTANCE_M:g} m, or the interval is wider than {MAX_DRIFT_WIDTH_PCT:g} %/100 m or holds both 0 "
        f"and +-{DRIFT_TELL_PCT:g} %/100 m (no drift and a large one both fit). The figure draws the measured "
        "values of the table and counts the others as cannot tell.")
    if not drifts:
        sec.para("No run to measure (no reference, or no finished run).")
        return sec
    path = fig_dir / "study_scale_drift.png"
    interval_figure(drifts, [d.drift_pct_per_100m for d in drifts], {}, "scale drift [% per 100 m]", 0.0, path)
    drawn.append(path)
    sec.figure(path, "scale drift per run with its 95 % interval against ground truth and GPS (runs that cannot "
                     "tell counted under each arm)", out_dir)
    sec.add_table(["arm", "scene", "repeat", "status", "against", "path [m]", "drift [%/100 m]", "95 % interval",
                   "note"], [[
        _arm_label(d.arm_id), d.scene, str(d.repeat), d.run_status, REFERENCE_NAMES.get(d.reference, d.reference),
        f"{d.path_m:.0f}", number_or_na(d.drift_pct_per_100m) if d.status == MEASURED else CANNOT_TELL,
        interval(d.ci_low, d.ci_high) if d.status == MEASURED else "-", d.reason or "-",
    ] for d in drifts])  # fmt: skip
    return sec


def interval_figure(entries: Sequence[LegEntry | DriftEntry], values: Sequence[float],
                    thresholds: dict[str, float], label: str, line_at: float, path: Path) -> None:
    """Per arm, the measured ``values`` of ``entries`` (same order) with their 95 % intervals, ground truth and
    GPS side by side; under each arm and reference, how many runs cannot tell; ``thresholds`` per system dashed."""
    import matplotlib.pyplot as plt

    arms = list(dict.fromkeys(e.arm_id for e in entries))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(arms) + 3.0), 4.4), dpi=100)
    seen: dict[tuple[str, str], int] = {}
    unsure: dict[tuple[str, str], int] = {}
    labelled: set[str] = set()
    for e, v in zip(entries, values):
        key = (e.arm_id, e.reference)
        if e.status != MEASURED:
            unsure[key] = unsure.get(key, 0) + 1
            continue
        k = seen.get(key, 0)
        seen[key] = k + 1
        x = arms.index(e.arm_id) + (-0.18 if e.reference == GROUND_TRUTH else 0.18) + (k % 5 - 2) * 0.03
        err = [[max(0.0, v - e.ci_low)], [max(0.0, e.ci_high - v)]]
        name = REFERENCE_NAMES.get(e.reference) or e.reference
        ax.errorbar([x], [v], yerr=err, fmt="o", ms=4, capsize=3, color=REF_COLOURS.get(e.reference, "black"),
                    alpha=0.85, label=None if name in labelled else f"against {name}")
        labelled.add(name)
    _finish(ax, arms, entries, unsure, thresholds, line_at, label, not seen)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _finish(ax: Any, arms: list[str], entries: Sequence[LegEntry | DriftEntry],
            unsure: dict[tuple[str, str], int], thresholds: dict[str, float], line_at: float, label: str,
            empty: bool) -> None:
    """Reference line, thresholds, the cannot-tell counts under the arms, axes and legend of
    :func:`interval_figure`."""
    ax.axhline(line_at, color="black", lw=0.8)
    system = {e.arm_id: e.system for e in entries}
    for i, arm in enumerate(arms):
        if system[arm] in thresholds:
            ax.hlines(thresholds[system[arm]], i - 0.4, i + 0.4, colors="#D55E00", linestyles="--", lw=1.0)
        for ref, dx in ((GROUND_TRUTH, -0.18), ("gps", 0.18)):
            if unsure.get((arm, ref)):
                ax.text(i + dx, 0.02, f"cannot tell x{unsure[(arm, ref)]}", transform=ax.get_xaxis_transform(),
                        ha="center", va="bottom", fontsize=6, rotation=90, color=REF_COLOURS.get(ref, "black"))
    if empty:
        ax.text(0.5, 0.5, "cannot tell for every run (see the table)", transform=ax.transAxes, ha="center",
                va="center", color="#D55E00")
    ax.set_xticks(range(len(arms)), [_arm_label(a).replace(" ", "\n", 1) for a in arms], fontsize=7)
    ax.set_xlim(-0.6, max(len(arms) - 0.4, 0.6))
    ax.set_ylabel(label, fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    ax.tick_params(axis="y", labelsize=7)
    if not empty:
        ax.legend(fontsize=7, loc="best")
