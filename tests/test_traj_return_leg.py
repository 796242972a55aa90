"""The return/outbound ratio and the scale drift of harness.traj.return_leg on a generated out-and-back walk with a
known scale change at the turn, against ground truth and against simulated GPS of known noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _scale_drift_fixtures import EST_SCALE, constant_drift, drifting_estimate, gps_fixes, walk

from harness.traj.api import gps_reference
from harness.traj.gps import accuracy_weights
from harness.traj.out_and_back import find_turn
from harness.traj.return_leg import CANNOT_TELL, MEASURED, drift_cannot_tell, drift_measure, leg_ratio
from harness.traj.scale_drift import path_distance

TRUE_RATIO = 0.8  # the estimate's return leg is 20 % shorter than its outbound leg


@pytest.fixture(scope="module")
def out_and_back():
    """A 100 m out and 100 m back trail at 1 m/s, its turn found in the ground truth, and an estimate whose scale
    changes by 1 / TRUE_RATIO at the turn."""
    gt = walk(200.0, return_leg=True, seed=3)
    turn = find_turn(gt.timestamps_s, gt.positions)
    assert turn is not None
    d_turn = float(np.interp(turn.time_s, gt.timestamps_s, path_distance(gt.positions)))
    est = drifting_estimate(gt, lambda d: np.where(np.asarray(d) < d_turn, EST_SCALE, EST_SCALE / TRUE_RATIO),
                            noise_m=0.02, seed=2)
    return gt, turn, est


def _gps(gt, sigma_m: float, seed: int):
    track, acc, _ = gps_reference(gps_fixes(gt, sigma_m, 20.0, seed=seed))
    return track.timestamps_s, track.positions, accuracy_weights(acc)


def test_ratio_against_ground_truth_recovers_the_known_change(out_and_back) -> None:
    gt, turn, est = out_and_back
    r = leg_ratio(gt.timestamps_s, gt.positions, est.timestamps_s, est.positions, turn.time_s, "ground_truth",
                  path=(gt.timestamps_s, gt.positions))
    assert r.status == MEASURED, r.reason
    assert r.ci_low <= TRUE_RATIO <= r.ci_high
    assert r.ratio == pytest.approx(TRUE_RATIO, abs=0.002)
    assert r.ci_high - r.ci_low < 0.01  # ground truth: only the 2 cm position noise is left
    assert 95 < r.outbound_m < 110 and 95 < r.return_m < 110  # 100 m each way (the raw path sways a little)


def test_ratio_against_gps_recovers_it_with_a_wider_interval(out_and_back) -> None:
    gt, turn, est = out_and_back
    hits = 0
    for seed in range(5):
        t, p, w = _gps(gt, 1.0, seed)
        r = leg_ratio(t, p, est.timestamps_s, est.positions, turn.time_s, "gps", weights=w,
                      path=(gt.timestamps_s, gt.positions), gps_error_m=1.0)
        assert r.status == MEASURED, r.reason
        assert abs(r.ratio - TRUE_RATIO) < 0.1 and r.ci_high - r.ci_low < 0.3
        hits += r.ci_low <= TRUE_RATIO <= r.ci_high
    assert hits >= 4  # a 95 % interval holds the truth on most seeds


def test_poor_gps_or_one_leg_cannot_tell(out_and_back) -> None:
    gt, turn, est = out_and_back
    t, p, w = _gps(gt, 12.0, 0)
    r = leg_ratio(t, p, est.timestamps_s, est.positions, turn.time_s, "gps", weights=w,
                  path=(gt.timestamps_s, gt.positions), gps_error_m=12.0)
    assert r.status == CANNOT_TELL and "GPS error" in r.reason and math.isnan(r.ratio)
    out = est.timestamps_s < turn.time_s + 5.0  # lost just after the turn
    r = leg_ratio(gt.timestamps_s, gt.positions, est.timestamps_s[out], est.positions[out], turn.time_s,
                  "ground_truth", path=(gt.timestamps_s, gt.positions))
    assert r.status == CANNOT_TELL and "return leg" in r.reason
    r = leg_ratio(gt.timestamps_s, gt.positions, est.timestamps_s[:200], est.positions[:200], turn.time_s,
                  "ground_truth", path=(gt.timestamps_s, gt.positions))
    assert r.status == CANNOT_TELL and "one leg only" in r.reason and r.return_m == 0.0
    back = est.timestamps_s > turn.time_s + 20.0  # found again on the return leg only
    r = leg_ratio(gt.timestamps_s, gt.positions, est.timestamps_s[back], est.positions[back], turn.time_s,
                  "ground_truth", path=(gt.timestamps_s, gt.positions))
    assert r.status == CANNOT_TELL and r.outbound_m == 0.0 and 70 < r.return_m < 85


def test_drift_against_ground_truth_and_gps_and_the_cannot_tell_rule() -> None:
    gt = walk(200.0, return_leg=True, seed=3)
    est = drifting_estimate(gt, constant_drift(-10.0), seed=4)
    d = drift_measure(gt.timestamps_s, gt.positions, est.timestamps_s, est.positions, "ground_truth", path_m=200.0)
    # the estimate's path length is read on 1 s block means (0.4 % shorter than the swaying raw path): a bias of
    # 0.04 %/100 m that the tight ground-truth interval does not hold
    assert d.status == MEASURED and d.drift_pct_per_100m == pytest.approx(-10.0, abs=0.1) and d.ci_high - d.ci_low < 0.1
    t, p, w = _gps(gt, 1.0, 1)
    g = drift_measure(t, p, est.timestamps_s, est.positions, "gps", weights=w, path_m=200.0)
    assert g.status == MEASURED and g.ci_low <= -10.0 <= g.ci_high and g.ci_high - g.ci_low < 10
    short = drift_measure(gt.timestamps_s, gt.positions, est.timestamps_s, est.positions, "gps", path_m=12.0)
    assert short.status == CANNOT_TELL and "shorter" in short.reason
    assert drift_cannot_tell((-99.99, 2.6e7)).startswith("the interval spans")
    assert "both 0 and +50" in drift_cannot_tell((-20.0, 60.0))
    assert drift_cannot_tell((-12.0, -8.0)) == "" and drift_cannot_tell((-5.0, 30.0)) == ""


def test_the_docs_name_the_rule_as_the_code_has_it() -> None:
    from pathlib import Path

    from harness.traj import return_leg

    docs = Path(__file__).resolve().parents[1] / "docs"
    method = (docs / "experiments.md").read_text()
    for name in ("MIN_LEG_COVER", "MIN_LEG_POINTS", "MIN_EXTENT_OVER_GPS_ERROR", "MAX_DRIFT_WIDTH_PCT", "DRIFT_TELL_PCT"):
        assert f"`{name}`" in method and hasattr(return_leg, name), name
    assert f"the\n  {return_leg.MIN_DRIFT_DISTANCE_M:g} m a rate per 100 m needs" in method
    gate = f"an\n  outbound extent at least {return_leg.MIN_EXTENT_OVER_GPS_ERROR:g} times the GPS error"
    assert gate in (docs / "evaluation.md").read_text()
