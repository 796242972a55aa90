"""Correctness of tracked frames (``correct_fraction``, status ``diverged``) and the rule that a short path gets no
headline scale drift, on generated walks with known errors."""

from __future__ import annotations

import numpy as np
import pytest

from harness.run.contract import ExecOutcome, RunStatus
from harness.run.status import classify
from harness.traj.correct import CORRECT_REL, GT_FLOOR_M
from harness.traj.run_score import score_run
from harness.types.trajectory import Trajectory
from tests._scale_drift_fixtures import constant_drift, drifting_estimate, gps_fixes, walk


def _score(ref: Trajectory, est: Trajectory, gps=None, segment=None):  # type: ignore[no-untyped-def]
    return score_run(est.timestamps_s, None, None, segment, est.positions, est.quat_xyzw, ground_truth=ref, gps=gps)


def _wrong_by(ref: Trajectory, fraction_of_path: float, seed: int = 3) -> Trajectory:
    """An estimate with the reference's timestamps whose positions wander off by about ``fraction_of_path`` of the
    path length (a smooth random walk no similarity transform can remove), in an arbitrary frame and scale."""
    rng = np.random.default_rng(seed)
    length = float(ref.distances_m()[-1])
    wander = np.cumsum(rng.normal(0, 1, (len(ref), 3)), axis=0)
    wander -= np.linspace(0, 1, len(ref))[:, None] * wander[-1]  # ends where it began: no similarity absorbs it
    wander *= fraction_of_path * length / np.sqrt((wander**2).sum(axis=1).mean())
    est = drifting_estimate(ref, constant_drift(0.0), noise_m=0.0)
    return Trajectory(est.timestamps_s, est.positions + wander / 0.37, est.quat_xyzw)


@pytest.mark.parametrize("length_m", [10.0, 600.0])
def test_a_right_estimate_is_correct_and_the_bound_scales_with_the_path(length_m: float) -> None:
    ref = walk(length_m, rate_hz=5.0)
    est = drifting_estimate(ref, constant_drift(1.0), noise_m=0.01)
    s = _score(ref, est)
    c = s.correctness
    assert c is not None and c.reference == "ground_truth"
    assert c.correct_fraction > 0.99 and c.correct_of_tracked is not None and c.correct_of_tracked > 0.99
    (bound,) = c.bounds_m
    # about 0.5 m on the 10 m clip, 30 m on the 600 m trail (the path measured on the reference smoothed over 1 s)
    assert bound == pytest.approx(CORRECT_REL * length_m, rel=0.12)
    m = s.to_metrics()
    assert m["correct_fraction"] == pytest.approx(c.correct_fraction) and m["correct_reference"] == "ground_truth"


def test_an_estimate_a_tenth_of_the_path_off_is_not_correct_and_the_run_has_diverged() -> None:
    ref = walk(10.5, rate_hz=15.0)  # the synthetic trail's length; LSD-SLAM's estimate was about 15 % of it off
    est = _wrong_by(ref, 0.15)
    s = _score(ref, est)
    assert s.tracking.tracked_fraction == 1.0
    c = s.correctness
    assert c is not None and c.correct_fraction < 0.5
    outcome = ExecOutcome(0, None, False, False, 1.0, None, None, None)  # type: ignore[arg-type]
    status, why = classify(outcome, None, s.tracking.n_tracked, s.tracking.n_frames, 0.5, c.correct_of_tracked)
    assert status is RunStatus.diverged and "within the correctness bound" in (why or "")
    # the same wander at 1 % of the path is within the bound: ok
    s_ok = _score(ref, _wrong_by(ref, 0.01))
    assert s_ok.correctness is not None and s_ok.correctness.correct_fraction > 0.9
    status, _ = classify(outcome, None, s_ok.tracking.n_tracked, s_ok.tracking.n_frames, 0.5,
                         s_ok.correctness.correct_of_tracked)  # fmt: skip
    assert status is RunStatus.ok


def test_untracked_and_unaligned_frames_are_never_correct() -> None:
    ref = walk(20.0, rate_hz=10.0)
    est = drifting_estimate(ref, constant_drift(0.0), noise_m=0.005)
    p = est.positions.copy()
    p[50:100] = np.nan  # not tracked
    segment = np.zeros(len(ref), dtype=np.int64)
    segment[150:152] = 1  # a two-frame map: too short to align, so it cannot be checked
    segment[152:] = 2
    s = score_run(est.timestamps_s, None, None, segment, p, est.quat_xyzw, ground_truth=ref)
    c = s.correctness
    assert c is not None
    assert not c.correct[50:100].any() and not c.correct[150:152].any()
    assert c.n_correct == len(ref) - 50 - 2
    assert c.n_tracked == len(ref) - 50 and len(c.bounds_m) == 2


def test_a_very_short_segment_is_judged_against_the_floor() -> None:
    ref = walk(0.8, rate_hz=10.0, speed_m_s=0.1)  # 80 cm: 5 % would be 4 cm, the floor is 5 cm
    est = drifting_estimate(ref, constant_drift(0.0), noise_m=0.002)
    c = _score(ref, est).correctness
    assert c is not None and c.bounds_m == (GT_FLOOR_M,) and c.correct_fraction > 0.99


def test_against_gps_the_bound_includes_the_receivers_error() -> None:
    ref = walk(200.0, rate_hz=5.0)
    gps = gps_fixes(ref, sigma_m=3.0, correlation_s=20.0, rate_hz=1.0)
    good = drifting_estimate(ref, constant_drift(2.0), noise_m=0.02)
    s = score_run(good.timestamps_s, None, None, None, good.positions, good.quat_xyzw, gps=gps)
    c = s.correctness
    assert c is not None and c.reference == "gps"
    assert c.floor_m == pytest.approx(3 * 3.0, rel=0.35)  # three times the fixes' reported 1-sigma error
    assert c.correct_fraction > 0.9  # the GPS's own 3 m error does not count against the system
    bad = _wrong_by(ref, 0.3)
    c_bad = score_run(bad.timestamps_s, None, None, None, bad.positions, bad.quat_xyzw, gps=gps).correctness
    assert c_bad is not None and c_bad.correct_fraction < 0.5
    # with ground truth as well, ground truth judges
    assert _score(ref, good, gps=gps).correctness.reference == "ground_truth"  # type: ignore[union-attr]


def test_no_headline_scale_drift_from_a_path_under_20_m_even_against_noisy_gps() -> None:
    ref = walk(10.5, rate_hz=15.0)
    gps = gps_fixes(ref, sigma_m=3.0, correlation_s=15.0, rate_hz=2.0)
    est = drifting_estimate(ref, constant_drift(5.0), noise_m=0.005)
    s = _score(ref, est, gps=gps)
    m = s.to_metrics()
    assert m["scale_drift_pct_per_100m"] is None and m["scale_drift_ci95_pct_per_100m"] is None
    assert m["scale_drift_windowed_pct_per_100m"] is None
    assert m["scale_drift_gt_pct_per_100m"] is None and m["scale_drift_gps_pct_per_100m"] is None
    assert any("fewer than the 20 m" in n for n in s.notes)


def test_scale_drift_is_reported_against_ground_truth_and_gps_each_with_its_interval() -> None:
    ref = walk(300.0, rate_hz=5.0)
    gps = gps_fixes(ref, sigma_m=2.0, correlation_s=20.0, rate_hz=1.0)
    est = drifting_estimate(ref, constant_drift(8.0), noise_m=0.02)
    score = _score(ref, est, gps=gps)
    m = score.to_metrics()
    gt, gt_ci = m["scale_drift_gt_pct_per_100m"], m["scale_drift_gt_ci95_pct_per_100m"]
    gp, gp_ci = m["scale_drift_gps_pct_per_100m"], m["scale_drift_gps_ci95_pct_per_100m"]
    assert gt == pytest.approx(8.0, abs=1.0) and gt_ci[0] < gt < gt_ci[1]
    assert gp is not None and gp_ci[0] < gp < gp_ci[1]
    assert gt_ci[1] - gt_ci[0] < gp_ci[1] - gp_ci[0]  # the exact reference pins the drift down more tightly
    assert m["scale_drift_pct_per_100m"] == pytest.approx(gp) and score.scale_drift_source == "gps"
