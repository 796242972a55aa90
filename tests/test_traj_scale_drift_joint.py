"""Joint scale drift against GPS (all fixes at once), its interval, out-and-back detection and the return/outbound
scale ratio, on generated walks with the synthetic forest's Gauss-Markov GPS error."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _scale_drift_fixtures import EST_SCALE, constant_drift, drifting_estimate, gps_fixes, walk

from harness.errors import TrajectoryError
from harness.traj.api import evaluate_gps, gps_reference
from harness.traj.out_and_back import find_turn
from harness.traj.run_score import score_run
from harness.traj.scale_drift import path_distance
from harness.traj.scale_drift_joint import (
    _prepare,
    _Problem,
    autocorrelation_time,
    fit_joint,
    joint_scale_drift,
    return_outbound_ratio,
)

DRIFT = -1.87
# bench_scale_drift.py, out_3m (600 m out, 1 Hz, 3 m Gauss-Markov error, 20 s): joint std 0.35 %/100 m over 30
# seeds, at the Cramer-Rao bound (0.36); the mean of 5 seeds has std 0.35 / sqrt(5) = 0.16; 3 of those is 0.47
MEAN_OF_5_TOL = 0.47


def _noise_free(ref, rate_hz: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(ref.timestamps_s[0], ref.timestamps_s[-1], 1.0 / rate_hz)
    return t, np.column_stack([np.interp(t, ref.timestamps_s, ref.positions[:, k]) for k in range(3)])


@pytest.fixture(scope="module")
def out_walk():
    return walk(600.0, return_leg=False, seed=0)


@pytest.fixture(scope="module")
def back_walk():
    return walk(600.0, return_leg=True, seed=0)


def test_noise_free_fixes_give_the_drift_exactly(out_walk) -> None:
    est = drifting_estimate(out_walk, constant_drift(DRIFT), noise_m=0.0)
    t, g = _noise_free(out_walk)
    d = joint_scale_drift(t, g, est.timestamps_s, est.positions)
    # the distance is measured on 1 s block means, 0.5 % shorter than the raw path with the camera's sub-second sway
    # that the fixture's drift counts; with the raw path length the fit is exact
    assert d.drift_pct_per_100m == pytest.approx(DRIFT, rel=0.005)
    exact = joint_scale_drift(t, g, est.timestamps_s, est.positions, est_distance=path_distance(est.positions))
    assert exact.drift_pct_per_100m == pytest.approx(DRIFT, abs=1e-6)
    assert d.scale_start == pytest.approx(EST_SCALE, rel=1e-3)
    assert d.ci95_pct_per_100m[0] <= d.drift_pct_per_100m <= d.ci95_pct_per_100m[1]
    assert d.ci95_pct_per_100m[1] - d.ci95_pct_per_100m[0] < 0.01


def test_analytic_jacobian_matches_central_differences(back_walk) -> None:
    est = drifting_estimate(back_walk, constant_drift(DRIFT))
    t, g = _noise_free(back_walk)
    for m in (3, 2):
        prob, _, _ = _prepare(t, g[:, :m], est.timestamps_s, est.positions[:, :m], None, None, None, 1.0)
        prob = _Problem(prob.steps, prob.u_mid, prob.step_of_fix, prob.frac, prob.fixes, prob.sqrt_w, np.eye(m))
        x = np.concatenate((np.full(3 if m == 3 else 1, 0.3), np.ones(m), [np.log(0.4), -0.02]))
        for model in ("drift", "legs"):
            jac = prob.jacobian(x, model, 150.0)
            num = np.column_stack([
                (prob.residuals(x + h, model, 150.0) - prob.residuals(x - h, model, 150.0)) / (2 * 1e-6)
                for h in np.eye(len(x)) * 1e-6])
            assert np.abs(jac - num).max() < 1e-6 * np.abs(num).max()


def test_autocorrelation_time_of_ar1_with_dropouts() -> None:
    rng = np.random.default_rng(0)
    n, phi = 20000, 0.9
    e = np.zeros((n, 2))
    drive = rng.normal(size=(n, 2))
    for i in range(1, n):
        e[i] = phi * e[i - 1] + drive[i]
    t = np.arange(n, dtype=float)
    keep = rng.random(n) > 0.1
    expected = (1 + phi) / (1 - phi)  # 19
    assert autocorrelation_time(t, e) == pytest.approx(expected, rel=0.15)
    assert autocorrelation_time(t[keep], e[keep]) == pytest.approx(expected, rel=0.15)
    assert autocorrelation_time(t, drive) == pytest.approx(1.0, abs=0.1)


def test_joint_on_3m_correlated_gps_lands_near_the_truth(out_walk) -> None:
    """600 m out, 1 Hz GPS with 3 m Gauss-Markov error (20 s): five noise seeds, through evaluate_gps."""
    est = drifting_estimate(out_walk, constant_drift(DRIFT), seed=7)
    errs, covered = [], 0
    for seed in range(5):
        res = evaluate_gps(gps_fixes(out_walk, 3.0, 20.0, seed=seed), est)
        d = res.joint.drift
        assert d is not None and d.method == "joint" and d.n_effective < 0.2 * d.n_fixes  # correlation seen
        errs.append(d.drift_pct_per_100m - DRIFT)
        covered += d.ci95_pct_per_100m[0] <= DRIFT <= d.ci95_pct_per_100m[1]
        assert res.joint.legs is None and res.joint.turn is None  # out only: no return leg
    assert abs(np.mean(errs)) < MEAN_OF_5_TOL
    assert covered >= 4


def test_zero_drift_interval_contains_zero(out_walk) -> None:
    est = drifting_estimate(out_walk, constant_drift(0.0), seed=3)
    res = evaluate_gps(gps_fixes(out_walk, 3.0, 20.0, seed=11), est)
    lo, hi = res.joint.drift.ci95_pct_per_100m
    assert lo < 0.0 < hi
    assert hi - lo < 3.0  # an interval, not everything


def test_turn_found_only_for_out_and_back(out_walk, back_walk) -> None:
    fixes = gps_fixes(back_walk, 3.0, 20.0, seed=0)
    ref, _, _ = gps_reference(fixes)
    turn = find_turn(ref.timestamps_s, ref.positions)
    assert turn is not None
    assert turn.path_distance_m == pytest.approx(0.5 * turn.path_length_m, rel=0.05)
    true_turn_t = back_walk.timestamps_s[np.argmax(np.linalg.norm(back_walk.positions[:, :2]
                                                                  - back_walk.positions[0, :2], axis=1))]
    assert abs(turn.time_s - true_turn_t) < 15.0
    out_ref, _, _ = gps_reference(gps_fixes(out_walk, 3.0, 20.0, seed=0))
    assert find_turn(out_ref.timestamps_s, out_ref.positions) is None
    # a closed loop comes back to the start along another path: not out-and-back
    a = np.linspace(0, 2 * np.pi, 600)
    loop = 100.0 * np.column_stack((np.cos(a) - 1.0, np.sin(a)))
    assert find_turn(np.arange(600.0), loop) is None


def test_return_leg_shorter_gives_ratio_below_one(back_walk) -> None:
    """No drift; the estimate's return leg is shorter (scale est -> metres x1.04 after the turn): the length ratio
    is 1 / 1.04, in the CLI's JSON as in a run's metrics."""
    d_turn = 0.5 * back_walk.path_length_m()
    est = drifting_estimate(back_walk, lambda d: EST_SCALE * np.where(d >= d_turn, 1.04, 1.0), seed=5)
    res = evaluate_gps(gps_fixes(back_walk, 1.0, 20.0, seed=2), est)
    legs = res.joint.legs
    assert legs is not None
    assert legs.ci95[0] <= 1 / 1.04 <= legs.ci95[1]
    assert legs.ci95[1] < 1.0
    assert legs.ratio == pytest.approx(1 / 1.04, abs=0.01)
    out = res.to_json()
    assert out["return_outbound_scale_ratio"] == pytest.approx(legs.ratio)
    assert out["return_outbound_scale_ratio_ci95"] == list(legs.ci95)


def test_ratio_and_errors_of_the_maths_api(back_walk) -> None:
    est = drifting_estimate(back_walk, constant_drift(DRIFT), noise_m=0.0)
    t, g = _noise_free(back_walk)
    with pytest.raises(TrajectoryError, match="turning point"):
        fit_joint(t, g, est.timestamps_s, est.positions, "legs")
    with pytest.raises(TrajectoryError, match="outside the estimate"):
        return_outbound_ratio(t, g, est.timestamps_s, est.positions, turn_time_s=t[-1] + 100.0)
    with pytest.raises(TrajectoryError, match=">= 10 GPS fixes"):
        joint_scale_drift(t[:5], g[:5], est.timestamps_s, est.positions)
    with pytest.raises(TrajectoryError, match="--t-offset"):
        joint_scale_drift(t + 1e5, g, est.timestamps_s, est.positions)
    # steady drift: the legs' scales differ by about exp(kappa * leg / 100), leg = 300 m
    r = return_outbound_ratio(t, g, est.timestamps_s, est.positions, turn_time_s=float(np.median(t)))
    assert r.ratio == pytest.approx((1 + DRIFT / 100) ** -3, abs=0.02)


def test_eval_gps_json_and_table(tmp_path: Path, back_walk) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app
    from harness.formats.gps_csv import write_gps_csv
    from harness.formats.tum import write_tum

    est = drifting_estimate(back_walk, constant_drift(DRIFT), seed=9)
    write_gps_csv(tmp_path / "gps.csv", gps_fixes(back_walk, 3.0, 20.0, seed=4))
    write_tum(tmp_path / "est.tum", est)
    args = ["eval", "gps", str(tmp_path / "gps.csv"), str(tmp_path / "est.tum")]
    res = CliRunner().invoke(app, [*args, "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["scale_drift_method"] == "joint"
    lo, hi = d["scale_drift_ci95_pct_per_100m"]
    assert lo < d["scale_drift_pct_per_100m"] < hi
    assert d["scale_drift_pct_per_100m"] == pytest.approx(DRIFT, abs=1.0)
    assert isinstance(d["scale_drift_windowed_pct_per_100m"], float) and d["scale_per_window"]
    assert d["scale_drift_windowed_pct_per_100m"] != d["scale_drift_pct_per_100m"]
    lo, hi = d["return_outbound_scale_ratio_ci95"]
    assert lo < d["return_outbound_scale_ratio"] < hi
    table = CliRunner().invoke(app, args)
    assert table.exit_code == 0, table.output
    assert "windowed scale drift" in table.stdout and "joint fit of" in table.stdout
    assert "return/outbound scale ratio" in table.stdout


def test_score_run_metrics_carry_joint_and_windowed(back_walk) -> None:
    from harness.run.schema import RunMetrics

    est = drifting_estimate(back_walk, constant_drift(DRIFT), seed=9)
    s = score_run(est.timestamps_s, None, None, None, est.positions, est.quat_xyzw,
                  gps=gps_fixes(back_walk, 3.0, 20.0, seed=4))
    m = s.to_metrics()
    assert m["scale_drift_method"] == "joint" and s.scale_drift_source == "gps"
    lo, hi = m["scale_drift_ci95_pct_per_100m"]
    assert lo < m["scale_drift_pct_per_100m"] < hi
    assert m["scale_drift_windowed_pct_per_100m"] is not None
    # without ground truth the ratio is against GPS only (the turn found in the GPS track)
    assert m["return_outbound_scale_ratio"] is None
    assert m["return_outbound_scale_ratio_gps"] is not None and len(m["return_outbound_scale_ratio_gps_ci95"]) == 2
    keys = ("scale_drift_pct_per_100m", "scale_drift_ci95_pct_per_100m", "scale_drift_method",
            "scale_drift_windowed_pct_per_100m", "return_outbound_scale_ratio", "return_outbound_scale_ratio_ci95",
            "return_outbound_scale_ratio_gps", "return_outbound_scale_ratio_gps_ci95")
    metrics = RunMetrics(status="ok", n_frames=1, n_tracked=1, tracked_fraction=1.0, n_losses=0,
                         longest_tracked_run=1, longest_tracked_fraction=1.0, n_reinits=0, n_relocalisations=0,
                         n_segments=1, runtime_s=1.0, **{k: m[k] for k in keys})
    assert metrics.model_dump(mode="json")["scale_drift_ci95_pct_per_100m"] == [lo, hi]
    # against 6-DoF ground truth (no GPS) the headline is joint too, and exact without noise
    exact = drifting_estimate(back_walk, constant_drift(DRIFT), noise_m=0.0)
    g = score_run(exact.timestamps_s, None, None, None, exact.positions, exact.quat_xyzw, ground_truth=back_walk)
    assert g.scale_drift_source == "ground_truth" and g.scale_drift_method == "joint"
    assert g.scale_drift_pct_per_100m == pytest.approx(DRIFT, abs=0.01)
    # the return leg's length over the outbound's (1 / the legs model's rho): a steady drift over 300 m legs
    assert g.return_outbound_scale_ratio == pytest.approx((1 + DRIFT / 100) ** -3, abs=0.02)


def test_horizontal_joint_fit_matches_the_3d_one(out_walk) -> None:
    """--horizontal: east/north of the estimate tilted by the global Sim(3); 1 m GPS, 3-D and 2-D agree."""
    est = drifting_estimate(out_walk, constant_drift(DRIFT), seed=8)
    fixes = gps_fixes(out_walk, 1.0, 20.0, seed=6)
    d3 = evaluate_gps(fixes, est).joint.drift
    d2 = evaluate_gps(fixes, est, horizontal=True).joint.drift
    assert d2.drift_pct_per_100m == pytest.approx(d3.drift_pct_per_100m, abs=0.1)
    assert d2.ci95_pct_per_100m[0] <= DRIFT <= d2.ci95_pct_per_100m[1]
