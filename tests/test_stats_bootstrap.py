"""The bootstrap CIs of the pairwise comparisons (scipy.stats.bootstrap): BCa where the sample allows, the
percentile interval for degenerate samples and n < 3, seeded."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from harness.stats.arms import bootstrap_ci
from harness.stats.pairtest import MEDIAN_DIFF, median_diff, pair_test


def _median_diff_ci(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, **kw: Any) -> tuple[float, float]:
    """The seeded bootstrap interval of median(b) - median(a) (the value tests' MEDIAN_DIFF effect)."""
    return bootstrap_ci(a, b, median_diff, **kw)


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
        assert _median_diff_ci(a, b, seed=seed, method="percentile") == _hand_percentile(a, b, 2000, seed)


def test_bca_by_default_and_seeded() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.lognormal(0, 1, 10), rng.lognormal(0.5, 1, 10)  # skewed: BCa moves the interval
    bca = _median_diff_ci(a, b, seed=7)
    assert bca != _median_diff_ci(a, b, seed=7, method="percentile")
    assert bca == _median_diff_ci(a, b, seed=7) and bca != _median_diff_ci(a, b, seed=8)
    assert bca[0] < float(np.median(b) - np.median(a)) < bca[1]


def test_degenerate_and_small_samples_get_the_percentile_interval() -> None:
    assert _median_diff_ci([1.0, 1.0, 1.0], [1.0, 1.0, 1.0]) == (0.0, 0.0)  # BCa undefined
    assert _median_diff_ci([1.0, 1.0, 1.0], [2.0, 2.0, 2.0]) == (1.0, 1.0)
    assert _median_diff_ci([1.0, 1.0], [1.0, 1.0]) == (0.0, 0.0)
    assert _median_diff_ci([1.0], [2.0]) == (1.0, 1.0)  # one value each: its resamples are itself
    assert _median_diff_ci([1.0], [2.0, 3.0]) == (1.0, 2.0)
    a, b = [1.0, 1.2], [2.0, 2.5, 3.1, 4.0]  # n = 2 in one group: percentile
    assert _median_diff_ci(a, b) == _median_diff_ci(a, b, method="percentile")
    assert all(math.isnan(v) for v in _median_diff_ci([], [1.0, 2.0]))
    same = pair_test([0.5] * 4, [0.5] * 4, binary=False, metric="m", effect=MEDIAN_DIFF)
    assert (same.ci_low, same.ci_high) == (0.0, 0.0)
    ok = pair_test([True] * 5, [True] * 5, binary=True, metric="success_rate")
    assert (ok.ci_low, ok.ci_high) == (0, 0)


def test_bca_coverage_of_a_known_difference() -> None:
    """240 seeded pairs of normal samples (n = 8, true median difference 0.5): the 95 % BCa interval holds the truth
    in 95 % +- 3 binomial standard errors of them."""
    rng = np.random.default_rng(2026)
    sims, hits = 240, 0
    for s in range(sims):
        low, high = _median_diff_ci(rng.normal(0, 1, 8), rng.normal(0.5, 1, 8), n_boot=1000, seed=s)
        hits += low <= 0.5 <= high
    se = math.sqrt(0.95 * 0.05 / sims)
    assert hits / sims == pytest.approx(0.95, abs=3 * se)


def test_mean_statistic_for_rates() -> None:
    a, b = [1.0] * 6 + [0.0] * 2, [1.0] * 2 + [0.0] * 6
    low, high = bootstrap_ci(a, b, lambda x, y, axis=-1: np.mean(y, axis=axis) - np.mean(x, axis=axis))
    assert low < -0.5 < high
    c = pair_test([True] * 6 + [False] * 2, [True] * 2 + [False] * 6, binary=True, metric="success_rate")
    assert (c.ci_low, c.ci_high) == (low, high) and (c.median_a, c.median_b) == (0.75, 0.25)  # the ok rates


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
    assert t.effect_name == "hodges_lehmann_shift" and (t.median_a, t.median_b) == (np.median(a), np.median(b))
    m = pair_test(a, b, binary=False, metric="tracked_fraction", effect=MEDIAN_DIFF, seed=3)
    assert m.p == t.p and (m.cliffs_delta, m.cliffs_low, m.cliffs_high) == (t.cliffs_delta, t.cliffs_low, t.cliffs_high)
    assert m.effect == m.median_b - m.median_a and (m.ci_low, m.ci_high) == _median_diff_ci(a, b, seed=3)
    with pytest.raises(ValueError, match="unknown effect"):
        pair_test(a, b, binary=False, metric="tracked_fraction", effect="mean")


# (p, median A, median B, median B - median A, ci_low, ci_high) as the removed compare_samples(a, b) gave them
# (seed 0, 2000 resamples, BCa where it is defined): the appearance orderings' numbers in the shipped findings.md
# and study.json came from it, so the median-difference test must give them bit for bit.
OLD_COMPARE_SAMPLES = {
    "shift": (([0.12, 0.31, 0.25, 0.4, 0.18, 0.22, 0.35], [0.52, 0.61, 0.45, 0.7, 0.58, 0.49]),
              (0.0011655011655011655, 0.25, 0.55, 0.30000000000000004, 0.17000000000000004, 0.44999999999999996)),
    "ties": (([1.0, 2.0, 2.0, 3.0, 3.0, 3.0, 5.0], [2.0, 2.0, 2.5, 3.0, 1.0, 1.0]),
             (0.2727272727272727, 3.0, 2.0, -1.0, -3.4403271396639106, 0.25)),
    "small": (([1.0, 2.0], [0.5, 0.4, 0.3]), (0.2, 1.5, 0.4, -1.1, -1.7, -0.5)),
    "nonfinite": (([1.0, math.nan, 2.0, 3.0, 4.0, 5.0], [0.5, 0.6, math.inf, 0.7, 0.8]),
                  (0.015873015873015872, 3.0, 0.6499999999999999, -2.35, -4.35, -0.3500000000000001)),
}


@pytest.mark.parametrize("case", sorted(OLD_COMPARE_SAMPLES))
def test_the_median_difference_test_gives_the_old_comparisons_numbers_exactly(case: str) -> None:
    (a, b), expected = OLD_COMPARE_SAMPLES[case]
    t = pair_test(a, b, binary=False, metric="m", effect=MEDIAN_DIFF)
    assert (t.p, t.median_a, t.median_b, t.effect, t.ci_low, t.ci_high) == expected
    assert t.effect_name == MEDIAN_DIFF
