"""The return leg of an out-and-back against its outbound leg, and the scale drift per 100 m, against ground truth
or GPS, each with a 95 % interval or "cannot tell" with the reason (the paper's Fig. 2b measured).

**Ratio.** The turn is found in the ground truth (:func:`harness.traj.out_and_back.find_turn`; the exact path, not
the canopy GPS, decides where the turn is), and the same turn time splits the GPS fixes. One Sim(3) maps the whole
tracked segment onto the reference with a scale ``s_out`` on the outbound leg and ``s_out * rho`` on the return
leg (the ``legs`` model of :func:`harness.traj.scale_drift_joint.fit_joint`). The ratio reported is ``1 / rho``
(:class:`harness.traj.scale_drift_joint.LegScaleRatio`, as ``harness eval gps`` prints it): the return leg's length
in the estimate over its outbound leg's, each relative to the reference's, so < 1 means the return route appears
shorter (the paper's words on ORB-SLAM2), far below 1 that its frames are stacked together (DSO).

**Interval.** The fit's own interval: the Huber sandwich covariance inflated by the integrated autocorrelation
time of the residuals (an effective sample size), a Student t quantile on ``log rho``, turned into an interval of
the ratio by ``exp(-log rho)``. It needs no refits and is the interval the joint drift already reports; its
coverage against GPS with correlated canopy error is measured by ``tests/benchmarks/bench_scale_drift.py`` (near
nominal on out-and-back paths). Against ground truth the residuals are the estimate's own position error (smooth,
correlated over many frames), which the autocorrelation time accounts for in the same way; the interval then says
how precisely this run's trajectory fixes the ratio, not how a rerun would scatter (reruns measure that).

**Cannot tell** (``status``), with the reason, when: the tracked segment does not span the turn, or covers less
than ``MIN_LEG_COVER`` of either leg of the reference; fewer than ``MIN_LEG_POINTS`` reference points (ground-truth
poses or GPS fixes) fall on either tracked leg; against GPS, the tracked outbound extent is below
``MIN_EXTENT_OVER_GPS_ERROR`` times the GPS error (then the ratio is as much GPS error as scale); the fit fails.

**Drift.** ``log s = log s0 + kappa D / 100`` fitted jointly (``drift`` model), % per 100 m with its interval;
cannot tell when the tracked path is shorter than ``MIN_DRIFT_DISTANCE_M``, or the interval is too wide to say
anything: wider than ``MAX_DRIFT_WIDTH_PCT`` %/100 m, or containing 0 and +-``DRIFT_TELL_PCT`` %/100 m at once
(no drift and a large one both fit).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from harness.errors import TrajectoryError
from harness.stats.verdict import Verdict
from harness.traj.api import MIN_DRIFT_DISTANCE_M, gps_reference
from harness.traj.gps import accuracy_weights
from harness.traj.out_and_back import find_turn
from harness.traj.scale_drift import path_distance, smoothed_path_distance
from harness.traj.scale_drift_joint import joint_scale_drift, return_outbound_ratio
from harness.types.gps import GpsFixes
from harness.types.trajectory import Trajectory

MEASURED = "measured"
CANNOT_TELL = Verdict.CANNOT_TELL  # a measurement without an interval: the one verdict vocabulary's word
GROUND_TRUTH = "ground_truth"
GPS = "gps"

#: Share of each reference leg (outbound, return) the tracked segment must span.
MIN_LEG_COVER = 0.5
#: Reference points (ground-truth poses or GPS fixes) each tracked leg needs.
MIN_LEG_POINTS = 20
#: The tracked outbound extent (m) must be at least this many times the GPS error (m) for a ratio against GPS.
MIN_EXTENT_OVER_GPS_ERROR = 10.0
#: A drift interval wider than this (% per 100 m) says nothing.
MAX_DRIFT_WIDTH_PCT = 100.0
#: A drift interval containing 0 and +- this (% per 100 m) says nothing either.
DRIFT_TELL_PCT = 50.0
#: Seconds of block means the turn is searched on: the exact ground truth needs only its sway smoothed (1 s); a GPS
#: track, the 5 s of :func:`harness.traj.out_and_back.find_turn`.
GT_TURN_SMOOTH_S = 1.0
GPS_TURN_SMOOTH_S = 5.0


@dataclass(frozen=True)
class LegRatio:
    """Return/outbound ratio of one tracked segment against one reference (``ground_truth`` or ``gps``): ratio
    = return leg's length over outbound's in the estimate relative to the reference (< 1: the return appears
    shorter) with its 95 % interval; ``outbound_m`` / ``return_m`` the reference's path (m) the segment spans on
    each leg; ``n_outbound`` / ``n_return`` reference points on them; NaN and a reason when it cannot tell."""

    reference: str
    status: str
    reason: str
    ratio: float
    ci_low: float
    ci_high: float
    outbound_m: float
    return_m: float
    n_outbound: int
    n_return: int
    turn_time_s: float
    n_effective: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class DriftMeasure:
    """Joint scale drift (% per 100 m of reference path) of one tracked segment against one reference, with its
    95 % interval; ``path_m`` the reference path it spans; cannot tell (and why) when the interval says nothing."""

    reference: str
    status: str
    reason: str
    drift_pct_per_100m: float
    ci_low: float
    ci_high: float
    path_m: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _leg_spans(path_t: np.ndarray, path_dist: np.ndarray, t0: float, t1: float, turn_s: float
               ) -> tuple[float, float, float, float]:
    """(tracked outbound m, tracked return m, whole outbound leg m, whole return leg m) along the path; a segment
    on one side of the turn tracks nothing of the other leg."""
    d0, d1, dt = (float(np.interp(x, path_t, path_dist)) for x in (t0, t1, turn_s))
    return min(dt, d1) - d0, d1 - max(dt, d0), dt - float(path_dist[0]), float(path_dist[-1]) - dt


def leg_ratio(
    ref_t: np.ndarray, ref_p: np.ndarray, est_t: np.ndarray, est_p: np.ndarray, turn_time_s: float,
    reference: str, *, weights: np.ndarray | None = None, path: tuple[np.ndarray, np.ndarray] | None = None,
    gps_error_m: float | None = None,
) -> LegRatio:
    """:class:`LegRatio` of the estimate ``est_p`` (N,3) at ``est_t`` (N,) s (one tracked segment, estimate units)
    against reference positions ``ref_p`` (n,3) metres at ``ref_t`` (n,) s on the same clock, split at
    ``turn_time_s`` (found in the ground truth). ``weights`` (n,) inverse variances of GPS fixes; ``path`` (t, xyz)
    the path the leg lengths are read on (the ground truth; default the reference smoothed over 5 s);
    ``gps_error_m`` the GPS error (m) the outbound extent is compared with (GPS only). Never raises."""
    et, ep = np.asarray(est_t, dtype=float), np.asarray(est_p, dtype=float)
    rt, rp = np.asarray(ref_t, dtype=float), np.asarray(ref_p, dtype=float)
    pt, pp = path if path is not None else (rt, rp)
    pdist = path_distance(pp) if path is not None else smoothed_path_distance(rp, rt, 5.0)
    out_m, back_m, leg_out, leg_back = _leg_spans(np.asarray(pt, float), pdist, et[0], et[-1], turn_time_s)
    inside = (rt >= et[0]) & (rt <= et[-1])
    n_out, n_back = int((inside & (rt <= turn_time_s)).sum()), int((inside & (rt > turn_time_s)).sum())

    def result(status: str, reason: str, ratio: float = math.nan, ci: tuple[float, float] = (math.nan, math.nan),
               n_eff: float = math.nan) -> LegRatio:
        return LegRatio(reference, status, reason, ratio, ci[0], ci[1], max(out_m, 0.0), max(back_m, 0.0), n_out,
                        n_back, float(turn_time_s), n_eff)

    if not et[0] < turn_time_s < et[-1]:
        return result(CANNOT_TELL, "the tracked segment does not span the turn: one leg only")
    for leg, got, whole in (("outbound", out_m, leg_out), ("return", back_m, leg_back)):
        if got < MIN_LEG_COVER * whole:
            return result(CANNOT_TELL, f"tracked {got:.0f} m of the {whole:.0f} m {leg} leg, fewer than "
                                       f"{100 * MIN_LEG_COVER:g} % of it")
    if min(n_out, n_back) < MIN_LEG_POINTS:
        return result(CANNOT_TELL, f"{n_out} {reference} points on the outbound leg and {n_back} on the return, "
                                   f"fewer than the {MIN_LEG_POINTS} each leg needs")
    if gps_error_m is not None and out_m < MIN_EXTENT_OVER_GPS_ERROR * gps_error_m:
        return result(CANNOT_TELL, f"the tracked outbound extent {out_m:.0f} m is less than "
                                   f"{MIN_EXTENT_OVER_GPS_ERROR:g} times the GPS error {gps_error_m:.1f} m")
    try:
        fit = return_outbound_ratio(rt, rp, et, ep, turn_time_s, weights=weights,
                                    est_distance=smoothed_path_distance(ep, et, 1.0))
    except TrajectoryError as exc:
        return result(CANNOT_TELL, f"the fit failed: {exc.message}")
    lo, hi = fit.ci95
    if not all(math.isfinite(v) and v > 0 for v in (fit.ratio, lo, hi)):
        return result(CANNOT_TELL, "the fit is degenerate (no finite interval)")
    return result(MEASURED, "", fit.ratio, (lo, hi), fit.n_effective)


def drift_cannot_tell(ci: tuple[float, float]) -> str:
    """Why a drift interval (% per 100 m) says nothing (module docstring), "" when it says something."""
    lo, hi = ci
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "no finite interval"
    if hi - lo > MAX_DRIFT_WIDTH_PCT:
        return f"the interval spans {hi - lo:.3g} %/100 m, more than {MAX_DRIFT_WIDTH_PCT:g}"
    if lo <= 0.0 <= hi and (lo <= -DRIFT_TELL_PCT or hi >= DRIFT_TELL_PCT):
        return f"the interval holds both 0 and {'-' if lo <= -DRIFT_TELL_PCT else '+'}{DRIFT_TELL_PCT:g} %/100 m"
    return ""


def drift_measure(
    ref_t: np.ndarray, ref_p: np.ndarray, est_t: np.ndarray, est_p: np.ndarray, reference: str, *,
    weights: np.ndarray | None = None, path_m: float,
) -> DriftMeasure:
    """:class:`DriftMeasure` of one tracked segment (as :func:`leg_ratio`) against the reference; ``path_m`` the
    reference path (m, read on the ground truth where there is one) between its first and last frame."""
    et, ep = np.asarray(est_t, dtype=float), np.asarray(est_p, dtype=float)

    def result(status: str, reason: str, value: float = math.nan,
               ci: tuple[float, float] = (math.nan, math.nan)) -> DriftMeasure:
        return DriftMeasure(reference, status, reason, value, ci[0], ci[1], float(path_m))

    if not path_m >= MIN_DRIFT_DISTANCE_M:
        return result(CANNOT_TELL, f"the tracked path {path_m:.1f} m is shorter than {MIN_DRIFT_DISTANCE_M:g} m")
    try:
        d = joint_scale_drift(ref_t, ref_p, et, ep, weights=weights, est_distance=smoothed_path_distance(ep, et, 1.0))
    except TrajectoryError as exc:
        return result(CANNOT_TELL, f"the fit failed: {exc.message}")
    ci = (float(d.ci95_pct_per_100m[0]), float(d.ci95_pct_per_100m[1]))
    why = drift_cannot_tell(ci)
    return result(CANNOT_TELL if why else MEASURED, why, float(d.drift_pct_per_100m), ci)


@dataclass(frozen=True)
class ReturnLegScores:
    """A tracked segment's :class:`LegRatio` and :class:`DriftMeasure` against each reference there is (ground
    truth first, then GPS), the turn time (s, None: not out-and-back) and where it was found, and the GPS error (m)
    the GPS ratio was gated on."""

    ratios: tuple[LegRatio, ...] = ()
    drifts: tuple[DriftMeasure, ...] = ()
    turn_time_s: float | None = None
    turn_source: str | None = None
    gps_error_m: float | None = None

    def ratio(self, reference: str) -> LegRatio | None:
        """The measured ratio against ``reference``; None when there is none or it cannot tell."""
        return next((r for r in self.ratios if r.reference == reference and r.status == MEASURED), None)


def gps_error_m(gps_t: np.ndarray, gps_enu: np.ndarray, accuracy_m: np.ndarray,
                ground_truth: Trajectory | None) -> float:
    """The GPS error (m) a ratio against GPS is gated on: the larger of the fixes' reported horizontal accuracy
    (RMS) and, with ground truth, the RMS horizontal distance of the fixes from it after their median offset (both
    east-north-up); NaN when neither is known."""
    acc = np.asarray(accuracy_m, dtype=float)
    values = [float(np.sqrt(np.nanmean(acc ** 2)))] if np.isfinite(acc).any() else []
    if ground_truth is not None and len(ground_truth) >= 2:
        inside = (gps_t >= ground_truth.timestamps_s[0]) & (gps_t <= ground_truth.timestamps_s[-1])
        if inside.sum() >= 2:
            truth = np.column_stack([np.interp(gps_t[inside], ground_truth.timestamps_s, ground_truth.positions[:, k])
                                     for k in range(2)])
            off = gps_enu[inside, :2] - truth
            off -= np.median(off, axis=0)
            values.append(float(np.sqrt(np.mean(np.sum(off ** 2, axis=1)))))
    return max(values) if values else math.nan


def score_return_leg(est: Trajectory, ground_truth: Trajectory | None, gps: GpsFixes | None, *,
                     gps_t_offset: float = 0.0) -> ReturnLegScores:
    """Ratio and drift of ``est`` (one tracked segment, world-from-camera, its own clock) against the ground truth
    and against the GPS (``gps_t_offset`` s added to the estimate's times reaches the GPS clock). The turn is found
    in the ground truth; without one, in the GPS track (noted in ``turn_source``). Leg lengths and the drift's path
    are read on the ground truth where there is one. Never raises."""
    t_est, first = np.unique(est.timestamps_s, return_index=True)
    p_est = est.positions[first]
    refs: list[tuple[str, np.ndarray, np.ndarray, np.ndarray | None]] = []
    gps_err = None
    if ground_truth is not None and len(ground_truth) >= 2:
        refs.append((GROUND_TRUTH, ground_truth.timestamps_s, ground_truth.positions, None))
    if gps is not None and len(gps) >= 2:
        try:
            track, acc, _ = gps_reference(gps)
        except TrajectoryError:
            track = None
        if track is not None:
            g_t = track.timestamps_s - gps_t_offset
            gps_err = gps_error_m(g_t, track.positions, acc, ground_truth)
            refs.append((GPS, g_t, track.positions, accuracy_weights(acc)))
    if not refs or len(t_est) < 2:
        return ReturnLegScores(gps_error_m=gps_err)
    path_t, path_p = (refs[0][1], refs[0][2])
    path_dist = path_distance(path_p) if refs[0][0] == GROUND_TRUTH else smoothed_path_distance(path_p, path_t, 5.0)
    path_m = float(np.interp(t_est[-1], path_t, path_dist) - np.interp(t_est[0], path_t, path_dist))
    drifts = tuple(drift_measure(rt, rp, t_est, p_est, name, weights=w, path_m=path_m) for name, rt, rp, w in refs)
    turn = find_turn(path_t, path_p, GT_TURN_SMOOTH_S if refs[0][0] == GROUND_TRUTH else GPS_TURN_SMOOTH_S)
    if turn is None:
        return ReturnLegScores((), drifts, None, None, gps_err)
    path = (path_t, path_p) if refs[0][0] == GROUND_TRUTH else None
    ratios = tuple(
        leg_ratio(rt, rp, t_est, p_est, turn.time_s, name, weights=w, path=path,
                  gps_error_m=gps_err if name == GPS else None)  # an unknown (NaN) GPS error gates nothing
        for name, rt, rp, w in refs)
    return ReturnLegScores(ratios, drifts, turn.time_s, refs[0][0], gps_err)
