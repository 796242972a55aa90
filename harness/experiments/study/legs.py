"""The return leg against the outbound one (Fig. 2b): each run's ``return_outbound_scale_ratio`` (the return
leg's scale over the outbound leg's, with its 95 % interval) read against the paper's words.

The paper describes the top-down tracks by eye (ORB-SLAM2's return route "appears shorter", DSO's "stacks frames
together"); the experiment states each system's words with the ratio below which they hold (``study.return_leg``):
a return leg that appears shorter in a top-down plot is at least 10 % below the outbound one's scale (ratio 0.9,
30 m of a 300 m leg); frames stacked together are placed at most half as far apart as on the outbound leg (0.5).
A run agrees when its whole interval lies below the threshold, differs when it lies above, cannot tell when it straddles
it; an arm's verdict is its runs' majority (:func:`harness.experiments.study.common.majority`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.paper_claims import LegClaim
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    NO_CLAIM,
    Verdict,
    dataset_name,
    fmt_ci,
    fmt_num,
    interval,
    majority,
    metric,
)
from harness.experiments.sweep.sweepdir import FinishedRun


@dataclass(frozen=True)
class LegRow:
    """One arm on one dataset: its runs' ratios and intervals, the median, and the verdict on the paper's words."""

    system: str
    arm_id: str
    dataset: str
    analogue: str | None
    ratios: list[float]
    intervals: list[tuple[float, float] | None]
    sources: list[str]
    median_ratio: float
    direction: str
    claim: str
    threshold: float
    verdict: str
    why: str


def run_leg_verdict(ratio: float, ci: tuple[float, float] | None, threshold: float) -> str:
    """One run: agrees when its 95 % interval lies below ``threshold``, differs when above, else cannot tell
    (also without an interval)."""
    if not math.isfinite(ratio) or ci is None:
        return CANNOT_TELL
    if ci[1] < threshold:
        return AGREES
    if ci[0] > threshold:
        return DIFFERS
    return CANNOT_TELL


def direction(intervals: Sequence[tuple[float, float] | None]) -> str:
    """How many runs' intervals put the return leg shorter (below 1), longer (above 1), or include 1."""
    shorter = sum(1 for c in intervals if c is not None and c[1] < 1)
    longer = sum(1 for c in intervals if c is not None and c[0] > 1)
    n = sum(1 for c in intervals if c is not None)
    return f"shorter in {shorter}, longer in {longer}, 1 inside the interval in {n - shorter - longer} of {n}"


def leg_claim(system: str, claims: Sequence[LegClaim]) -> LegClaim | None:
    """The claim of ``claims`` on ``system``'s return leg; None when the experiment states none."""
    return next((c for c in claims if c.system == system), None)


def leg_verdict(system: str, ratios: Sequence[float], intervals: Sequence[tuple[float, float] | None],
                claims: Sequence[LegClaim]) -> Verdict:
    """The arm's verdict on the paper's words for ``system`` (its claim in ``claims``); n/a for a system
    without."""
    claim = leg_claim(system, claims)
    if claim is None:
        return Verdict(NO_CLAIM, "no claim on this system's return leg stated in the experiment")
    threshold = claim.ratio_below
    runs = [run_leg_verdict(r, c, threshold) for r, c in zip(ratios, intervals) if math.isfinite(r)]
    v = majority(runs, "runs with a ratio")
    return Verdict(v.verdict, f"ratio below {threshold:g}? {v.why}")


def leg_rows(runs: Sequence[FinishedRun], study: StudyConfig) -> list[LegRow]:
    """Per arm and dataset with at least one run that reported a return/outbound ratio, in plan order."""
    groups: dict[tuple[str, str], list[FinishedRun]] = {}
    for r in runs:
        if math.isfinite(metric(r, "return_outbound_scale_ratio")):
            groups.setdefault((r.plan.arm_id, r.plan.dataset), []).append(r)
    out = []
    for (arm, dataset), group in groups.items():
        system = group[0].plan.system
        ratios = [metric(r, "return_outbound_scale_ratio") for r in group]
        cis = [interval(r.record.metrics.get("return_outbound_scale_ratio_ci95")) for r in group]
        v = leg_verdict(system, ratios, cis, study.return_leg)
        claim = leg_claim(system, study.return_leg)
        threshold, words = (claim.ratio_below, claim.quote) if claim is not None else (math.nan, "-")
        out.append(LegRow(system, arm, dataset_name(dataset), paper_analogue(dataset, study), ratios, cis,
                          [str(r.record.metrics.get("scale_drift_source") or "n/a") for r in group],
                          float(np.median(ratios)), direction(cis), words, threshold, v.verdict, v.why))
    return out


def leg_section(rows: list[LegRow], study: StudyConfig) -> Section:
    sec = Section("Study: the return leg against the outbound leg (Fig. 2b)")
    words = "; ".join(f"{c.system}: '{c.quote}' = ratio below {c.ratio_below:g} ({c.reading})"
                      for c in study.return_leg) or "none stated in the experiment"
    sec.para("return_outbound_scale_ratio per run with its 95 % interval (the return leg's scale over the outbound "
             f"leg's; 1 = the same). The paper's words in numbers: {words}. A run agrees when its "
             "interval lies below the threshold, differs when above it; the arm takes its runs' majority. The "
             "direction column says only whether the return is shorter at all.")
    if not rows:
        sec.para("No run reported a return/outbound ratio (no out-and-back reference, or nothing tracked on both "
                 "legs).")
        return sec
    header = ["arm", "dataset", "paper's dataset", "ratios (95 % intervals)", "source", "median", "direction",
              "paper", "verdict"]
    sec.add_table(header, [[
        r.arm_id.split("/", 1)[0] + " " + r.arm_id.split("/")[-1], r.dataset, r.analogue or "-",
        "; ".join(f"{fmt_num(x)} {fmt_ci(c)}" for x, c in zip(r.ratios, r.intervals)),
        ", ".join(sorted(set(r.sources))),
        fmt_num(r.median_ratio), r.direction, r.claim, f"{r.verdict}: {r.why}",
    ] for r in rows])  # fmt: skip
    return sec
