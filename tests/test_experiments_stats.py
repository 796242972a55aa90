"""Statistics across repeats and nightly bands on constructed samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.experiments.config import Direction, parse_experiment
from harness.experiments.nightly import check_arms, judge, metric_band, success_band
from harness.experiments.stats import (
    ArmKey,
    Sample,
    bootstrap_median_diff_ci,
    compare_arms,
    compare_samples,
    holm_adjust,
    iqr_consistency,
    one_factor_pairs,
    summarise_arms,
    summarise_metric,
)


def test_summary_median_iqr() -> None:
    s = summarise_metric([1.0, 2.0, 3.0, 4.0, float("nan"), 100.0])
    assert s.n == 5 and s.median == 3.0 and s.q1 == 2.0 and s.q3 == 4.0 and s.iqr == 2.0
    assert math.isclose(s.robust_sigma, 2.0 / iqr_consistency(5))
    # the small-sample consistency constant: E[IQR] of n standard normals, 1.349 asymptotically
    assert iqr_consistency(3) == pytest.approx(0.846, abs=0.01) and iqr_consistency(5) == pytest.approx(0.99, abs=0.01)
    assert iqr_consistency(1000) == pytest.approx(1.349, abs=0.001)
    rng = np.random.default_rng(5)
    sigmas = [summarise_metric(rng.normal(0.0, 2.0, 3)).robust_sigma for _ in range(4000)]
    assert np.mean(sigmas) == pytest.approx(2.0, rel=0.05)  # unbiased at n = 3 (IQR/1.349 would give 1.25)
    assert summarise_metric([]).n == 0 and math.isnan(summarise_metric([]).median)


def test_arm_summary_success_rate_and_statuses() -> None:
    samples = [
        Sample("a", "ok", {"tracked_fraction": 0.9}, True),
        Sample("a", "lost", {"tracked_fraction": 0.2}, False),
        Sample("a", "crashed", {}, False),
        Sample("b", "ok", {"tracked_fraction": 0.95, "label": "x"}, True),
    ]
    out = summarise_arms(samples)
    assert list(out) == ["a", "b"]
    assert out["a"].success_rate == pytest.approx(1 / 3)
    assert out["a"].status_counts == {"ok": 1, "lost": 1, "crashed": 1}
    assert out["a"].metrics["tracked_fraction"].n == 2
    assert "label" not in out["b"].metrics


def test_clear_difference_is_significant_with_the_right_verdict() -> None:
    a = [0.50, 0.52, 0.48, 0.51, 0.49, 0.50]
    b = [0.80, 0.82, 0.79, 0.81, 0.83, 0.80]
    c = compare_samples(a, b, metric="tracked_fraction", higher_is_better=True, seed=1)
    assert c.p_value < 0.01 and c.significant
    assert c.diff == pytest.approx(np.median(b) - np.median(a))
    assert c.ci_low > 0 and c.ci_high < 0.4 and c.ci_low <= c.diff <= c.ci_high
    assert c.verdict == "B better"
    worse = compare_samples(b, a, higher_is_better=True)
    assert worse.verdict == "B worse"
    neutral = compare_samples(a, b, higher_is_better=None)
    assert neutral.verdict == "B higher"


def test_no_verdict_without_significance() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(0, 1, 8), rng.normal(0.05, 1, 8)
    c = compare_samples(a, b, higher_is_better=True)
    assert c.p_value > 0.05 and c.verdict == "n.s."
    # two repeats per arm can never reach p < 0.05 (smallest exact two-sided p is 1/3)
    c2 = compare_samples([1.0, 1.1], [5.0, 5.1], higher_is_better=True)
    assert c2.p_value == pytest.approx(1 / 3) and c2.verdict == "n.s."
    same = compare_samples([1.0, 1.0], [1.0, 1.0])
    assert same.p_value == 1.0 and same.verdict == "n.s."


def test_bootstrap_is_seeded() -> None:
    a, b = [1, 2, 3, 4, 5], [3, 4, 5, 6, 7]
    assert bootstrap_median_diff_ci(a, b, seed=7) == bootstrap_median_diff_ci(a, b, seed=7)
    low, high = bootstrap_median_diff_ci(a, b, seed=7, n_boot=4000)
    assert low <= 2.0 <= high


def test_holm() -> None:
    adj = holm_adjust([0.01, 0.04, 0.03, float("nan")])
    assert adj[0] == pytest.approx(0.03) and adj[2] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert math.isnan(adj[3])


def test_one_factor_pairs_and_compare_arms() -> None:
    arms = [
        ArmKey("s3/f/1000", "orbslam3", "f", {"n_features": 1000}),
        ArmKey("s3/f/3000", "orbslam3", "f", {"n_features": 3000}),
        ArmKey("s2/f/1000", "orbslam2", "f", {"n_features": 1000}),
        ArmKey("s2/f/3000", "orbslam2", "f", {"n_features": 3000}),
        ArmKey("s3/t/1000", "orbslam3", "t", {"n_features": 1000}),
    ]
    pairs = {(a.arm_id, b.arm_id) for a, b in one_factor_pairs(arms)}
    assert pairs == {("s3/f/1000", "s3/f/3000"), ("s3/f/1000", "s2/f/1000"), ("s3/f/3000", "s2/f/3000"),
                     ("s2/f/1000", "s2/f/3000")}
    samples = [Sample("s3/f/1000", "ok", {"ate": v}, True) for v in (1.0, 1.1, 0.9, 1.05, 0.95)]
    samples += [Sample("s3/f/3000", "ok", {"ate": v}, True) for v in (0.5, 0.55, 0.45, 0.52, 0.48)]
    out = compare_arms(samples, arms[:2], ["ate"], directions={"ate": False})
    assert [c.metric for c in out] == ["success_rate", "ate"]
    assert out[0].verdict == "n.s." and out[0].diff == 0.0
    assert out[1].verdict == "B better" and out[1].p_holm >= out[1].p_value


def test_bands_and_judgement() -> None:
    cfg = parse_experiment({"name": "n", "systems": ["x"], "datasets": ["d"]}).regression
    band = metric_band([0.90, 0.92, 0.94], "tracked_fraction", cfg)
    assert band is not None and band.centre == pytest.approx(0.92)
    iqr_sigma = (0.93 - 0.91) / iqr_consistency(3)
    assert band.sigma == pytest.approx(max(iqr_sigma, 0.05 * 0.92))
    assert judge(0.92, band, Direction.higher) == "pass"
    assert judge(0.5, band, Direction.higher) == "regressed"
    assert judge(0.5, band, Direction.lower) == "improved"
    assert judge(float("nan"), band, Direction.higher) == "missing"
    # identical repeats: the floor keeps a band (n_losses: one extra loss is a regression at k=3)
    losses = metric_band([0.0, 0.0, 0.0], "n_losses", cfg)
    assert judge(0.0, losses, Direction.lower) == "pass" and judge(1.0, losses, Direction.lower) == "regressed"
    # monocular ATE: repeats that happen to agree still get a 25 % floor (measured spread is tens of percent)
    ate = metric_band([0.128, 0.132, 0.138], "ate_sim3_rmse", cfg)
    assert ate.sigma == pytest.approx(0.25 * 0.132)
    assert judge(0.1677, ate, Direction.lower) == "pass" and judge(0.25, ate, Direction.lower) == "regressed"
    rate = success_band([True, True, True], k=3.0)
    assert judge(2 / 3, rate, Direction.higher) == "pass" and judge(1 / 3, rate, Direction.higher) == "regressed"


def test_check_arms_flags_only_the_degraded_arm() -> None:
    exp = parse_experiment({"name": "n", "systems": ["x"], "datasets": ["d"]})
    base = [Sample("a", "ok", {"tracked_fraction": v}, True) for v in (0.95, 0.96, 0.94)]
    base += [Sample("b", "ok", {"tracked_fraction": v}, True) for v in (0.90, 0.91, 0.92)]
    cur = [Sample("a", "ok", {"tracked_fraction": v}, True) for v in (0.95, 0.94, 0.96)]
    cur += [Sample("b", "lost", {"tracked_fraction": v}, False) for v in (0.30, 0.35, 0.4)]
    cur += [Sample("c", "ok", {"tracked_fraction": 1.0}, True)]
    checks = {(c.arm_id, c.metric): c.verdict for c in check_arms(base, cur, ["tracked_fraction"], exp)}
    assert checks == {
        ("a", "success_rate"): "pass",
        ("a", "tracked_fraction"): "pass",
        ("b", "success_rate"): "regressed",
        ("b", "tracked_fraction"): "regressed",
        ("c", "*"): "new",
    }


def test_success_rate_comparison_fisher() -> None:
    from harness.experiments.stats import compare_success

    c = compare_success([True] * 8, [False] * 7 + [True], arm_a="a", arm_b="b")
    assert c.metric == "success_rate" and c.diff == pytest.approx(-7 / 8)
    assert c.p_value < 0.01 and c.verdict == "B worse" and c.ci_high < 0
    assert compare_success([True, False], [True, False]).verdict == "n.s."
