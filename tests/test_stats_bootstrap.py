"""The bootstrap CIs of the pairwise comparisons (scipy.stats.bootstrap): BCa where the sample allows, the
percentile interval for degenerate samples and n < 3, seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.stats.arms import bootstrap_ci, bootstrap_median_diff_ci, compare_samples, compare_success


def _hand_percentile(a: list[float], b: list[float], n_boot: int, seed: int) -> tuple[float, float]:
    """The percentile bootstrap written out: each group resampled in turn from one seeded generator."""
    xa, xb = np.asarray(a, float), np.asarray(b, float)
    rng = np.random.default_rng(seed)
    ma = np.median(xa[rng.integers(0, xa.size, size=(n_boot, xa.size))], axis=1)
    mb = np.median(xb[rng.integers(0, xb.size, size=(n_boot, xb.size))], axis=1)
    low, high = np.percentile(mb - ma, [2.5, 97.5])
    return float(low), float(high)


def test_percentile_method_is_the_written_out_percentile_bootstrap() -> None:
    rng = np.random.default_rng(11)
    a, b = rng.lognormal(0, 1, 7).tolist(), rng.lognormal(0.4, 1, 9).tolist()
    for seed in (0, 5):
        assert bootstrap_median_diff_ci(a, b, seed=seed, method="percentile") == _hand_percentile(a, b, 2000, seed)


def test_bca_by_default_and_seeded() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.lognormal(0, 1, 10), rng.lognormal(0.5, 1, 10)  # skewed: BCa moves the interval
    bca = bootstrap_median_diff_ci(a, b, seed=7)
    assert bca != bootstrap_median_diff_ci(a, b, seed=7, method="percentile")
    assert bca == bootstrap_median_diff_ci(a, b, seed=7) and bca != bootstrap_median_diff_ci(a, b, seed=8)
    assert bca[0] < float(np.median(b) - np.median(a)) < bca[1]


def test_degenerate_and_small_samples_get_the_percentile_interval() -> None:
    assert bootstrap_median_diff_ci([1.0, 1.0, 1.0], [1.0, 1.0, 1.0]) == (0.0, 0.0)  # BCa undefined
    assert bootstrap_median_diff_ci([1.0, 1.0, 1.0], [2.0, 2.0, 2.0]) == (1.0, 1.0)
    assert bootstrap_median_diff_ci([1.0, 1.0], [1.0, 1.0]) == (0.0, 0.0)
    assert bootstrap_median_diff_ci([1.0], [2.0]) == (1.0, 1.0)  # one value each: its resamples are itself
    assert bootstrap_median_diff_ci([1.0], [2.0, 3.0]) == (1.0, 2.0)
    a, b = [1.0, 1.2], [2.0, 2.5, 3.1, 4.0]  # n = 2 in one group: percentile
    assert bootstrap_median_diff_ci(a, b) == bootstrap_median_diff_ci(a, b, method="percentile")
    assert all(math.isnan(v) for v in bootstrap_median_diff_ci([], [1.0, 2.0]))
    same = compare_samples([0.5] * 4, [0.5] * 4)
    assert (same.ci_low, same.ci_high) == (0.0, 0.0)
    assert (compare_success([True] * 5, [True] * 5).ci_low, compare_success([True] * 5, [True] * 5).ci_high) == (0, 0)


def test_bca_coverage_of_a_known_difference() -> None:
    """240 seeded pairs of normal samples (n = 8, true median difference 0.5): the 95 % BCa interval holds the truth
    in 95 % +- 3 binomial standard errors of them."""
    rng = np.random.default_rng(2026)
    sims, hits = 240, 0
    for s in range(sims):
        low, high = bootstrap_median_diff_ci(rng.normal(0, 1, 8), rng.normal(0.5, 1, 8), n_boot=1000, seed=s)
        hits += low <= 0.5 <= high
    se = math.sqrt(0.95 * 0.05 / sims)
    assert hits / sims == pytest.approx(0.95, abs=3 * se)


def test_mean_statistic_for_rates() -> None:
    a, b = [1.0] * 6 + [0.0] * 2, [1.0] * 2 + [0.0] * 6
    low, high = bootstrap_ci(a, b, lambda x, y, axis=-1: np.mean(y, axis=axis) - np.mean(x, axis=axis))
    assert low < -0.5 < high
    c = compare_success([True] * 6 + [False] * 2, [True] * 2 + [False] * 6)
    assert (c.ci_low, c.ci_high) == (low, high)


def test_effect_intervals_of_the_pair_test() -> None:
    """The Hodges-Lehmann shift and Cliff's delta come with seeded bootstrap intervals that hold the estimate; a
    clear shift of 0.5 is inside the shift's interval and the delta's interval sits near +1."""
    from harness.stats.pairtest import cliffs_delta, hodges_lehmann, pair_test

    rng = np.random.default_rng(9)
    a, b = rng.normal(0.0, 0.1, 8), rng.normal(0.5, 0.1, 8)
    t = pair_test(a, b, binary=False, metric="tracked_fraction", seed=3)
    assert t.effect == pytest.approx(float(hodges_lehmann(a, b))) and t.ci_low <= t.effect <= t.ci_high
    assert t.ci_low < 0.5 < t.ci_high and t.ci_high - t.ci_low < 0.4
    assert t.cliffs_delta == pytest.approx(float(cliffs_delta(a, b))) and t.cliffs_low > 0.5
    assert (t.ci_low, t.ci_high) == bootstrap_ci(a, b, hodges_lehmann, seed=3)
    assert pair_test(a, b, binary=False, metric="tracked_fraction", seed=3) == t  # seeded
    c = compare_samples(a, b, metric="tracked_fraction")
    assert c.test is not None and c.test.p == c.p_value and c.test.effect_name == "hodges_lehmann_shift"
