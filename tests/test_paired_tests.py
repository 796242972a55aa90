"""Arms paired by scene: exact Wilcoxon signed-rank and McNemar tests, their floors, intervals over scenes and the
equivalence judgement (harness.stats.pairtest)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats as sps

from harness.stats.pairtest import (
    MCNEMAR,
    PAIRED,
    WILCOXON,
    PairTest,
    equivalent,
    holm_family,
    mcnemar_exact,
    paired_test,
    wilcoxon_exact,
)


def _brute_wilcoxon(d: np.ndarray) -> float:
    """Two-sided p of W+ by enumerating every sign assignment (midranks of |d|, zeros dropped)."""
    x = d[d != 0]
    ranks = sps.rankdata(np.abs(x))
    w = ranks[x > 0].sum()
    sums = np.array([ranks[np.array(s, dtype=bool)].sum() for s in itertools.product([0, 1], repeat=x.size)])
    return min(1.0, 2 * min(np.mean(sums <= w + 1e-9), np.mean(sums >= w - 1e-9)))


@pytest.mark.parametrize("seed", range(6))
def test_wilcoxon_matches_scipy_without_ties_and_brute_force_with_them(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = rng.normal(0.4, 1.0, 9)
    assert wilcoxon_exact(d)[1] == pytest.approx(sps.wilcoxon(d, method="exact").pvalue, abs=1e-12)
    tied = np.round(d * 2) / 2  # ties and zeros
    assert wilcoxon_exact(tied)[1] == pytest.approx(_brute_wilcoxon(tied), abs=1e-12)


def test_floor_is_the_p_of_every_scene_agreeing() -> None:
    w, p, floor = wilcoxon_exact(np.arange(1, 11, dtype=float))
    assert p == floor == pytest.approx(2 / 1024)
    assert w == 55
    _, p3, floor3 = wilcoxon_exact([0.1, 0.2, 0.3])  # three scenes can never reach 0.05
    assert p3 == floor3 == pytest.approx(0.25)
    assert wilcoxon_exact([0.0, 0.0]) == (0.0, 1.0, 1.0)


def test_mcnemar_counts_only_discordant_scenes() -> None:
    a = [True] * 4 + [False] * 6
    b = [True] * 4 + [True] * 5 + [False]
    only_b, p, floor = mcnemar_exact(a, b)
    assert only_b == 5
    assert p == pytest.approx(sps.binomtest(5, 5, 0.5).pvalue)
    assert floor == pytest.approx(2 / 32)
    assert mcnemar_exact([True, False], [True, False]) == (0.0, 1.0, 1.0)


def test_paired_test_reports_design_pairs_effect_and_an_interval_over_scenes() -> None:
    a = [0.0, 0.1, 0.0, 0.2, 0.0, 0.1, 0.0, 0.0, 0.3, 0.0]
    b = [0.9, 0.8, 0.95, 0.7, 0.9, 0.2, 0.85, 0.9, 0.3, math.nan]  # the last scene did not report: left out
    t = paired_test(a, b, binary=False, metric="tracked_fraction")
    assert (t.test, t.design, t.n_pairs, t.n_a) == (WILCOXON, PAIRED, 9, 9)
    assert t.effect == pytest.approx(np.median(np.array(b[:9]) - np.array(a[:9])))
    assert t.ci_low <= t.effect <= t.ci_high
    assert t.floor == pytest.approx(2 / 2**8)  # one scene has a zero difference
    assert t.p < 0.05
    again = paired_test(a, b, binary=False, metric="tracked_fraction")
    assert (again.ci_low, again.ci_high) == (t.ci_low, t.ci_high)  # seeded
    ok = paired_test([False] * 10, [True] * 8 + [False] * 2, binary=True, metric="ok")
    assert ok.test == MCNEMAR and ok.effect == pytest.approx(0.8) and ok.p == pytest.approx(2 / 256)
    with pytest.raises(ValueError):
        paired_test([1.0], [1.0, 2.0], binary=False, metric="x")


def test_no_difference_is_judged_by_equivalence_not_by_p() -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(0.8, 1.0, 10)
    close = paired_test(a, a + rng.normal(0, 0.005, 10), binary=False, metric="x")
    assert close.p > 0.05 and equivalent(close, 0.05) is True
    wide = paired_test(a, a + rng.normal(0, 0.3, 10), binary=False, metric="x")
    assert equivalent(wide, 0.05) is False  # not significant either way, yet not shown equal
    empty = PairTest("none", "x", 0, 0, math.nan, math.nan, math.nan, "median_paired_diff", math.nan, math.nan,
                     math.nan, design=PAIRED)
    assert equivalent(empty, 0.05) is None


def test_holm_keeps_the_paired_fields() -> None:
    tests = holm_family([paired_test(np.zeros(10), np.arange(1, 11.0), binary=False, metric=m) for m in "ab"])
    assert all(t.design == PAIRED and t.n_pairs == 10 for t in tests)
    assert tests[0].p_holm == pytest.approx(2 * 2 / 1024)
