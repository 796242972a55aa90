"""Library API of the trajectory toolkit: what the CLI, the runner framework and the experiments call.

- :func:`evaluate_trajectory`: evo-identical association, alignment, APE and RPE of an estimate against a 6-DoF
  reference (the ``harness eval traj`` JSON contract).
- :func:`evaluate_gps`: an estimate against GPS fixes (ENU about the first fix, outliers rejected, accuracy
  weighted): global Sim(3) ATE with the GPS error floor, the joint scale drift (all fixes at once, with a 95 %
  interval; the headline), the windowed per-window scale and drift, and the return/outbound scale ratio of an
  out-and-back track.

The scores of one run from its per-frame arrays are :func:`harness.traj.run_score.score_run`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.errors import TrajectoryError
from harness.traj.align import Sim3, umeyama
from harness.traj.align import align as align_matched
from harness.traj.gps import accuracy_weights, reject_outliers, to_enu
from harness.traj.metrics import (
    KittiErrors,
    Stats,
    ape_rotation_deg,
    ape_translation,
    kitti_relative_errors,
    rpe,
    rpe_pairs,
    stats,
)
from harness.traj.modes import AlignMode, DeltaUnit
from harness.traj.out_and_back import Turn, find_turn
from harness.traj.scale_drift import ScaleDrift, scale_drift, smoothed_path_distance
from harness.traj.scale_drift_joint import (
    JointScaleDrift,
    LegScaleRatio,
    joint_scale_drift,
    return_outbound_ratio,
)
from harness.traj.sync import associate, interpolate
from harness.types.gps import GpsFixes
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

MIN_MATCHED = 3
#: Reference distance (metres) the estimate must cover for a scale drift per 100 m: below it the drift is an
#: extrapolation of more than 5x (ORB-SLAM3 on a 3 m clip gave 4e4 to 5e6 %/100 m over repeats) and is not reported.
MIN_DRIFT_DISTANCE_M = 20.0
#: Seconds over which a reference is smoothed before the distance it covers is measured: 1 s for ground truth;
#: 5 s for GPS, whose noise makes a track far longer than the path (a 15 m walk under the synthetic canopy GPS
#: measured more than 20 m when smoothed over 1 s).
GT_COVER_SMOOTH_S = 1.0
GPS_COVER_SMOOTH_S = 5.0


def covered_distance(ref_timestamps_s: np.ndarray, ref_positions: np.ndarray, t0: float, t1: float,
                     smooth_s: float = GT_COVER_SMOOTH_S) -> float:
    """Distance (m) the reference travels between ``t0`` and ``t1`` s, smoothed over ``smooth_s``."""
    t = np.asarray(ref_timestamps_s, dtype=np.float64)
    inside = (t >= t0) & (t <= t1)
    if inside.sum() < 2:
        return 0.0
    return float(smoothed_path_distance(np.asarray(ref_positions)[inside], t[inside], smooth_s)[-1])


@dataclass(frozen=True)
class TrajectoryEvaluation:
    """Result of :func:`evaluate_trajectory`. ``ape``/``rpe``: translation, metres; ``*_rotation_deg``: degrees."""

    n_ref: int
    n_est: int
    n_matched: int
    align: AlignMode
    alignment: Sim3
    ape: Stats
    ape_rotation_deg: Stats
    rpe: Stats
    rpe_rotation_deg: Stats
    n_rpe_pairs: int
    delta: float
    delta_unit: DeltaUnit
    all_pairs: bool
    matched_timestamps_s: np.ndarray = field(repr=False)
    ape_errors_m: np.ndarray = field(repr=False)
    kitti: KittiErrors | None = None

    def to_json(self, extended: bool = False) -> dict[str, Any]:
        """The ``harness eval traj --json`` contract; ``extended`` adds rotation errors, pair counts, KITTI."""
        out: dict[str, Any] = {
            "n_ref": self.n_ref,
            "n_est": self.n_est,
            "n_matched": self.n_matched,
            "ape": self.ape.to_dict(),
            "rpe": self.rpe.to_dict(),
            "alignment": self.alignment.to_dict(),
        }
        if extended:
            out["align"] = self.align.value
            out["ape_rotation_deg"] = self.ape_rotation_deg.to_dict()
            out["rpe_rotation_deg"] = self.rpe_rotation_deg.to_dict()
            out["rpe_pairs"] = self.n_rpe_pairs
            out["delta"] = self.delta
            out["delta_unit"] = self.delta_unit.value
            out["all_pairs"] = self.all_pairs
            if self.kitti is not None:
                out["kitti"] = self.kitti.to_dict()
        return out


def match(
    ref: Trajectory,
    est: Trajectory,
    t_max_diff: float = 0.01,
    t_offset: float = 0.0,
    *,
    ref_name: str = "reference",
    est_name: str = "estimate",
    min_matched: int = MIN_MATCHED,
) -> tuple[Trajectory, Trajectory]:
    """Validated, associated copies (ref, est) of equal length (evo's ``associate_trajectories``)."""
    ref.validate(ref_name, allow_duplicates=True)
    est.validate(est_name, allow_duplicates=True)
    assoc = associate(ref, est, t_max_diff, t_offset, ref_name=ref_name, est_name=est_name)
    if len(assoc) < min_matched:
        raise TrajectoryError(
            f"only {len(assoc)} poses of {ref_name} and {est_name} match in time (|dt| <= {t_max_diff} s); at "
            f"least {min_matched} are needed",
            file=est_name,
            hint="try a larger --t-max-diff, or a --t-offset if the clocks differ",
        )
    return ref.subset(assoc.ref_index), est.subset(assoc.est_index)


def match_interpolated(
    ref: Trajectory,
    est: Trajectory,
    t_offset: float = 0.0,
    max_gap_s: float | None = None,
    *,
    ref_name: str = "reference",
    est_name: str = "estimate",
) -> tuple[Trajectory, Trajectory]:
    """(ref sampled at the estimate's times + ``t_offset``, the estimate poses inside ref's time span)."""
    ref.validate(ref_name, allow_duplicates=True)
    est.validate(est_name, allow_duplicates=True)
    sampled, ok = interpolate(ref, est.timestamps_s + t_offset, max_gap_s=max_gap_s)
    if ok.sum() < MIN_MATCHED:
        raise TrajectoryError(
            f"only {int(ok.sum())} poses of {est_name} lie inside the time span of {ref_name}; at least "
            f"{MIN_MATCHED} are needed", file=est_name, hint="check the clocks, or pass --t-offset")
    return sampled, est.subset(ok)


def evaluate_trajectory(
    ref: Trajectory,
    est: Trajectory,
    align: AlignMode | str = AlignMode.sim3,
    t_max_diff: float = 0.01,
    t_offset: float = 0.0,
    delta: float = 1,
    delta_unit: DeltaUnit | str = DeltaUnit.frames,
    all_pairs: bool = False,
    *,
    n_align: int | None = None,
    rel_delta_tol: float = 0.1,
    kitti: bool = False,
    interpolate_ref: bool = False,
    max_gap_s: float | None = None,
    ref_name: str = "reference",
    est_name: str = "estimate",
) -> TrajectoryEvaluation:
    """APE and RPE of ``est`` against ``ref`` as evo computes them.

    Association: nearest timestamp within ``t_max_diff`` s, ``t_offset`` s added to the estimate. Alignment
    ``align`` (none, se3, sim3, posyaw, origin, scale) on the matched positions (only the first ``n_align``
    poses when given); the RPE uses the same aligned (with sim3: scaled) estimate, pairs chosen on the estimate with
    ``delta`` in frames or metres. ``kitti`` adds the KITTI 100-800 m relative errors. ``interpolate_ref`` samples
    the reference at the estimate's times instead (linear + slerp; for low-rate references; not in evo's default),
    skipping times outside it or in gaps longer than ``max_gap_s``.
    """
    mode = AlignMode(align)
    unit = DeltaUnit(delta_unit)
    if interpolate_ref:
        r, e = match_interpolated(ref, est, t_offset, max_gap_s, ref_name=ref_name, est_name=est_name)
    else:
        r, e = match(ref, est, t_max_diff, t_offset, ref_name=ref_name, est_name=est_name)
    tf = align_matched(r, e, mode, n_align)
    e_al = tf.apply(e)
    ape_err = ape_translation(r, e_al)
    i, j = rpe_pairs(e_al, delta, unit, all_pairs, rel_delta_tol)
    rel = rpe(r, e_al, i, j)
    kit = kitti_relative_errors(r, e_al) if kitti else None
    return TrajectoryEvaluation(
        n_ref=len(ref), n_est=len(est), n_matched=len(r), align=mode, alignment=tf,
        ape=stats(ape_err), ape_rotation_deg=stats(ape_rotation_deg(r, e_al)),
        rpe=stats(rel.translation_m), rpe_rotation_deg=stats(rel.rotation_deg), n_rpe_pairs=len(i),
        delta=float(delta), delta_unit=unit, all_pairs=all_pairs,
        matched_timestamps_s=e.timestamps_s, ape_errors_m=ape_err, kitti=kit,
    )


# ---------------------------------------------------------------- GPS


@dataclass(frozen=True)
class GpsEvaluation:
    """Result of :func:`evaluate_gps`. ``ape_sim3``: metres after the global (weighted) Sim(3); ``gps_error_floor_m``:
    RMS of the matched fixes' reported 1-sigma horizontal accuracy (None when the receiver gave none): an ATE near
    it means the estimate is as good as this GPS can tell."""

    n_fixes: int
    n_rejected: int
    n_matched: int
    horizontal: bool
    alignment: Sim3
    ape_sim3: Stats
    gps_error_floor_m: float | None
    drift: ScaleDrift | None
    note: str = ""  # why there is no windowed drift (``drift`` None)
    joint: JointScores | None = None
    note_field: str | None = None  # the argument ``note`` is about (``window_m``, ``stride_m``), if any

    def windowed_reason(self) -> str | None:
        """Why the windowed drift (and the last/first ratio) could not be computed; None when it was."""
        d = self.drift
        if d is None:
            return self.note or "not computed"
        if math.isfinite(d.drift_pct_per_100m):
            return None
        return d.reason or "not computed"

    def to_json(self) -> dict[str, Any]:
        """The ``harness eval gps --json`` contract: ``scale_drift_pct_per_100m`` is the joint estimate (with
        ``scale_drift_ci95_pct_per_100m`` and ``scale_drift_method``), the windowed one is
        ``scale_drift_windowed_pct_per_100m`` beside ``scale_per_window``. A value that could not be computed is
        null with the reason in the ``*_reason`` field beside it (null when the value is there)."""
        d = self.drift
        joint = self.joint or JointScores()
        out: dict[str, Any] = {
            "n_matched": self.n_matched,
            "scale_per_window": [] if d is None else d.to_dict()["scale"],
        }
        out.update(joint.to_json())
        reason = self.windowed_reason()
        out.update(
            scale_drift_reason=joint.drift_reason(),
            return_outbound_scale_ratio_reason=joint.ratio_reason(),
            scale_drift_windowed_pct_per_100m=None if d is None else finite_or_none(d.drift_pct_per_100m),
            scale_drift_windowed_reason=reason,
            scale_ratio_last_first=None if d is None else finite_or_none(d.ratio_last_first),
            scale_ratio_last_first_reason=reason,
            ape_sim3=self.ape_sim3.to_dict(),
            gps_error_floor_m=self.gps_error_floor_m,
        )
        return out


@dataclass(frozen=True)
class JointScores:
    """Joint scale drift and, for an out-and-back track, the return/outbound scale ratio (None = not computable,
    or no return leg; ``notes`` say why)."""

    drift: JointScaleDrift | None = None
    legs: LegScaleRatio | None = None
    turn: Turn | None = None
    notes: tuple[str, ...] = ()

    def _note(self, head: str) -> str | None:
        return next((n.removeprefix(head) for n in self.notes if n.startswith(head)), None)

    def drift_reason(self) -> str | None:
        """Why the joint drift could not be computed (from ``notes``); None when it was."""
        return None if self.drift is not None else self._note("joint scale drift: ") or "not computed"

    def ratio_reason(self) -> str | None:
        """Why there is no return/outbound ratio: its failure, a drift that failed first, or no turn found."""
        if self.legs is not None:
            return None
        covered = self._note("joint scale drift: the estimate covers")
        if covered is not None and self.turn is None:
            return "the estimate covers" + covered
        failed = self._note("return/outbound scale ratio: ")
        return failed or "no turn found: the track is not out-and-back"

    def to_json(self) -> dict[str, Any]:
        d, g = self.drift, self.legs
        return {
            "scale_drift_pct_per_100m": None if d is None else d.drift_pct_per_100m,
            "scale_drift_ci95_pct_per_100m": None if d is None else list(d.ci95_pct_per_100m),
            "scale_drift_method": None if d is None else d.method,
            "scale_drift_n_effective": None if d is None else d.n_effective,
            "return_outbound_scale_ratio": None if g is None else g.ratio,
            "return_outbound_scale_ratio_ci95": None if g is None else list(g.ci95),
        }


def joint_scale_scores(
    ref_timestamps_s: np.ndarray,
    ref_positions: np.ndarray,
    est: Trajectory,
    *,
    weights: np.ndarray | None = None,
    t_offset: float = 0.0,
    max_gap_s: float | None = None,
    horizontal_rotation: np.ndarray | None = None,
    cover_smooth_s: float = GT_COVER_SMOOTH_S,
) -> JointScores:
    """Joint scale drift of ``est`` (world-from-camera; ``t_offset`` s added to its times) against reference
    positions (GPS ENU fixes or ground truth; (n,3) metres at (n,) s), and the return/outbound scale ratio when the
    reference part covered by the estimate is out-and-back (:func:`~harness.traj.out_and_back.find_turn`).
    ``horizontal_rotation`` (3,3): score east/north only, the estimate first rotated by it (the tilt of a global
    Sim(3)); the distance travelled stays 3-D. Never raises: failures become notes."""
    t_ref = np.asarray(ref_timestamps_s, dtype=np.float64)
    p_ref = np.asarray(ref_positions, dtype=np.float64)
    t_est, first = np.unique(est.timestamps_s + t_offset, return_index=True)
    p_est = est.positions[first]
    u = smoothed_path_distance(p_est, t_est, 1.0)
    if horizontal_rotation is not None:
        p_est = (p_est @ np.asarray(horizontal_rotation).T)[:, :2]
        p_ref = p_ref[:, :2]
    kw: dict[str, Any] = dict(weights=weights, est_distance=u, max_gap_s=max_gap_s)
    notes: list[str] = []
    drift = legs = turn = None
    inside = (t_ref >= t_est[0]) & (t_ref <= t_est[-1])
    covered = covered_distance(t_ref, p_ref, t_est[0], t_est[-1], cover_smooth_s)
    if covered < MIN_DRIFT_DISTANCE_M:
        notes.append(f"joint scale drift: the estimate covers {covered:.1f} m of the reference, fewer than the "
                     f"{MIN_DRIFT_DISTANCE_M:g} m a drift per 100 m needs")
        return JointScores(None, None, None, tuple(notes))
    try:
        drift = joint_scale_drift(t_ref, p_ref, t_est, p_est, **kw)
    except TrajectoryError as exc:
        notes.append(f"joint scale drift: {exc.format(hint=False)}")
    if inside.sum() >= 10:
        turn = find_turn(t_ref[inside], p_ref[inside])
    if turn is not None:
        try:
            legs = return_outbound_ratio(t_ref, p_ref, t_est, p_est, turn.time_s, **kw)
        except TrajectoryError as exc:
            notes.append(f"return/outbound scale ratio: {exc.format(hint=False)}")
    return JointScores(drift, legs, turn, tuple(notes))


def gps_reference(
    fixes: GpsFixes, *, max_accuracy_m: float | None = None, source: str = "GPS"
) -> tuple[Trajectory, np.ndarray, int]:
    """Fixes -> a position-only ENU Trajectory (about the first fix) with outliers removed; returns it, the kept
    fixes' accuracies and the number rejected."""
    fixes.validate(source)
    enu, _ = to_enu(fixes)
    keep = reject_outliers(enu, fixes.timestamps_s, fixes.horizontal_accuracy_m, max_accuracy_m=max_accuracy_m)
    if keep.sum() < 2:
        n, n_kept = len(keep), int(keep.sum())
        if n_kept == n:
            raise TrajectoryError(f"has {n} GPS fix{'' if n == 1 else 'es'}", file=source,
                                  expected="at least 2 fixes to score against")  # fmt: skip
        limit = f"reported accuracy worse than {max_accuracy_m:g} m or " if max_accuracy_m is not None else ""
        raise TrajectoryError(f"only {n_kept} of {n} GPS fixes left after outlier rejection ({n - n_kept} rejected "
                              f"for {limit}a jump away from their neighbours)", file=source,
                              expected="at least 2 fixes that agree with their neighbours")  # fmt: skip
    return (Trajectory.from_positions(fixes.timestamps_s[keep], enu[keep]),
            np.asarray(fixes.horizontal_accuracy_m)[keep], int((~keep).sum()))


def _horizontal_refine(ref_xyz: np.ndarray, est_xyz: np.ndarray, w: np.ndarray | None, tf: Sim3) -> Sim3:
    """Refine a 3-D Sim(3) by a 2-D similarity on east/north (GPS altitude is too noisy to score)."""
    moved = tf.apply_points(est_xyz)
    r2, t2, s2 = umeyama(moved[:, :2], ref_xyz[:, :2], True, w)
    r3 = np.eye(3)
    r3[:2, :2] = r2
    t3 = np.array([t2[0], t2[1], 0.0])
    return Sim3(r3 @ tf.rotation, s2 * (r3 @ tf.translation) + t3, s2 * tf.scale)


def evaluate_gps(
    gps_fixes: GpsFixes,
    est: Trajectory,
    window_m: float = 50.0,
    horizontal: bool = False,
    *,
    stride_m: float | None = None,
    t_offset: float = 0.0,
    max_gap_s: float = 2.0,
    smooth_s: float = 5.0,
    weighted: bool = True,
    max_accuracy_m: float | None = None,
    gps_name: str = "GPS",
    est_name: str = "estimate",
) -> GpsEvaluation:
    """Score ``est`` (world-from-camera, seconds) against GPS fixes.

    The GPS ENU track is interpolated linearly at the estimate's times (+ ``t_offset`` s), skipping times outside it
    or in gaps longer than ``max_gap_s``; a global Sim(3) (weighted by 1/sigma^2 when ``weighted``) gives the ATE;
    ``horizontal`` refines the alignment and scores on east/north only. ``joint``: the scale drift fitted on all
    fixes at once with its 95 % interval, and the return/outbound scale ratio of an out-and-back track
    (:func:`joint_scale_scores`; the fixes weighted by 1/sigma^2 too). Windows of ``window_m`` metres of GPS path
    (stride ``stride_m``, default half a window; distance measured on the GPS track smoothed over ``smooth_s``
    seconds) give the scale per window and the windowed drift (% per 100 m).
    """
    est.validate(est_name, allow_duplicates=True)
    ref_traj, acc, n_rej = gps_reference(gps_fixes, max_accuracy_m=max_accuracy_m, source=gps_name)
    if len(ref_traj) < 2:
        raise TrajectoryError("needs at least 2 GPS fixes", file=gps_name)
    t_query = est.timestamps_s + t_offset
    sampled, ok = interpolate(ref_traj, t_query, max_gap_s=max_gap_s)
    if ok.sum() < MIN_MATCHED:
        raise TrajectoryError(
            f"only {int(ok.sum())} estimate poses fall inside the GPS track ({ref_traj.timestamps_s[0]:.3f}.."
            f"{ref_traj.timestamps_s[-1]:.3f} s, gaps <= {max_gap_s} s); at least {MIN_MATCHED} are needed",
            file=est_name, hint="check both use the same clock, or pass --t-offset",
        )
    ref_xyz = sampled.positions
    est_xyz = est.positions[ok]
    acc_i = (np.interp(sampled.timestamps_s, ref_traj.timestamps_s, np.where(np.isfinite(acc), acc, np.nan))
             if np.isfinite(acc).any() else np.full(len(ref_xyz), np.nan))
    w = accuracy_weights(acc_i) if weighted else None
    r, t, s = umeyama(est_xyz, ref_xyz, True, w)
    tf = Sim3(r, t, s)
    if horizontal:
        tf = _horizontal_refine(ref_xyz, est_xyz, w, tf)
        err = np.linalg.norm(tf.apply_points(est_xyz)[:, :2] - ref_xyz[:, :2], axis=1)
    else:
        err = np.linalg.norm(tf.apply_points(est_xyz) - ref_xyz, axis=1)
    floor = float(np.sqrt(np.nanmean(acc_i ** 2))) if np.isfinite(acc_i).any() else None
    drift: ScaleDrift | None = None
    note, note_field = "", None
    try:
        if horizontal:
            rotated = est_xyz @ tf.rotation.T
            dist = smoothed_path_distance(ref_xyz[:, :2], sampled.timestamps_s, smooth_s)
            drift = scale_drift(ref_xyz[:, :2], rotated[:, :2], window_m, stride_m, w, distance_m=dist)
        else:
            dist = smoothed_path_distance(ref_xyz, sampled.timestamps_s, smooth_s)
            drift = scale_drift(ref_xyz, est_xyz, window_m, stride_m, w, distance_m=dist)
    except TrajectoryError as exc:
        note, note_field = exc.message, exc.field
        log.info("no scale drift: %s", exc)
    joint = joint_scale_scores(
        ref_traj.timestamps_s, ref_traj.positions, est, weights=accuracy_weights(acc) if weighted else None,
        t_offset=t_offset, max_gap_s=max_gap_s, horizontal_rotation=tf.rotation if horizontal else None,
        cover_smooth_s=GPS_COVER_SMOOTH_S)
    for n in joint.notes:
        log.info("%s", n)
    return GpsEvaluation(len(gps_fixes), n_rej, int(ok.sum()), horizontal, tf, stats(err), floor, drift, note,
                         joint, note_field)


def evaluate_scale_drift(
    ref: Trajectory, est: Trajectory, window_m: float = 50.0, stride_m: float | None = None,
    t_max_diff: float = 0.01, t_offset: float = 0.0,
) -> ScaleDrift:
    """Scale per window and drift of ``est`` against a 6-DoF reference (associated as in evo)."""
    r, e = match(ref, est, t_max_diff, t_offset)
    return scale_drift(r.positions, e.positions, window_m, stride_m)


def finite_or_none(x: float | None) -> float | None:
    """``x`` as a float, None when it is None, NaN or infinite (JSON has no NaN)."""
    return None if x is None or not np.isfinite(x) else float(x)
