"""Scores of one run from its per-frame arrays: tracking statistics, per-segment Sim(3) ATE with coverage, which
frames are correct, the scale drift of the longest tracked segment against ground truth or GPS, and its
return/outbound ratio on an out-and-back (:func:`score_run`; :func:`score_frames` on a frame table)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from harness.errors import TrajectoryError
from harness.traj.api import (
    MIN_DRIFT_DISTANCE_M,
    JointScores,
    covered_distance,
    evaluate_gps,
    evaluate_scale_drift,
    finite_or_none,
    gps_reference,
    joint_scale_scores,
)
from harness.traj.correct import (
    GPS_DEFAULT_FLOOR_M,
    GT_FLOOR_M,
    Correctness,
    correct_frames,
    gps_correctness,
    gt_correctness,
)
from harness.traj.local_frame import reference_notes
from harness.traj.return_leg import GPS, GROUND_TRUTH, ReturnLegScores, score_return_leg
from harness.traj.scale_drift_joint import JointScaleDrift
from harness.traj.tracking import (
    SegmentedAte,
    TrackingStats,
    segmented_ate,
    split_segments,
    tracking_stats,
)
from harness.types.frames import FrameTable, pose_valid
from harness.types.gps import GpsFixes
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class RunScore:
    """Scores of one run. Fractions are of the frames fed; ATE in metres with its coverage; None = not computable
    (no reference, nothing tracked, too short)."""

    tracking: TrackingStats
    ate: SegmentedAte | None
    ate_sim3_rmse: float | None
    ate_coverage: float
    scale_drift_pct_per_100m: float | None
    scale_ratio_last_first: float | None
    scale_drift_source: str | None
    gps_ape_sim3_rmse: float | None
    gps_error_floor_m: float | None
    notes: tuple[str, ...] = ()
    scale_drift_ci95_pct_per_100m: tuple[float, float] | None = None
    scale_drift_method: str | None = None
    scale_drift_windowed_pct_per_100m: float | None = None
    return_outbound_scale_ratio: float | None = None
    return_outbound_scale_ratio_ci95: tuple[float, float] | None = None
    return_outbound_scale_ratio_gps: float | None = None
    return_outbound_scale_ratio_gps_ci95: tuple[float, float] | None = None
    correctness: Correctness | None = None
    drift_by_source: dict[str, JointScaleDrift] = field(default_factory=dict)

    def to_metrics(self) -> dict[str, Any]:
        """Flat metrics for a results store (tracking stats + ATE + scale drift; intervals as [lo, hi])."""
        out: dict[str, Any] = {k: v for k, v in asdict(self.tracking).items()}
        out.update(
            ate_sim3_rmse=self.ate_sim3_rmse,
            ate_coverage=self.ate_coverage,
            ate_n_matched=self.ate.n_matched if self.ate else 0,
            ate_n_segments_aligned=sum(1 for s in self.ate.segments if s.ape is not None) if self.ate else 0,
            scale_drift_pct_per_100m=self.scale_drift_pct_per_100m,
            scale_drift_ci95_pct_per_100m=_interval(self.scale_drift_ci95_pct_per_100m),
            scale_drift_method=self.scale_drift_method,
            scale_drift_windowed_pct_per_100m=self.scale_drift_windowed_pct_per_100m,
            scale_ratio_last_first=self.scale_ratio_last_first,
            return_outbound_scale_ratio=self.return_outbound_scale_ratio,
            return_outbound_scale_ratio_ci95=_interval(self.return_outbound_scale_ratio_ci95),
            return_outbound_scale_ratio_gps=self.return_outbound_scale_ratio_gps,
            return_outbound_scale_ratio_gps_ci95=_interval(self.return_outbound_scale_ratio_gps_ci95),
            gps_ape_sim3_rmse=self.gps_ape_sim3_rmse,
            gps_error_floor_m=self.gps_error_floor_m,
        )
        if self.correctness is not None:
            out.update(self.correctness.to_metrics())
        for source in ("ground_truth", "gps"):
            d = self.drift_by_source.get(source)
            tag = "gt" if source == "ground_truth" else "gps"
            out[f"scale_drift_{tag}_pct_per_100m"] = None if d is None else finite_or_none(d.drift_pct_per_100m)
            out[f"scale_drift_{tag}_ci95_pct_per_100m"] = None if d is None else list(d.ci95_pct_per_100m)
        return out


def _interval(ci: tuple[float, float] | None) -> list[float] | None:
    return None if ci is None else [float(ci[0]), float(ci[1])]


def score_frames(
    table: FrameTable,
    ground_truth: Trajectory | None = None,
    gps: GpsFixes | None = None,
    **kwargs: Any,
) -> RunScore:
    """:func:`score_run` on a :class:`~harness.traj.tracking.FrameTable` (e.g. from
    :func:`harness.formats.run_frames.read_run_frames` or :func:`harness.formats.driver_frames.read_frames_table`)."""
    return score_run(table.timestamps_s, None, table.state, table.segment, table.positions, table.quat_xyzw,
                     ground_truth, gps, **kwargs)


def score_run(
    timestamps_s: np.ndarray,
    valid: np.ndarray | None,
    state: np.ndarray | None,
    segment: np.ndarray | None,
    positions: np.ndarray,
    quat_xyzw: np.ndarray,
    ground_truth: Trajectory | None = None,
    gps: GpsFixes | None = None,
    *,
    t_max_diff: float = 0.01,
    window_m: float = 50.0,
    horizontal: bool = False,
    gps_t_offset: float = 0.0,
) -> RunScore:
    """Score one run from per-frame arrays over the N frames fed (never raises for a failed system).

    ``positions`` (N,3) / ``quat_xyzw`` (N,4) world-from-camera, NaN where no pose; ``valid`` (N,) bool (default:
    finite pose); ``state`` (N,) str is kept for the caller, validity decides; ``segment`` (N,) int (default: one
    segment). With ``ground_truth``: per-segment Sim(3) ATE + coverage, and scale drift against it when there is
    no GPS. With ``gps``: scale drift (on the segment with most tracked frames) and global Sim(3) ATE vs GPS
    (``gps_t_offset`` s added to the frame times to reach the GPS clock). The headline scale drift is the joint
    estimate (``scale_drift_method`` "joint", with its 95 % interval), the windowed one is kept beside it; an
    out-and-back reference adds the return/outbound scale ratio.
    """
    t, p, q, v, seg = _frame_arrays(timestamps_s, valid, segment, positions, quat_xyzw)
    trk = tracking_stats(v, seg)
    notes: list[str] = reference_notes(ground_truth)
    ate = None
    if ground_truth is not None and trk.n_tracked:
        ate = segmented_ate(ground_truth, t, p, q, seg, v, len(t), t_max_diff=t_max_diff)
        notes += [f"segment {s.segment}: {s.note}" for s in ate.segments if s.note]
    correctness = _correctness(ground_truth, gps, ate, t, p, seg, v, trk.n_tracked, gps_t_offset)
    segs = split_segments(seg, v)
    drift, legs = _DriftScores(), ReturnLegScores()
    if segs:
        main = max(segs, key=len)
        drift = _scale_drift(Trajectory(t[main], p[main], q[main]), ground_truth, gps, t_max_diff=t_max_diff,
                             window_m=window_m, horizontal=horizontal, gps_t_offset=gps_t_offset)  # fmt: skip
        legs = score_return_leg(Trajectory(t[main], p[main], q[main]), ground_truth, gps, gps_t_offset=gps_t_offset)
    gt_legs, gps_legs = legs.ratio(GROUND_TRUTH), legs.ratio(GPS)
    joint = drift.joint
    drift_pct = finite_or_none(joint.drift.drift_pct_per_100m if joint.drift is not None else None)
    return RunScore(
        tracking=trk,
        ate=ate,
        ate_sim3_rmse=ate.rmse_m if ate else None,
        ate_coverage=ate.coverage if ate else 0.0,
        scale_drift_pct_per_100m=drift_pct,
        scale_ratio_last_first=finite_or_none(drift.ratio),
        scale_drift_source=drift.source if drift_pct is not None else None,
        gps_ape_sim3_rmse=finite_or_none(drift.gps_rmse),
        gps_error_floor_m=drift.gps_floor,
        notes=tuple(notes + drift.notes),
        scale_drift_ci95_pct_per_100m=joint.drift.ci95_pct_per_100m if joint.drift is not None else None,
        scale_drift_method=joint.drift.method if joint.drift is not None else None,
        scale_drift_windowed_pct_per_100m=finite_or_none(drift.windowed),
        return_outbound_scale_ratio=gt_legs.ratio if gt_legs is not None else None,
        return_outbound_scale_ratio_ci95=(gt_legs.ci_low, gt_legs.ci_high) if gt_legs is not None else None,
        return_outbound_scale_ratio_gps=gps_legs.ratio if gps_legs is not None else None,
        return_outbound_scale_ratio_gps_ci95=(gps_legs.ci_low, gps_legs.ci_high) if gps_legs is not None else None,
        correctness=correctness,
        drift_by_source=drift.by_source,
    )


def _frame_arrays(
    timestamps_s: np.ndarray, valid: np.ndarray | None, segment: np.ndarray | None, positions: np.ndarray,
    quat_xyzw: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t (N,) s, positions (N,3), quat_xyzw (N,4), valid (N,) bool, segment (N,) int) of :func:`score_run`'s
    arguments: a frame is valid when the caller says so (by default) and its pose and time are finite."""
    t = np.asarray(timestamps_s, dtype=np.float64).reshape(-1)
    n = len(t)
    p = np.asarray(positions, dtype=np.float64).reshape(n, 3)
    q = np.asarray(quat_xyzw, dtype=np.float64).reshape(n, 4)
    v = pose_valid(p, q) if valid is None else (np.asarray(valid, dtype=bool).reshape(n) & pose_valid(p, q))
    v &= np.isfinite(t)
    seg = np.zeros(n, dtype=np.int64) if segment is None else np.asarray(segment, dtype=np.int64).reshape(n)
    return t, p, q, v, seg


@dataclass
class _DriftScores:
    """Scale drift of a run's longest tracked segment against its reference, as :func:`_scale_drift` gathers it:
    ``joint`` the headline (joint fit), ``windowed`` %/100 m and ``ratio`` last/first window of the windowed fit,
    ``source`` "gps" or "ground_truth", the ATE against GPS and its error floor (metres), the joint drift against
    each reference there is, and notes on what could not be computed."""

    joint: JointScores = field(default_factory=JointScores)
    windowed: float | None = None
    ratio: float | None = None
    source: str | None = None
    gps_rmse: float | None = None
    gps_floor: float | None = None
    by_source: dict[str, JointScaleDrift] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _scale_drift(
    est: Trajectory, ground_truth: Trajectory | None, gps: GpsFixes | None, *, t_max_diff: float, window_m: float,
    horizontal: bool, gps_t_offset: float,
) -> _DriftScores:
    """Scale drift of ``est`` (the longest tracked segment, world-from-camera) against GPS when there is GPS,
    else against ground truth; none when the ground truth says the segment covers too short a path."""
    out = _DriftScores()
    try:
        _fit_drift(out, est, ground_truth, gps, t_max_diff, window_m, horizontal, gps_t_offset)
    except TrajectoryError as exc:
        out.notes.append(f"scale drift: {exc.format(hint=False)}")
    out.notes += list(out.joint.notes)
    if ground_truth is not None:  # the exact path decides what a noisy GPS track cannot: is it long enough?
        covered = covered_distance(ground_truth.timestamps_s, ground_truth.positions, est.timestamps_s[0],
                                   est.timestamps_s[-1])  # fmt: skip
        if covered < MIN_DRIFT_DISTANCE_M and (out.joint.drift is not None or out.windowed is not None):
            out.notes.append(f"scale drift: the tracked segment covers {covered:.1f} m of the ground truth, fewer "
                             f"than the {MIN_DRIFT_DISTANCE_M:g} m a drift per 100 m needs; none reported")
            out.joint, out.windowed, out.ratio = JointScores(), None, None  # the ground-truth drift refused it already
    if out.joint.drift is not None and out.source is not None:
        out.by_source.setdefault(out.source, out.joint.drift)
    return out


def _fit_drift(
    out: _DriftScores, est: Trajectory, ground_truth: Trajectory | None, gps: GpsFixes | None, t_max_diff: float,
    window_m: float, horizontal: bool, gps_t_offset: float,
) -> None:
    """Fill ``out`` with the joint and windowed drift of ``est`` against GPS, else ground truth (the joint drift
    against ground truth is kept in ``out.by_source`` beside a GPS one); raises TrajectoryError part way."""
    gt_joint = JointScores()
    if ground_truth is not None:
        gt_joint = joint_scale_scores(ground_truth.timestamps_s, ground_truth.positions, est)
        if gt_joint.drift is not None:
            out.by_source["ground_truth"] = gt_joint.drift
    if gps is not None:
        g = evaluate_gps(gps, est, window_m, horizontal, t_offset=gps_t_offset)
        out.gps_rmse, out.gps_floor = g.ape_sim3.rmse, g.gps_error_floor_m
        out.joint, out.source = g.joint or JointScores(), "gps"
        if g.drift is not None:
            out.windowed, out.ratio = g.drift.drift_pct_per_100m, g.drift.ratio_last_first
        elif g.note:  # a run has no window option: name the command that has one
            how = "" if g.note_field != "window_m" else (
                f" (a run scores {window_m:g} m windows; `harness eval gps GPS_FILE RUN_DIR/trajectory.tum "
                "--window-m W`, W below the path's length, scores shorter ones)")  # fmt: skip
            out.notes.append(f"scale drift: {g.note}{how}")
    elif ground_truth is not None:
        out.source, out.joint = "ground_truth", gt_joint
        d = evaluate_scale_drift(ground_truth, est, window_m, t_max_diff=t_max_diff)
        out.windowed, out.ratio = d.drift_pct_per_100m, d.ratio_last_first


def _correctness(
    ground_truth: Trajectory | None, gps: GpsFixes | None, ate: SegmentedAte | None, t: np.ndarray,
    p: np.ndarray, seg: np.ndarray, v: np.ndarray, n_tracked: int, gps_t_offset: float,
) -> Correctness | None:
    """Which tracked frames are correct (:mod:`harness.traj.correct`): against ground truth where there is one,
    else against GPS; None without either."""
    if ground_truth is not None:
        if ate is None:
            return correct_frames((), len(t), n_tracked, reference="ground_truth", floor_m=GT_FLOOR_M)
        return gt_correctness(ate, len(t), n_tracked)
    if gps is None:
        return None
    try:
        track, accuracy, _ = gps_reference(gps)
    except TrajectoryError:
        return correct_frames((), len(t), n_tracked, reference="gps", floor_m=GPS_DEFAULT_FLOOR_M)
    return gps_correctness(track.timestamps_s - gps_t_offset, track.positions, np.asarray(accuracy, dtype=float),
                           t, p, seg, v)
