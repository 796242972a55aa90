"""The paper-study section of ``harness report``: the sweep read as Garforth & Webb's study (ICRA 2019).

Written for a sweep whose experiment has a ``study:`` block (:class:`harness.experiments.config.StudyConfig`):

- **findings**: per system x dataset (arms pooled), how many repeats initialised (at least one tracked frame) and
  tracked (status ok), the status counts, the median tracked fraction and median Sim(3) ATE (m), beside the
  paper's claim for that system (only ORB-SLAM2 and DSO tracked the forest; LSD-SLAM and SVO failed to start)
  and whether the runs agree with it (judged on runs with a system outcome: ok, lost, not_initialised; runs that
  crashed, timed out, ran out of memory or wrote bad output say nothing about the system);
- **out/back trajectories** (the paper's Fig. 2b): per dataset one panel per system, ground truth and GPS with
  every run's tracked segments, each Sim(3)-aligned on its own onto the reference
  (:func:`harness.traj.tracking.segmented_ate`), coloured by leg: outbound before the reference's turning point
  (:func:`harness.traj.out_and_back.find_turn`), return after it, on the ground plane (x east, y north);
- **point clouds** (Fig. 2c): per dataset and system the ``points.ply`` of the run with most tracked frames, moved
  by the Sim(3) of the map segment the points belong to, top-down over the ground truth;
- **scale drift** per run with its 95 % interval (``scale_drift_pct_per_100m``, ``scale_drift_ci95_pct_per_100m``)
  and the return/outbound scale ratio; a metric the runs did not report is "n/a";
- **feature-count verdicts**: per system and dataset, the two values of ``study.compare`` (e.g. n_features 1000
  and 3000): Fisher's exact test on the ok counts, the exact Mann-Whitney test on tracked and correct fraction,
  effects with bootstrap intervals, Holm over the family (:mod:`harness.experiments.verdicts`);
- **appearance** (Fig. 3 and 4): ``harness appearance compare`` (:func:`harness.appearance.compare.compare_datasets`)
  over ``study.appearance_datasets``, each computed once with the paper's conventions (skip 30, 10 fps) through
  the appearance cache; a dataset path that does not exist is skipped with a note;
- **the paper's remaining findings** (:mod:`harness.experiments.study_findings`): the appearance orderings, cloud
  density and the ground, the return leg, loop closure, feature-based against direct, each with a verdict.

Figures go to ``OUT/figures/study_*.png`` and ``OUT/figures/appearance/``; the numbers to ``OUT/study.json``.
"""

from __future__ import annotations

import json
import logging
import math
import shutil
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.appearance.cache import cache_dir, cached_statistics
from harness.appearance.compare import compare_datasets
from harness.appearance.settings import AppearanceSettings
from harness.datasets.catalog import open_sequence
from harness.errors import HarnessError
from harness.experiments import plots
from harness.experiments.config import Experiment, StudyConfig, varied_label
from harness.experiments.document import Section, fmt, json_safe, markdown_page, slug
from harness.experiments.failure_grid import CellComparison
from harness.experiments.failure_map import FoundPreset, default_out_dir, read_failure_map
from harness.experiments.runframes import (
    align_segments,
    dataset_source,
    load_reference,
    runs_by_dataset,
)
from harness.experiments.stats import FeatureVerdict
from harness.experiments.study_cost import cost_section, repeatability, study_cost
from harness.experiments.sweepdir import FinishedRun, SweepRun, SweepSession, finished_runs
from harness.experiments.verdicts import study_verdicts, verdict_section
from harness.formats.run_frames import read_run_frames
from harness.run.contract import SYSTEM_OUTCOMES
from harness.settings import names_a_path
from harness.synth.catalog import catalog_preset
from harness.traj.align import Sim3
from harness.traj.gps import to_enu
from harness.traj.out_and_back import MIN_LEG_FRACTION, find_turn
from harness.traj.scale_drift import path_distance
from harness.traj.tracking import MIN_SEGMENT_POSES, split_segments
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

#: Statuses that are outcomes of the system (the others are infrastructure failures).
OUTCOMES = SYSTEM_OUTCOMES
#: The paper's dataset each synthetic preset stands for: the SFU Forest ground robot on a dirt path (the trails),
#: the Hillwood UAV flights (the forest), the Unreal game-engine forest (the calm forest).
PAPER_ANALOGUES: dict[str, str] = {
    "trail": "SFU Forest", "trail_long": "SFU Forest", "forest": "Hillwood UAV", "forest_calm": "Unreal",
}
#: Below this many ORB features ORB-SLAM2 did not keep tracking in the paper (it used 3000, not the default 1000).
PAPER_ORB_FEATURES = 3000
MAX_CLOUD_POINTS = 20000
#: The study's sections on their own, beside the report.
FINDINGS_FILE = "findings.md"
#: A drift rate per 100 m is plotted only for runs that tracked at least this far (m); below, it is an extrapolation.
MIN_DRIFT_PATH_M = 100.0


@dataclass(frozen=True)
class Finding:
    """One arm (a system with its varied parameters) on one dataset: counts over the finished repeats, medians
    over those that reported the metric (tracked fraction 0..1, ATE in metres), and what the paper saw on the
    dataset it stands for."""

    system: str
    dataset: str
    params: str  # the arm's varied parameters, "k=v,..." ("" for a system at its defaults)
    n_runs: int
    n_initialised: int
    n_ok: int
    status_counts: dict[str, int]
    median_tracked_fraction: float
    median_ate_sim3_rmse: float
    n_ate: int
    median_ate_per_length: float  # median over runs of ATE / aligned length (see aligned_length_m); NaN if none
    analogue: str | None  # the paper's dataset this one stands for
    claim: str
    agreement: str


@dataclass(frozen=True)
class DriftRow:
    """Scale drift of one run (% per 100 m, with its 95 % interval) and its return/outbound scale ratio."""

    arm_id: str
    repeat: int
    status: str
    drift_pct_per_100m: float
    drift_ci95: tuple[float, float] | None
    method: str | None
    return_outbound_ratio: float
    ratio_ci95: tuple[float, float] | None
    tracked_path_m: float  # the reference's path between the first and last tracked frame; NaN without one
    source: str | None = None  # what the headline drift was measured against: gps or ground_truth
    drift_gt_pct_per_100m: float = math.nan  # the joint drift against ground truth where the run has both
    drift_gt_ci95: tuple[float, float] | None = None


@dataclass(frozen=True)
class MapSearch:
    """One system of one failure map: how many lighting x wind cells show B beating A on both tests, the cell
    closest to it (smallest larger-of-the-two p), and the preset the map saved from this system's cells."""

    map: str
    out_dir: Path
    preset: str
    lighting: list[float]
    wind: list[float]
    repeats: int
    n_finished: int
    n_planned: int
    system: str
    param: str
    value_a: Any
    value_b: Any
    n_cells: int
    n_shown: int
    closest: CellComparison | None
    found: FoundPreset | None
    compare_figure: Path | None  # the copy under the report's figures


@dataclass
class StudyResult:
    """Everything the study section computed (also written to ``study.json``)."""

    findings: list[Finding] = field(default_factory=list)
    verdicts: list[FeatureVerdict] = field(default_factory=list)
    drift: list[DriftRow] = field(default_factory=list)
    appearance_datasets: list[str] = field(default_factory=list)
    map_searches: list[MapSearch] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    json_path: Path | None = None
    paper: Any = None  # the paper's remaining findings (harness.experiments.study_findings.PaperFindings)


# -- numbers -------------------------------------------------------------------------------------------------


def _status(run: FinishedRun) -> str:
    return str(getattr(run.record.status, "value", run.record.status))


def _metric(run: FinishedRun, name: str) -> float:
    value = run.record.metrics.get(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan
    return float(value)


def _interval(value: object) -> tuple[float, float] | None:
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value):
        return float(value[0]), float(value[1])
    return None


def _median(values: Sequence[float]) -> tuple[float, int]:
    finite = [v for v in values if math.isfinite(v)]
    return (float(np.median(finite)) if finite else math.nan), len(finite)


def dataset_name(dataset: str) -> str:
    return Path(dataset).name


def initialised(run: FinishedRun) -> bool:
    """The system produced at least one tracked pose."""
    n = _metric(run, "n_tracked")
    return math.isfinite(n) and n > 0


def paper_analogue(dataset: str) -> str | None:
    """The paper's dataset that ``dataset`` (a synthetic catalog entry) stands for; None for any other."""
    preset = catalog_preset(dataset_name(dataset))
    return PAPER_ANALOGUES.get(preset) if preset else None


def paper_claim(system: str, analogue: str | None, params: dict[str, Any]) -> tuple[str | None, str]:
    """What the paper saw of ``system`` with ``params`` on ``analogue``: (outcome, the paper's words); outcome
    "tracks", "partial" (tracked a small part, then lost), "fails" or None where the paper says nothing."""
    if analogue is None:
        return None, "no counterpart in the paper"
    if system == "orbslam3":
        return None, "not in the paper (2019)"
    if system in ("lsd_slam", "svo"):
        if analogue == "Unreal":
            return None, "not reported on Unreal"
        return "fails", f"failed to start tracking on {analogue} (every forest video)"
    if system not in ("orbslam2", "dso"):
        return None, "not in the paper"
    if analogue == "Unreal":
        return "tracks", "did not find tracking difficult on Unreal"
    if system == "orbslam2" and int(params.get("n_features", 1000)) < PAPER_ORB_FEATURES:
        return "fails", f"kept tracking only with {PAPER_ORB_FEATURES} features, not the default 1000"
    if analogue == "SFU Forest":
        features = f" with {PAPER_ORB_FEATURES} features" if system == "orbslam2" else ""
        return "tracks", f"tracked SFU Forest fully{features}"
    return "partial", f"tracked under a minute of the {analogue} videos"


def agreement(claim: str | None, statuses: Sequence[str], n_initialised: int = 0) -> str:
    """Whether the runs' outcomes agree with the paper's claim, judged on the runs with a system outcome:
    "tracks" agrees when at least half are ok, "fails" when none is, "partial" when none is but one initialised
    (``n_initialised`` runs tracked a frame); "n/a" without a claim or without a system outcome."""
    outcomes = [s for s in statuses if s in OUTCOMES]
    if claim is None:
        return "n/a (no claim)"
    if not outcomes:
        return "n/a (no run with a system outcome)"
    n_ok = sum(1 for s in outcomes if s == "ok")
    if claim == "tracks":
        return "agrees" if 2 * n_ok >= len(outcomes) else "differs"
    if claim == "partial":
        return "agrees" if n_ok == 0 and n_initialised > 0 else "differs"
    return "agrees" if n_ok == 0 else "differs"


def findings(runs: Sequence[SweepRun], refs: dict[str, DatasetReference]) -> list[Finding]:
    """One :class:`Finding` per arm x dataset of the finished runs, in plan order; path lengths from ``refs``."""
    groups: dict[tuple[str, str], list[FinishedRun]] = {}
    for r in finished_runs(runs):
        groups.setdefault((r.plan.arm_id, r.plan.dataset), []).append(r)
    out = []
    for (_, dataset), group in groups.items():
        plan = group[0].plan
        statuses = [_status(r) for r in group]
        counts: dict[str, int] = {}
        for s in statuses:
            counts[s] = counts.get(s, 0) + 1
        tracked, _ = _median([_metric(r, "tracked_fraction") for r in group])
        ate, n_ate = _median([_metric(r, "ate_sim3_rmse") for r in group])
        analogue = paper_analogue(dataset)
        kind, words = paper_claim(plan.system, analogue, plan.params)
        n_init = sum(1 for r in group if initialised(r))
        ref = refs[dataset].reference if dataset in refs else None
        per_length, _ = _median([ate_per_length(r, ref) for r in group])
        out.append(Finding(
            system=plan.system, dataset=dataset_name(dataset), params=varied_label(plan.params, plan.varied),
            n_runs=len(group), n_initialised=n_init, n_ok=counts.get("ok", 0),
            status_counts=dict(sorted(counts.items())), median_tracked_fraction=tracked,
            median_ate_sim3_rmse=ate, n_ate=n_ate, median_ate_per_length=per_length, analogue=analogue, claim=words,
            agreement=agreement(kind, statuses, n_init),
        ))
    return out


def drift_rows(runs: Sequence[SweepRun], refs: dict[str, DatasetReference]) -> list[DriftRow]:
    """Every finished run's scale drift and return/outbound ratio (NaN where not reported), with the path it
    tracked along its dataset's reference in ``refs``."""
    return [
        DriftRow(
            arm_id=r.plan.arm_id, repeat=r.plan.repeat, status=_status(r),
            drift_pct_per_100m=_metric(r, "scale_drift_pct_per_100m"),
            drift_ci95=_interval(r.record.metrics.get("scale_drift_ci95_pct_per_100m")),
            method=r.record.metrics.get("scale_drift_method"),
            return_outbound_ratio=_metric(r, "return_outbound_scale_ratio"),
            ratio_ci95=_interval(r.record.metrics.get("return_outbound_scale_ratio_ci95")),
            tracked_path_m=tracked_path_m(r, refs[r.plan.dataset].reference if r.plan.dataset in refs else None),
            source=r.record.metrics.get("scale_drift_source"),
            drift_gt_pct_per_100m=_metric(r, "scale_drift_gt_pct_per_100m"),
            drift_gt_ci95=_interval(r.record.metrics.get("scale_drift_gt_ci95_pct_per_100m")),
        )
        for r in finished_runs(runs)
    ]


def tracked_path_m(run: FinishedRun, reference: Trajectory | None) -> float:
    """Distance (m) along ``reference`` between the run's first and last tracked frame; NaN without a reference
    or readable frames."""
    if reference is None or len(reference) < 2:
        return math.nan
    try:
        frames = read_run_frames(Path(run.record.run_dir))
    except HarnessError:
        return math.nan
    t = frames.timestamps_s[frames.valid]
    if len(t) < 2:
        return 0.0
    dist = path_distance(reference.positions)
    return float(np.interp(t[-1], reference.timestamps_s, dist) - np.interp(t[0], reference.timestamps_s, dist))


def ate_per_length(run: FinishedRun, reference: Trajectory | None) -> float:
    """The run's Sim(3) ATE over its :func:`aligned_length_m` (a fraction); NaN without either."""
    ate = _metric(run, "ate_sim3_rmse")
    if not math.isfinite(ate) or reference is None or len(reference) < 2:
        return math.nan
    try:
        frames = read_run_frames(Path(run.record.run_dir))
    except HarnessError:
        return math.nan
    return ate / aligned_length_m(frames, reference)


def aligned_length_m(frames: FrameTable, reference: Trajectory) -> float:
    """Frame-weighted mean distance (m) along ``reference`` spanned by each of the run's segments that takes part
    in the ATE (at least ``MIN_SEGMENT_POSES`` valid frames). Every segment is Sim(3)-aligned on its own, so its
    error is to be read against the path it spans: a run that starts a new map every few frames aligns short
    pieces and cannot look accurate by dividing by the whole trail. NaN when the segments span no distance."""
    dist = path_distance(reference.positions)
    n_frames, weighted = 0, 0.0
    for idx in split_segments(frames.segment, frames.valid):
        if len(idx) < MIN_SEGMENT_POSES:
            continue
        t = frames.timestamps_s[idx]
        span = float(np.interp(t[-1], reference.timestamps_s, dist) - np.interp(t[0], reference.timestamps_s, dist))
        n_frames += len(idx)
        weighted += len(idx) * span
    return weighted / n_frames if n_frames and weighted > 0 else math.nan


# -- geometry ------------------------------------------------------------------------------------------------


@dataclass
class RunGeometry:
    """One run in the reference frame: aligned tracked segments (timestamps s, positions (M,3) m) and the Sim(3)
    of every aligned segment id."""

    run: FinishedRun
    segments: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    alignments: dict[int, Sim3] = field(default_factory=dict)
    segment_sizes: dict[int, int] = field(default_factory=dict)
    n_tracked: int = 0
    note: str = ""


@dataclass
class DatasetReference:
    """Ground truth (or GPS when there is none) of a dataset, the GPS track in its frame, and the turn time."""

    reference: Trajectory | None
    kind: str
    gps_xyz: np.ndarray | None
    turn_s: float | None
    turn_note: str


def references(runs: Sequence[SweepRun], notes: list[str]) -> dict[str, DatasetReference]:
    """:func:`dataset_reference` of every dataset with finished runs; one that has none is a note."""
    out = {}
    for dataset, group in runs_by_dataset(finished_runs(runs)).items():
        try:
            out[dataset] = dataset_reference(dataset_source(dataset, group))
        except HarnessError as exc:
            notes.append(f"{dataset_name(dataset)}: no reference ({exc.message})")
            out[dataset] = DatasetReference(None, "none", None, None, notes[-1])
    return out


def dataset_reference(dataset: str) -> DatasetReference:
    """The run code's reference of ``dataset`` (:func:`harness.experiments.runframes.load_reference`), its GPS
    fixes in the reference frame (both east-north-up: shifted by their median offset to the ground truth) and the
    turning point of an out-and-back reference."""
    reference, kind = load_reference(dataset)
    gps_xyz = None
    seq = open_sequence(dataset)
    if seq.gps is not None and len(seq.gps):
        enu, _ = to_enu(seq.gps)
        if reference is not None and kind == "ground truth":
            t = seq.gps.timestamps_s
            inside = (t >= reference.timestamps_s[0]) & (t <= reference.timestamps_s[-1])
            if inside.sum() >= 1:
                truth = np.column_stack([np.interp(t[inside], reference.timestamps_s, reference.positions[:, k])
                                         for k in range(3)])
                enu = enu + np.median(truth - enu[inside], axis=0)
        gps_xyz = enu
    turn_s, note = None, "not out-and-back (no turning point found)"
    if reference is not None and len(reference) >= 2:
        turn = find_turn(reference.timestamps_s, reference.positions)
        if turn is not None:
            turn_s, note = turn.time_s, f"turn at {turn.time_s:.1f} s, {turn.radius_m:.0f} m from the start"
        elif (short := farthest_interior_point(reference.timestamps_s, reference.positions)) is not None:
            turn_s, note = short, f"turn at {short:.1f} s (farthest point from the start)"
    return DatasetReference(reference, kind, gps_xyz, turn_s, note)


def farthest_interior_point(timestamps_s: np.ndarray, positions: np.ndarray) -> float | None:
    """Time (s) of the point farthest (horizontally) from the start when it lies inside the path, each side
    holding at least ``MIN_LEG_FRACTION`` of the path length: the turn of an out-and-back track too short for
    :func:`harness.traj.out_and_back.find_turn` (which wants 10 m); None for a one-way track."""
    xy = np.asarray(positions, dtype=np.float64)[:, :2]
    if len(xy) < 3:
        return None
    dist = path_distance(xy)
    k = int(np.argmax(np.linalg.norm(xy - xy[0], axis=1)))
    if dist[-1] <= 0 or not (MIN_LEG_FRACTION <= dist[k] / dist[-1] <= 1.0 - MIN_LEG_FRACTION):
        return None
    return float(np.asarray(timestamps_s, dtype=np.float64)[k])


def run_geometry(run: FinishedRun, reference: Trajectory | None) -> RunGeometry:
    """The run's frames.csv + trajectory.tum, each tracked segment Sim(3)-aligned on its own onto ``reference``."""
    geo = RunGeometry(run)
    try:
        frames = read_run_frames(Path(run.record.run_dir))
        geo.n_tracked = int(frames.valid.sum())
        aligned = align_segments(frames, reference) if reference is not None else []
    except HarnessError as exc:
        geo.note = f"{run.plan.arm_id} #{run.plan.repeat}: {exc.message}"
        return geo
    for seg in aligned:
        geo.alignments[seg.segment] = seg.alignment
        geo.segment_sizes[seg.segment] = int(seg.mask.sum())
        geo.segments.append((frames.timestamps_s[seg.mask], seg.positions))
    return geo


def aligned_points(geo: RunGeometry) -> np.ndarray | None:
    """The run's points.ply in the reference frame: moved by the Sim(3) of the map segment the points belong to
    (``points_segment`` reported by the driver, else the largest aligned segment); None without points or
    alignment."""
    from harness.formats.ply import read_ply

    path = Path(geo.run.record.run_dir) / "points.ply"
    if not path.is_file() or not geo.alignments:
        return None
    timing = (geo.run.record.metrics.get("system") or {}).get("driver_timing") or {}
    seg = timing.get("points_segment")
    if not isinstance(seg, int) or seg not in geo.alignments:
        seg = max(geo.segment_sizes, key=lambda k: geo.segment_sizes[k])
    try:
        points, _ = read_ply(path)
    except HarnessError as exc:
        log.info("unreadable points of %s: %s", path, exc)
        return None
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return None
    if len(points) > MAX_CLOUD_POINTS:
        points = points[np.random.default_rng(0).choice(len(points), MAX_CLOUD_POINTS, replace=False)]
    return geo.alignments[seg].apply_points(points)


# -- sections ------------------------------------------------------------------------------------------------


def _p(p: float) -> str:
    return "n/a" if not math.isfinite(p) else f"{p:.4f}"


def _na(v: float, digits: int = 4) -> str:
    return "n/a" if v is None or not math.isfinite(v) else fmt(v, digits)


def _percent(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{100 * v:.2g} %"


def _ci(ci: tuple[float, float] | None) -> str:
    return "n/a" if ci is None else f"[{fmt(ci[0])}, {fmt(ci[1])}]"


def findings_section(rows: list[Finding]) -> Section:
    sec = Section("Study: findings against the paper")
    sec.para("Per system, parameters and dataset. Initialised: at least one tracked frame; tracked: status ok. "
          "Medians over the repeats that reported the metric (n). ATE / length: per run, the ATE over the "
          "distance of the reference each aligned segment spans (frame-weighted mean over segments: each is "
          "aligned on its own, so a run that starts a new map every few frames is judged on those short pieces), "
          "median over the runs; a map that tracks but has no recognisable structure shows here. Each synthetic preset "
          "stands for one of the paper's datasets (the trails for SFU Forest, the forest for the Hillwood UAV "
          "flights, the calm forest for Unreal). The agreement is judged on runs with a system outcome (ok, lost, "
          "not_initialised): a claim that the system tracks agrees when at least half are ok, that it fails when "
          "none is, that it tracked a small part when none is ok but one initialised.")
    header = ["system", "parameters", "dataset", "paper's dataset", "runs", "initialised", "tracked (ok)",
              "statuses", "median tracked fraction", "median ATE Sim(3) [m] (n)", "ATE / length", "paper", "agreement"]
    body = [
        [f.system, f.params or "defaults", f.dataset, f.analogue or "-", str(f.n_runs),
         f"{f.n_initialised}/{f.n_runs}", f"{f.n_ok}/{f.n_runs}",
         ", ".join(f"{k} {v}" for k, v in f.status_counts.items()), _na(f.median_tracked_fraction, 3),
         f"{_na(f.median_ate_sim3_rmse)} ({f.n_ate})", _percent(f.median_ate_per_length),
         f.claim, f.agreement]
        for f in rows
    ]
    sec.add_table(header, body)
    return sec


def drift_section(rows: list[DriftRow], out_dir: Path, fig_dir: Path, figures: list[Path]) -> Section:
    sec = Section("Study: scale drift and the return/outbound scale ratio")
    sec.para("scale_drift_pct_per_100m with its 95 % interval (error bars) per run and what it was measured against "
          "(the GPS where the dataset has it), the joint drift against the exact ground truth beside it, and the "
          "ratio of the return "
          "leg's scale to the outbound leg's (1 = no drift between the legs); n/a where a run did not report it "
          "(nothing tracked, too short, no out-and-back reference, or an estimator that is not there). Tracked "
          "path: the reference's distance between the run's first and last tracked frame; a rate per 100 m from "
          f"less than {MIN_DRIFT_PATH_M:g} m is an extrapolation, marked in the table and left out of the figure.")
    path = fig_dir / "study_scale_drift.png"
    plots.scale_drift_figure(
        [(r.arm_id, r.drift_pct_per_100m if _measured(r) else math.nan, r.drift_ci95, r.return_outbound_ratio,
          r.ratio_ci95) for r in rows], path)  # fmt: skip
    figures.append(path)
    short = sum(1 for r in rows if math.isfinite(r.drift_pct_per_100m) and not _measured(r))
    sec.figure(path, f"scale drift per run (95 % intervals; {short} run(s) tracked less than {MIN_DRIFT_PATH_M:g} m "
                     "are left out) and return/outbound scale ratio", out_dir)  # fmt: skip
    listed = [r for r in rows if math.isfinite(r.drift_pct_per_100m) or math.isfinite(r.return_outbound_ratio)]
    if len(listed) < len(rows):
        sec.para(f"{len(rows) - len(listed)} run(s) reported neither value and are not listed. A rate from less than "
                 f"{MIN_DRIFT_PATH_M:g} m of path is shown as an extrapolation without its interval (both are in "
                 "study.json).")
    header = ["arm", "repeat", "status", "tracked path [m]", "scale drift [%/100 m]", "95 % interval", "against",
              "vs ground truth [%/100 m]", "95 % interval", "return/outbound", "95 % interval"]
    body = [[r.arm_id, str(r.repeat), r.status, _na(r.tracked_path_m, 3),
             _na(r.drift_pct_per_100m) if _measured(r) else f"{_na(r.drift_pct_per_100m)} (extrapolated)",
             _ci(r.drift_ci95) if _measured(r) else "-", r.source or "n/a", _na(r.drift_gt_pct_per_100m),
             _ci(r.drift_gt_ci95), _na(r.return_outbound_ratio), _ci(r.ratio_ci95)]
            for r in listed]  # fmt: skip
    sec.add_table(header, body)
    return sec


def _measured(row: DriftRow) -> bool:
    """The drift rate was measured over at least MIN_DRIFT_PATH_M (or the path is unknown)."""
    return not row.tracked_path_m < MIN_DRIFT_PATH_M


def _system_panels(
    group: list[FinishedRun], systems: Sequence[str], ref: DatasetReference, notes: list[str]
) -> tuple[list[plots.LegPanel], list[plots.CloudPanel]]:
    """Per system with runs in ``group``: its legs panel (segments split at the turn) and its cloud panel (the
    run with the most tracked frames)."""
    panels, clouds = [], []
    for system in systems:
        geos = [run_geometry(r, ref.reference) for r in group if r.plan.system == system]
        if not geos:
            continue
        legs = []
        for g in geos:
            if g.note:
                notes.append(g.note)
            for t, xyz in g.segments:
                out = t <= ref.turn_s if ref.turn_s is not None else np.ones(len(t), bool)
                legs.append((xyz[out], xyz[~out]))
        n_ok = sum(1 for g in geos if _status(g.run) == "ok")
        panels.append(plots.LegPanel(f"{system} ({n_ok}/{len(geos)} ok)", legs))
        best = max(geos, key=lambda g: g.n_tracked)
        pts = aligned_points(best) if best.n_tracked else None
        label = f"{system}: {best.run.plan.arm_id.split('/')[-1]} #{best.run.plan.repeat}"
        clouds.append(plots.CloudPanel(label if pts is not None else f"{system}: no map", pts))
    return panels, clouds


def geometry_sections(
    runs: Sequence[SweepRun], systems: Sequence[str], refs: dict[str, DatasetReference], out_dir: Path,
    fig_dir: Path, figures: list[Path], notes: list[str],
) -> tuple[Section, Section]:
    traj = Section("Study: outbound and return legs, top-down (Fig. 2b)")
    cloud = Section("Study: point clouds, top-down (Fig. 2c)")
    traj.para("Each run's tracked segments Sim(3)-aligned on their own onto the ground truth, coloured by leg "
              "(outbound before the reference's turning point, return after it); GPS fixes shifted onto the ground "
              "truth by their median offset (both east-north-up).")
    cloud.para("points.ply of the run with the most tracked frames per system, moved by the Sim(3) alignment of "
               "its map segment; ground truth for scale.")
    for dataset, group in runs_by_dataset(finished_runs(runs)).items():
        name = dataset_name(dataset)
        ref = refs[dataset]
        if ref.reference is None:
            traj.para(ref.turn_note)
        panels, clouds = _system_panels(group, systems, ref, notes)
        if not panels:
            continue
        path = fig_dir / f"study_traj_{slug(name)}.png"
        plots.legs_top_down(ref.reference, ref.kind, ref.gps_xyz, panels, f"{name} ({ref.turn_note})", path)
        figures.append(path)
        traj.figure(path, f"{name}: outbound and return legs per system against {ref.kind} and GPS", out_dir)
        path = fig_dir / f"study_points_{slug(name)}.png"
        plots.clouds_top_down(ref.reference, clouds, name, path)
        figures.append(path)
        cloud.figure(path, f"{name}: map points per system, top-down, aligned", out_dir)
    return traj, cloud


def appearance_section(
    study: StudyConfig, out_dir: Path, fig_dir: Path, figures: list[Path], notes: list[str], used: list[str],
) -> Section:
    sec = Section("Study: appearance statistics across datasets (Fig. 3 and 4)")
    if not study.appearance_datasets:
        sec.para("No dataset listed in study.appearance_datasets.")
        return sec
    settings = AppearanceSettings()  # the paper's conventions: skip 30 frames, 10 fps
    dirs: list[Path] = []
    for dataset in study.appearance_datasets:
        if names_a_path(dataset) and not Path(dataset).expanduser().exists():
            notes.append(f"appearance: {dataset_name(dataset)} skipped: {dataset} is not there")
            sec.para(notes[-1])
            continue
        try:
            seq = open_sequence(dataset)
            cached_statistics(seq, settings)
        except HarnessError as exc:
            notes.append(f"appearance: {dataset_name(dataset)} skipped: {exc.message}")
            sec.para(notes[-1])
            continue
        dirs.append(cache_dir(seq, settings))
        used.append(dataset_name(dataset))
    if not dirs:
        sec.para("No appearance table could be computed.")
        return sec
    compared = compare_datasets(dirs, fig_dir / "appearance")
    sec.para("harness appearance compare over the datasets above (paper conventions: skip the first 30 frames, "
          "10 fps); medians, quartiles and KS / Wasserstein distances in "
          f"{compared.markdown.relative_to(out_dir).as_posix()}.")
    for path in compared.figures:
        figures.append(path)
        sec.figure(path, f"{path.stem.replace('_', ' ')}: {', '.join(compared.datasets)}", out_dir)
    return sec


def failure_map_dir(entry: str) -> Path:
    """Where a ``study.failure_maps`` entry lives: a path as given, a name where ``harness failure-map`` keeps it."""
    return Path(entry).expanduser() if names_a_path(entry) else default_out_dir(entry)


def map_searches(study: StudyConfig, fig_dir: Path, figures: list[Path], notes: list[str]) -> list[MapSearch]:
    """Per failure map of ``study.failure_maps`` and system, its search over lighting and wind; each map's
    comparison figure copied under ``fig_dir/failure_maps``. A map that is not there or compares nothing is a note."""
    rows = []
    for entry in study.failure_maps:
        where = failure_map_dir(entry)
        try:
            fm = read_failure_map(where)
        except HarnessError as exc:
            notes.append(f"failure map {where.name} skipped: {exc.message} ({where})")
            continue
        cfg = fm.config
        if cfg.compare_param is None:
            notes.append(f"failure map {where.name} skipped: it compares no parameter (made without --compare)")
            continue
        copied = None
        if fm.compare_figure is not None:
            copied = fig_dir / "failure_maps" / f"{slug(where.name)}_{fm.compare_figure.name}"
            copied.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fm.compare_figure, copied)
            figures.append(copied)
        value_a, value_b = cfg.compare_values
        for system in cfg.systems:
            cells = [c for c in fm.comparisons if c.verdict.system == system]
            closest = min(cells, key=lambda c: sorted((c.verdict.fisher_p, c.verdict.mannwhitney_p), reverse=True),
                          default=None)  # fmt: skip
            found = fm.found if fm.found is not None and fm.found.system == system else None
            rows.append(MapSearch(
                where.name, where, cfg.preset, list(cfg.lighting), list(cfg.wind), cfg.repeats, fm.n_finished,
                fm.n_planned, system, cfg.compare_param, value_a, value_b, len(cells), sum(c.holds for c in cells),
                closest, found, copied,
            ))  # fmt: skip
    return rows


def failure_map_section(rows: list[MapSearch], entries: list[str], notes: list[str], out_dir: Path) -> Section:
    """The table of :func:`map_searches` and each map's comparison figure; ``notes``: the maps skipped."""
    sec = Section("Study: where the compared values differ over lighting and wind (failure maps)")
    if not entries:
        sec.para("No failure map listed in study.failure_maps.")
        return sec
    sec.para("Each map runs every system at both values in every cell of a lighting x wind grid of one preset; a "
             "cell shows the effect when Fisher's exact test on the ok counts and the exact Mann-Whitney test on "
             "tracked fraction are both significant after Holm over the map's tests and B is ahead on both. Where a "
             "cell shows it, the clearest is saved as a preset (found_preset.yaml); where none does, the map says so.")
    for note in notes:
        sec.para(note)
    if not rows:
        return sec
    header = ["map", "preset", "lighting", "wind", "repeats", "runs", "system", "A", "B", "cells shown",
              "closest cell (ok A, ok B, Fisher p, Mann-Whitney p; Holm-adjusted)", "found preset"]
    sec.add_table(header, [[
        r.map, r.preset, ", ".join(f"{v:g}" for v in r.lighting), ", ".join(f"{v:g}" for v in r.wind),
        str(r.repeats), f"{r.n_finished}/{r.n_planned}", r.system, f"{r.param}={r.value_a}", f"{r.param}={r.value_b}",
        f"{r.n_shown}/{r.n_cells}", _closest(r.closest), _found(r),
    ] for r in rows])  # fmt: skip
    drawn: dict[Path, MapSearch] = {}
    for r in rows:
        if r.compare_figure is not None:
            drawn.setdefault(r.compare_figure, r)
    for figure, r in drawn.items():
        sec.figure(figure, f"{r.map}: ok rate of B minus A per lighting x wind cell; framed where both tests agree "
                           f"(the whole map: {r.out_dir / 'failure_map.html'})", out_dir)  # fmt: skip
    return sec


def _closest(cell: CellComparison | None) -> str:
    if cell is None:
        return "n/a"
    v = cell.verdict
    return (f"lighting {cell.lighting:g}, wind {cell.wind:g}: {v.ok_a}/{v.n_a}, {v.ok_b}/{v.n_b}, "
            f"{_p(v.fisher_p)}, {_p(v.mannwhitney_p)}; {_p(v.fisher_p_holm)}, {_p(v.mannwhitney_p_holm)}")


def _found(row: MapSearch) -> str:
    if row.n_shown == 0:
        return "none: no lighting and wind of this grid gives it"
    if row.found is None:
        return f"shown in {row.n_shown} cell(s); the map's preset was found by another system"
    return f"{row.found.name} (lighting {row.found.lighting:g}, wind {row.found.wind:g}; {row.found.path})"


def build_study(experiment: Experiment, runs: list[SweepRun], out_dir: Path, fig_dir: Path,
                sessions: Sequence[SweepSession] = ()) -> StudyResult:
    """Compute the study and its report sections (``experiment.study`` must be set); figures under ``fig_dir``,
    numbers in ``out_dir/study.json``, the sections alone in ``out_dir/findings.md``; ``sessions`` are the sweep's
    (its wall time)."""
    study = experiment.study or StudyConfig()
    result = StudyResult()
    refs = references(runs, result.notes)
    result.findings = findings(runs, refs)
    result.verdicts = study_verdicts(runs, study.compare, study.metrics, alpha=experiment.alpha, holm=study.holm,
                                     n_boot=experiment.bootstrap, seed=experiment.seed)  # fmt: skip
    result.drift = drift_rows(runs, refs)
    traj, cloud = geometry_sections(runs, experiment.systems, refs, out_dir, fig_dir, result.figures, result.notes)
    result.sections = [
        findings_section(result.findings),
        verdict_section(result.verdicts, study.compare, experiment.alpha, study.holm),
        traj,
        cloud,
        drift_section(result.drift, out_dir, fig_dir, result.figures),
        appearance_section(study, out_dir, fig_dir, result.figures, result.notes, result.appearance_datasets),
    ]
    map_notes: list[str] = []
    result.map_searches = map_searches(study, fig_dir, result.figures, map_notes)
    result.notes += map_notes
    result.sections.append(failure_map_section(result.map_searches, study.failure_maps, map_notes, out_dir))
    from harness.experiments.study_findings import paper_findings

    result.paper = paper_findings(experiment, runs, refs, out_dir, fig_dir)
    result.sections += result.paper.sections
    result.figures += result.paper.figures
    result.notes += result.paper.notes
    done = finished_runs(runs)
    cost, repeats = study_cost(done, sessions), repeatability(done)
    result.sections.append(cost_section(cost, repeats, {r.plan.dataset: dataset_name(r.plan.dataset) for r in done}))
    (out_dir / FINDINGS_FILE).write_text(markdown_page(f"The study: {experiment.name}", [
        f"The study section of the report of `{experiment.name}` ({len(done)} finished runs); numbers in study.json, "
        "tests in verdicts.csv, one row per run in runs.csv."], result.sections), encoding="utf-8")
    result.json_path = out_dir / "study.json"
    result.json_path.write_text(json.dumps(json_safe({
        "findings": [asdict(f) for f in result.findings],
        "verdicts": [asdict(v) for v in result.verdicts],
        "scale_drift": [asdict(d) for d in result.drift],
        "appearance_datasets": result.appearance_datasets,
        "failure_maps": [asdict(m) for m in result.map_searches],
        "paper_findings": result.paper.rows,
        "cost": asdict(cost),
        "repeats": [asdict(r) for r in repeats],
        "notes": result.notes,
        "figures": [p.relative_to(out_dir).as_posix() for p in result.figures],
    }), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return result
