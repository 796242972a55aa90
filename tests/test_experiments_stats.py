"""Statistics across repeats and nightly bands on constructed samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.experiments.config import Direction, parse_experiment
from harness.experiments.nightly.run import check_arms, judge, metric_band, success_band
from harness.stats.arms import (
    ArmKey,
    Sample,
    bootstrap_ci,
    compare_arms,
    comparison_verdict,
    holm_adjust,
    iqr_consistency,
    one_factor_pairs,
    summarise_arms,
    summarise_metric,
)
from harness.stats.pairtest import MEDIAN_DIFF, PairTest, direction, median_diff, pair_test


def _values(a: list[float], b: list[float], seed: int = 0) -> PairTest:
    return pair_test(a, b, binary=False, metric="tracked_fraction", effect=MEDIAN_DIFF, seed=seed)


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
    c = _values(a, b, seed=1)
    assert c.p < 0.01 and (c.median_a, c.median_b) == (np.median(a), np.median(b))
    assert c.effect == pytest.approx(np.median(b) - np.median(a))
    assert c.ci_low > 0 and c.ci_high < 0.4 and c.ci_low <= c.effect <= c.ci_high
    assert direction(c, holm=False, higher_is_better=True) == "B better"
    assert direction(_values(b, a), holm=False, higher_is_better=True) == "B worse"
    assert direction(c, holm=False, higher_is_better=None) == "B higher"
    assert direction(_values(b, a), holm=False, higher_is_better=None) == "B lower"
    # the Hodges-Lehmann shift (the default effect) says the same direction
    assert direction(pair_test(a, b, binary=False, metric="m"), holm=False, higher_is_better=True) == "B better"


def test_no_verdict_without_significance() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(0, 1, 8), rng.normal(0.05, 1, 8)
    c = _values(list(a), list(b))
    assert c.p > 0.05 and direction(c, holm=False, higher_is_better=True) == "not shown"
    # two repeats per arm can never reach p < 0.05 (smallest exact two-sided p is 1/3)
    c2 = _values([1.0, 1.1], [5.0, 5.1])
    assert c2.p == pytest.approx(1 / 3) and direction(c2, holm=False, higher_is_better=True) == "not shown"
    same = _values([1.0, 1.0], [1.0, 1.0])
    assert same.p == 1.0 and direction(same, holm=False, higher_is_better=None) == "not shown"
    # judged on the Holm-adjusted p when asked: significant alone, not after the family's adjustment
    strong = _values([0.5, 0.52, 0.48, 0.51, 0.49, 0.5], [0.8, 0.82, 0.79, 0.81, 0.83, 0.8])
    adjusted = PairTest(**{**strong.to_dict(), "p_holm": 0.2})
    assert direction(adjusted, holm=False, higher_is_better=True) == "B better"
    assert direction(adjusted, holm=True, higher_is_better=True) == "not shown"


def test_bootstrap_is_seeded() -> None:
    a, b = [1, 2, 3, 4, 5], [3, 4, 5, 6, 7]
    assert bootstrap_ci(a, b, median_diff, seed=7) == bootstrap_ci(a, b, median_diff, seed=7)
    low, high = bootstrap_ci(a, b, median_diff, seed=7, n_boot=4000)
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
    out = compare_arms(samples, arms[:2], ["ate"])
    assert [c.metric for c in out] == ["success_rate", "ate"]
    assert all((c.arm_a, c.arm_b) == ("s3/f/1000", "s3/f/3000") for c in out)
    directions = {"ate": False}
    assert comparison_verdict(out[0], directions) == "not shown" and out[0].effect == 0.0
    assert (out[0].median_a, out[0].median_b) == (1.0, 1.0)  # the ok rates
    assert comparison_verdict(out[1], directions) == "B better" and out[1].p_holm >= out[1].p
    assert (out[1].median_a, out[1].median_b) == (1.0, 0.5) and out[1].effect_name == "hodges_lehmann_shift"
    assert comparison_verdict(out[1], {"ate": True}) == "B worse"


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
    c = pair_test([True] * 8, [False] * 7 + [True], binary=True, metric="success_rate", arm_a="a", arm_b="b")
    assert c.metric == "success_rate" and c.effect == pytest.approx(-7 / 8) and (c.arm_a, c.arm_b) == ("a", "b")
    assert (c.median_a, c.median_b) == (1.0, 1 / 8)
    assert c.p < 0.01 and comparison_verdict(c, {}) == "B worse" and c.ci_high < 0
    same = pair_test([True, False], [True, False], binary=True, metric="success_rate")
    assert comparison_verdict(same, {}) == "not shown"


# -- exact tests against values computed by hand ----------------------------------------------------------------


def test_zero_of_five_against_five_of_five_is_2_over_252_on_both_tests() -> None:
    """The smallest two-sided p for 5 against 5: both extreme labellings of C(10, 5) = 252, on Fisher's test of
    the ok counts and on the Mann-Whitney test of tracked fractions tied within each arm (scipy's default takes the
    normal approximation there and says 0.0040)."""
    from harness.stats.pairtest import FISHER, MW_EXACT, pair_test

    ok = pair_test([0.0] * 5, [1.0] * 5, binary=True, metric="success_rate")
    assert (ok.test, ok.n_a, ok.n_b) == (FISHER, 5, 5) and ok.p == pytest.approx(2 / 252, rel=1e-12)
    assert (ok.effect_name, ok.effect, ok.ci_low, ok.ci_high) == ("ok_rate_diff", 1.0, 1.0, 1.0)
    assert ok.statistic == 5.0  # B's ok count: Fisher's statistic given the margins
    tracked = pair_test([0.0] * 5, [1.0] * 5, binary=False, metric="tracked_fraction")
    assert tracked.test == MW_EXACT and tracked.p == pytest.approx(2 / 252, rel=1e-12) and tracked.statistic == 25.0
    assert (tracked.effect, tracked.cliffs_delta) == (1.0, 1.0)
    lost_early = pair_test([0.02, 0.0, 0.05, 0.0, 0.01], [0.97, 1.0, 1.0, 0.99, 1.0], binary=False, metric="t")
    assert lost_early.p == pytest.approx(2 / 252, rel=1e-12)  # ties in both arms: still the exact minimum


def test_mann_whitney_with_ties_is_the_exact_conditional_p() -> None:
    """A = 0.1, 0.2, 0.2; B = 0.2, 0.3, 0.4. Midranks of the pool: 1, 3, 3, 3, 5, 6; B's rank sum is 3 + 5 + 6 = 14.
    Of the C(6, 3) = 20 ways to pick B's three ranks, sum >= 14 only for {5, 6, 3} (three ways, one per tied 3), and
    every way has sum <= 14: p = 2 min(3/20, 1) = 0.3 (scipy's exact method ignores the ties and says 0.2)."""
    from harness.stats.pairtest import mann_whitney, rank_sum_distribution

    test, u, p = mann_whitney([0.1, 0.2, 0.2], [0.2, 0.3, 0.4])
    assert test == "mann_whitney_exact" and p == pytest.approx(0.3, rel=1e-12)
    assert u == 14 - 3 * 4 / 2  # U_B = W_B - n_B (n_B + 1) / 2
    # the whole null by hand (rank sums): 7 {1,3,3} x3; 9 {3,3,3}, {1,3,5} x3; 10 {1,3,6} x3; 11 {3,3,5} x3;
    # 12 {1,5,6}, {3,3,6} x3; 14 {3,5,6} x3; the counts are indexed by the doubled sums
    counts = rank_sum_distribution(np.array([2, 6, 6, 6, 10, 12]), 3)  # doubled midranks
    assert {int(s): int(c) for s, c in enumerate(counts) if c} == {14: 3, 18: 4, 20: 3, 22: 3, 24: 4, 28: 3}


def test_mann_whitney_equals_scipy_exact_without_ties_and_the_permutation_test_with_them() -> None:
    from scipy import stats as sps

    from harness.stats.pairtest import mann_whitney

    rng = np.random.default_rng(4)
    for _ in range(3):
        a, b = rng.normal(size=7), rng.normal(0.5, 1, size=9)
        assert mann_whitney(a, b)[2] == pytest.approx(sps.mannwhitneyu(b, a, method="exact").pvalue, rel=1e-9)
    a, b = rng.integers(0, 4, 8).astype(float), rng.integers(1, 5, 9).astype(float)  # many ties
    rank_sum = lambda x, y: sps.rankdata(np.r_[x, y])[: len(x)].sum()
    full = sps.permutation_test((b, a), rank_sum, permutation_type="independent", n_resamples=np.inf)
    assert mann_whitney(a, b)[2] == pytest.approx(full.pvalue, rel=1e-9)  # every one of the C(17, 9) labellings
    assert mann_whitney([1.0, 1.0], [1.0, 1.0, 1.0])[2] == 1.0 and math.isnan(mann_whitney([], [1.0])[2])
    big = mann_whitney(rng.normal(size=150), rng.normal(0.6, 1, size=150))
    assert big[0] == "mann_whitney_permutation" and 0 < big[2] < 1e-3


def test_holm_on_a_small_family_by_hand() -> None:
    """p = 0.02, 0.001, 0.04: sorted 0.001 x 3 = 0.003, 0.02 x 2 = 0.04, 0.04 x 1 = 0.04 (kept monotone)."""
    from harness.stats.pairtest import holm_family, pair_test

    assert holm_adjust([0.02, 0.001, 0.04]) == pytest.approx([0.04, 0.003, 0.04])
    assert holm_adjust([0.5, 0.01]) == pytest.approx([0.5, 0.02])
    tests = holm_family([pair_test([0.0] * 5, [1.0] * 5, binary=True, metric="ok")] * 16)
    assert all(t.p_holm == pytest.approx(16 * 2 / 252) for t in tests)  # 0.127: nothing of 16 survives


def test_hodges_lehmann_and_cliffs_delta_by_hand() -> None:
    """A = 1, 2, 3; B = 2, 4: differences b - a = 1, 0, -1, 3, 2, 1 -> median 1; signs + 0 - + + + -> 3/6."""
    from harness.stats.pairtest import cliffs_delta, hodges_lehmann

    a, b = np.array([1.0, 2.0, 3.0]), np.array([2.0, 4.0])
    assert float(hodges_lehmann(a, b)) == 1.0 and float(cliffs_delta(a, b)) == 0.5
    assert float(hodges_lehmann(np.array([1.0, 2.0]), np.array([3.0, 5.0]))) == 2.5  # median of 2, 1, 4, 3
    assert float(cliffs_delta(b, a)) == -0.5
    batch = hodges_lehmann(np.stack([a, a + 1]), np.stack([b, b]), axis=-1)  # vectorised over resamples
    assert batch.tolist() == [1.0, 0.0]


def test_study_family_is_judged_after_holm() -> None:
    """Two systems, each 0/5 against 5/5 on ok and on tracked fraction: alone each test is 0.0079 < 0.05; as one
    family of four, Holm multiplies the smallest by 4 (0.032 < 0.05, still significant); with 16 tests nothing is."""
    from harness.stats.arms import adjust_verdicts, feature_verdict

    one = feature_verdict(0, 5, 5, 5, {"tracked_fraction": ([0.0] * 5, [1.0] * 5)}, system="s")
    assert one.fisher_p == pytest.approx(2 / 252) and one.fisher_p_holm == pytest.approx(2 * 2 / 252)
    family = adjust_verdicts([one, one], alpha=0.05)
    assert all(v.fisher_p_holm == pytest.approx(4 * 2 / 252) and v.fisher_verdict == "significant" for v in family)
    big = adjust_verdicts([one] * 8, alpha=0.05)
    assert all(v.fisher_verdict == v.mannwhitney_verdict == "not significant" for v in big)
    raw = adjust_verdicts([one] * 8, alpha=0.05, holm=False)
    assert raw[0].fisher_verdict == "p < 0.05 (unadjusted)" and "significant" not in raw[0].fisher_verdict
    assert [t.metric for t in one.tests] == ["success_rate", "tracked_fraction"]
    two = feature_verdict(1, 5, 4, 5, {"tracked_fraction": ([0.1, 0.2], [0.9, 0.8]),
                                       "correct_fraction": ([0.1, 0.1], [0.7, 0.9])})  # fmt: skip
    assert two.test("correct_fraction") is not None and two.test("correct_fraction").n_b == 2
    from harness.experiments.document import json_safe
    from harness.stats.arms import VERDICT_KEYS, FeatureVerdict

    assert FeatureVerdict.from_dict(json_safe(two.to_dict())).tests[2].metric == "correct_fraction"
    # the flat numbers are the tests': the ok test's and the first metric's
    assert (two.fisher_p, two.mannwhitney_p_holm) == (two.tests[0].p, two.tests[1].p_holm)
    assert (two.median_tracked_a, two.median_tracked_b) == (0.15000000000000002, 0.8500000000000001)
    assert two.metric == "tracked_fraction" and tuple(two.to_dict()) == VERDICT_KEYS
    # read back from JSON (NaN and infinities as null) it equals what was computed, undefined fields included
    single = feature_verdict(0, 1, 0, 1, {"tracked_fraction": ([0.1], [0.3])})
    assert math.isnan(single.test("success_rate").cliffs_delta)
    assert FeatureVerdict.from_dict(json_safe(single.to_dict())) == single
    back = FeatureVerdict.from_dict(json_safe(two.to_dict()))
    assert back.tests[:2] == two.tests[:2] and json_safe(back.to_dict()) == json_safe(two.to_dict())
    assert math.isnan(back.tests[2].median_a)  # a further metric's medians are not in the file
