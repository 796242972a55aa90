"""The return leg against the outbound leg (the paper's Fig. 2b), measured again from each run folder: the
return/outbound ratio and the scale drift per 100 m of the run's longest tracked segment against the scene's
ground truth and against its GPS (:func:`harness.traj.return_leg.score_return_leg`; the turn found in the ground
truth), so that stored runs need no rerun; then per arm and reference a summary over the scenes, and the paper's
words judged from it.

The paper describes the top-down tracks by eye (ORB-SLAM2's return route "appears shorter", DSO's "stacks frames
together"); the experiment states each system's words with the ratio below which they hold (``study.return_leg``):
a return leg that appears shorter in a top-down plot is at least 10 % shorter than the outbound one (ratio 0.9);
frames stacked together are placed at most half as far apart as on the outbound leg (0.5).

The rule, per arm and reference over its runs (one a scene, and a scene's repeats): **agrees** when every run's
95 % interval lies below the threshold; **differs** when every run's interval lies above it; **cannot tell** when an
interval straddles it, the runs fall on both sides, or a run could not tell (it did not track both legs, too few
reference points on a leg, GPS too poor for the leg's extent; the reason is given). The ground truth is the exact
reference and decides the verdict the study states first; the GPS rows say what canopy GPS alone could tell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.catalog.named import open_sequence
from harness.errors import HarnessError
from harness.experiments.config import StudyConfig, varied_label
from harness.experiments.paper_claims import LegClaim
from harness.experiments.runframes import dataset_source, runs_by_dataset
from harness.experiments.study.common import AGREES, CANNOT_TELL, DIFFERS, NO_CLAIM, ClaimVerdict, dataset_name, status
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.run.folder import RunFolder
from harness.traj.out_and_back import find_turn
from harness.traj.return_leg import GPS, GROUND_TRUTH, GT_TURN_SMOOTH_S, MEASURED, ReturnLegScores, score_return_leg
from harness.traj.tracking import split_segments
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class RunIdentity:
    """Which run an entry is about: system, arm, its varied parameters ("k=v,...", "" at defaults), the scene
    family and the scene's label in it, the repeat, and the run's status."""

    system: str
    arm_id: str
    params: str
    family: str
    scene: str
    repeat: int
    run_status: str


@dataclass(frozen=True)
class RunMeasure:
    """What one run was measured against (``ground_truth`` or ``gps``) and whether it could be: the fields every
    measurement of a run in this section starts with (flat in study.json)."""

    system: str
    arm_id: str
    params: str
    family: str
    scene: str
    repeat: int
    run_status: str
    reference: str
    status: str  # measured or cannot tell
    reason: str


@dataclass(frozen=True)
class LegEntry(RunMeasure):
    """One run's return/outbound ratio against one reference: < 1 the return leg appears shorter; 95 % interval;
    the reference's path (m) tracked on each leg, the reference points on them."""

    outbound_m: float
    return_m: float
    ratio: float
    ci_low: float
    ci_high: float
    n_outbound: int
    n_return: int
    turn_source: str | None


@dataclass(frozen=True)
class DriftEntry(RunMeasure):
    """One run's joint scale drift (% per 100 m) against one reference, its 95 % interval and the path (m) it
    spans."""

    drift_pct_per_100m: float
    ci_low: float
    ci_high: float
    path_m: float


@dataclass(frozen=True)
class LegSummary:
    """One arm against one reference over its runs: how many measured, median and range of the ratios, how many
    intervals lie below / above the paper's threshold or straddle it, and the verdict on the paper's words."""

    system: str
    arm_id: str
    params: str
    reference: str
    n_runs: int
    n_measured: int
    median_ratio: float
    min_ratio: float
    max_ratio: float
    threshold: float
    quote: str
    n_below: int
    n_above: int
    n_straddle: int
    n_cannot_tell: int
    verdict: str
    why: str


@dataclass
class LegStudy:
    """Everything :func:`measure_legs` found: the entries, the summaries, the out-and-back scenes (dataset path ->
    scene name, in plan order) and notes."""

    ratios: list[LegEntry]
    drifts: list[DriftEntry]
    summaries: list[LegSummary]
    out_and_back: dict[str, str]
    notes: list[str]


def _identity(run: FinishedRun) -> RunIdentity:
    p = run.plan
    return RunIdentity(p.system, p.arm_id, varied_label(p.params, p.varied), p.family or dataset_name(p.dataset),
                       p.scene or dataset_name(p.dataset), p.repeat, status(run))


def _longest_segment(run: FinishedRun) -> tuple[Trajectory | None, str]:
    """The run's longest tracked segment (world-from-camera, its own clock), or None and why."""
    try:
        frames = RunFolder(Path(run.record.run_dir)).frames()
    except HarnessError as exc:
        return None, f"no frames to read ({exc.message})"
    segs = [s for s in split_segments(frames.segment, frames.valid) if len(s) >= 2]
    if not segs:
        return None, "nothing tracked"
    main = max(segs, key=len)
    return Trajectory(frames.timestamps_s[main], frames.positions[main], frames.quat_xyzw[main]), ""


def _run_entries(run: FinishedRun, scores: ReturnLegScores | None, why: str, references: Sequence[str],
                 out_and_back: bool) -> tuple[list[LegEntry], list[DriftEntry]]:
    """The run's entries, one per reference; "cannot tell" with ``why`` when it has no scores."""
    who = _identity(run).__dict__
    nan = math.nan
    if scores is None:
        legs = [LegEntry(**who, reference=ref, status=CANNOT_TELL, reason=why, outbound_m=0.0, return_m=0.0,
                         ratio=nan, ci_low=nan, ci_high=nan, n_outbound=0, n_return=0, turn_source=None)
                for ref in references] if out_and_back else []
        drifts = [DriftEntry(**who, reference=ref, status=CANNOT_TELL, reason=why, drift_pct_per_100m=nan,
                             ci_low=nan, ci_high=nan, path_m=0.0) for ref in references]
        return legs, drifts
    legs = [LegEntry(**who, reference=r.reference, status=r.status, reason=r.reason, outbound_m=r.outbound_m,
                     return_m=r.return_m, ratio=r.ratio, ci_low=r.ci_low, ci_high=r.ci_high, n_outbound=r.n_outbound,
                     n_return=r.n_return, turn_source=scores.turn_source) for r in scores.ratios]
    drifts = [DriftEntry(**who, reference=d.reference, status=d.status, reason=d.reason,
                         drift_pct_per_100m=d.drift_pct_per_100m, ci_low=d.ci_low, ci_high=d.ci_high, path_m=d.path_m)
              for d in scores.drifts]
    return legs, drifts


def measure_legs(runs: Sequence[FinishedRun], study: StudyConfig) -> LegStudy:
    """Every finished run's ratio and drift against each reference its scene has, read from its folder and the
    scene's dataset; summaries per arm and reference judged against ``study.return_leg``."""
    out = LegStudy([], [], [], {}, [])
    for dataset, group in runs_by_dataset(runs).items():
        try:
            seq = open_sequence(dataset_source(dataset, group))
        except HarnessError as exc:
            out.notes.append(f"return leg: {dataset_name(dataset)} skipped: {exc.message}")
            continue
        gt, gps = seq.ground_truth, seq.gps
        gt = gt if gt is not None and len(gt) >= 2 else None
        references = ([GROUND_TRUTH] if gt is not None else []) + ([GPS] if gps is not None and len(gps) else [])
        track = (gt.timestamps_s, gt.positions) if gt is not None else None
        is_out_and_back = track is not None and find_turn(*track, smooth_s=GT_TURN_SMOOTH_S) is not None
        if is_out_and_back:
            out.out_and_back[dataset] = group[0].plan.scene or dataset_name(dataset)
        for run in group:
            est, why = _longest_segment(run)
            scores = score_return_leg(est, gt, gps) if est is not None else None
            legs, drifts = _run_entries(run, scores, why, references, is_out_and_back)
            out.ratios += legs
            out.drifts += drifts
    out.summaries = leg_summaries(out.ratios, study.return_leg)
    return out


def leg_claim(system: str, claims: Sequence[LegClaim]) -> LegClaim | None:
    """The claim of ``claims`` on ``system``'s return leg; None when the experiment states none."""
    return next((c for c in claims if c.system == system), None)


def legs_verdict(entries: Sequence[LegEntry], claim: LegClaim | None) -> ClaimVerdict:
    """The rule of the module docstring on one arm's entries against one reference."""
    if claim is None:
        return ClaimVerdict(NO_CLAIM, "no claim on this system's return leg stated in the experiment")
    if not entries:
        return ClaimVerdict(CANNOT_TELL, "no run")
    t = claim.ratio_below
    unsure = [e for e in entries if e.status != MEASURED]
    below = sum(1 for e in entries if e.status == MEASURED and e.ci_high < t)
    above = sum(1 for e in entries if e.status == MEASURED and e.ci_low > t)
    straddle = len(entries) - below - above - len(unsure)
    tally = (f"of {len(entries)} run(s) {below} below {t:g}, {above} above, {straddle} straddle it, "
             f"{len(unsure)} cannot tell")
    if unsure:
        return ClaimVerdict(CANNOT_TELL, f"{tally} (first: {unsure[0].scene}: {unsure[0].reason})")
    if below == len(entries):
        return ClaimVerdict(AGREES, tally)
    if above == len(entries):
        return ClaimVerdict(DIFFERS, tally)
    return ClaimVerdict(CANNOT_TELL, tally)


def leg_summaries(entries: Sequence[LegEntry], claims: Sequence[LegClaim]) -> list[LegSummary]:
    """Per arm and reference (plan order, ground truth first): :class:`LegSummary` of its entries."""
    groups: dict[tuple[str, str], list[LegEntry]] = {}
    for e in entries:
        groups.setdefault((e.arm_id, e.reference), []).append(e)
    arms = list(dict.fromkeys(e.arm_id for e in entries))
    out = []
    for (arm, reference), group in sorted(groups.items(), key=lambda kv: (arms.index(kv[0][0]),
                                                                          kv[0][1] != GROUND_TRUTH)):
        claim = leg_claim(group[0].system, claims)
        v = legs_verdict(group, claim)
        ratios = [e.ratio for e in group if e.status == MEASURED]
        t = claim.ratio_below if claim is not None else math.nan
        below = sum(1 for e in group if e.status == MEASURED and e.ci_high < t)
        above = sum(1 for e in group if e.status == MEASURED and e.ci_low > t)
        out.append(LegSummary(
            system=group[0].system, arm_id=arm, params=group[0].params, reference=reference, n_runs=len(group),
            n_measured=len(ratios), median_ratio=float(np.median(ratios)) if ratios else math.nan,
            min_ratio=min(ratios, default=math.nan), max_ratio=max(ratios, default=math.nan), threshold=t,
            quote=claim.quote if claim is not None else "-", n_below=below, n_above=above,
            n_straddle=len(ratios) - below - above if claim is not None else 0,
            n_cannot_tell=len(group) - len(ratios), verdict=v.verdict, why=v.why))
    return out
