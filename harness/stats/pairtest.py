"""Two arms compared: the one place where a p-value, an effect size and its bootstrap interval are computed.

Pure numpy/scipy. :func:`pair_test` takes the values of arm A and arm B and returns a :class:`PairTest`:

- **binary outcomes** (a run is ok or not): Fisher's exact test on the 2x2 table (two-sided: the sum of the
  probabilities of every table with the same margins that is no more likely than the observed one,
  ``scipy.stats.fisher_exact``); the effect is the difference of ok rates, rate(B) - rate(A);
- **values** (tracked fraction, correct fraction, ATE, ...): the two-sided Mann-Whitney U test, **exact** under the
  permutation null that conditions on the observed ties (midranks): the distribution of B's rank sum over all
  C(n_a + n_b, n_b) ways to label the pooled values, counted by dynamic programming over the doubled midranks
  (integers), for up to :data:`EXACT_MAX_N` values in all; above that a seeded Monte Carlo permutation test.
  Two-sided p = min(1, 2 min(P(W <= w), P(W >= w))), the convention of scipy's exact test, which it equals when
  there are no ties (scipy's ``method="auto"`` takes the normal approximation whenever there are ties: 0/5 against
  5/5 gives 0.0040 there, while the smallest attainable exact p for 5 against 5 is 2/252 = 0.0079). The effect is
  the Hodges-Lehmann shift, median over all pairs of b_j - a_i (in the metric's unit), or on request
  (:data:`MEDIAN_DIFF`) the difference of the medians, with Cliff's delta, P(b > a) - P(b < a), beside it.

A :class:`PairTest` is the one comparison of two arms every table reads: besides the test it carries what it
compared (each arm's median, the arms' labels); :func:`direction` words it (B better, B worse, B higher, B lower,
not shown).

Arms run on the same scenes are compared **paired by scene** (:func:`paired_test`): the exact McNemar test on
ok / not ok and the exact Wilcoxon signed-rank test on values, each with its attainable floor (the smallest p the
number of scenes allows) and an interval bootstrapped over scenes; :func:`equivalent` judges "no difference" by an
interval inside a margin.

Every effect has a seeded bootstrap interval (:func:`bootstrap_ci`: each arm resampled on its own, BCa where the
sample allows, percentile otherwise). Multiplicity: :func:`holm_adjust` over a family of tests; "significant" is
said of a test only from its Holm-adjusted p (:func:`significance`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np
from scipy import stats as sps

from harness.stats.verdict import Verdict

BootstrapMethod = Literal["BCa", "percentile"]

BCA_MIN_N = 3
"""Smallest sample (per group) given a BCa interval; smaller ones get the percentile interval."""
EXACT_MAX_N = 200
"""Most values (both arms) whose Mann-Whitney p is computed exactly; above, a Monte Carlo permutation test."""
PERMUTATIONS = 20000
"""Resamples of the Monte Carlo permutation test (p resolution 1/20001)."""

INDEPENDENT = "independent"
PAIRED = "paired"
FISHER = "fisher_exact"
MCNEMAR = "mcnemar_exact"
WILCOXON = "wilcoxon_signed_rank_exact"
PAIRED_RATE_DIFF = "paired_ok_rate_diff"
PAIRED_MEDIAN = "median_paired_diff"
MW_EXACT = "mann_whitney_exact"
MW_PERMUTATION = "mann_whitney_permutation"
NO_TEST = "none"
RATE_DIFF = "ok_rate_diff"
HL_SHIFT = "hodges_lehmann_shift"
MEDIAN_DIFF = "median_diff"
"""The effect median(B) - median(A) of a value test, asked of :func:`pair_test` with ``effect=MEDIAN_DIFF``."""
VALUE_EFFECTS = (HL_SHIFT, MEDIAN_DIFF)
"""The effects :func:`pair_test` offers for values."""


@dataclass(frozen=True)
class PairTest:
    """One test of arm B against arm A on one metric.

    ``statistic``: Fisher's test statistic, B's ok count (hypergeometric given the margins), or B's Mann-Whitney U;
    ``p`` two-sided;
    ``p_holm`` Holm-adjusted over the family it was judged in (equal to ``p`` until :func:`holm_family`);
    ``effect`` (named by ``effect_name``) with its bootstrap interval ``[ci_low, ci_high]``; ``cliffs_delta`` with
    its interval for value tests (NaN for Fisher);
    ``median_a``, ``median_b`` what was compared, described: the medians of each arm's finite values (a binary
    test: the ok rates; a paired test: of each arm's per-scene values), NaN for an arm without one;
    ``arm_a``, ``arm_b`` the labels of the two arms ("" when the caller gave none)."""

    test: str
    metric: str
    n_a: int
    n_b: int
    statistic: float
    p: float
    p_holm: float
    effect_name: str
    effect: float
    ci_low: float
    ci_high: float
    cliffs_delta: float = math.nan
    cliffs_low: float = math.nan
    cliffs_high: float = math.nan
    design: str = INDEPENDENT  # "paired" (by scene: n_a = n_b = n_pairs) or "independent"
    n_pairs: int = 0  # scenes in a paired test (0 for an independent one)
    floor: float = math.nan  # the smallest two-sided p this test could give on these data (its attainable floor)
    median_a: float = math.nan
    median_b: float = math.nan
    arm_a: str = ""
    arm_b: str = ""

    def __post_init__(self) -> None:
        # one NaN object for "not defined", so that a test read back from JSON (null) equals the one computed
        for name in ("statistic", "p", "p_holm", "effect", "ci_low", "ci_high", "cliffs_delta", "cliffs_low",
                     "cliffs_high", "floor", "median_a", "median_b"):  # fmt: skip
            value = getattr(self, name)
            object.__setattr__(self, name, math.nan if value is None or math.isnan(value) else float(value))

    def to_dict(self, *, described: bool = True) -> dict[str, Any]:
        """The fields by name (NaN kept: :func:`harness.experiments.document.json_safe` writes it as null);
        ``described`` False leaves out the description of the inputs (:data:`DESCRIPTION`), as the files written
        before the tests carried it hold them."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return out if described else {k: v for k, v in out.items() if k not in DESCRIPTION}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PairTest:
        """Rebuild from :meth:`to_dict` read back from JSON (null as NaN); a file written without the description
        of the inputs gives NaN medians and empty labels."""
        return cls(**dict(data))


DESCRIPTION = ("median_a", "median_b", "arm_a", "arm_b")
"""The fields of :class:`PairTest` that describe its inputs rather than test them."""


# -- bootstrap -----------------------------------------------------------------------------------------------


def bootstrap_ci(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    statistic: Callable[..., np.ndarray],
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    method: BootstrapMethod = "BCa",
) -> tuple[float, float]:
    """Two-sided CI of ``statistic(a, b, axis)`` by ``scipy.stats.bootstrap``, each group resampled with replacement
    on its own, ``n_boot`` resamples from ``numpy.random.default_rng(seed)`` (the same inputs give the same CI).

    ``method`` "BCa" is used where the sample allows it: each group has >= 3 values and the BCa interval is defined
    (it is not when the resampled statistic is degenerate, e.g. all values equal); otherwise the percentile interval
    of the same resamples. A group with one value is passed as two copies of it (its resamples are that value
    either way; scipy needs two). (NaN, NaN) when a group is empty.
    """
    xa = np.asarray(a, dtype=np.float64)
    xb = np.asarray(b, dtype=np.float64)
    if xa.size == 0 or xb.size == 0:
        return (math.nan, math.nan)
    data = tuple(np.repeat(x, 2) if x.size == 1 else x for x in (xa, xb))
    use = "BCa" if method == "BCa" and min(xa.size, xb.size) >= BCA_MIN_N else "percentile"
    with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
        warnings.simplefilter("ignore", sps.DegenerateDataWarning)  # undefined BCa: the percentile interval below
        res = sps.bootstrap(data, statistic, n_resamples=n_boot, confidence_level=confidence, method=use,
                            vectorized=True, rng=np.random.default_rng(seed))
        ci = res.confidence_interval
        if not (math.isfinite(ci.low) and math.isfinite(ci.high)):
            ci = sps.bootstrap(data, statistic, n_resamples=0, confidence_level=confidence, method="percentile",
                               vectorized=True, bootstrap_result=res).confidence_interval
    return (float(ci.low), float(ci.high))


def median_diff(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """median(b) - median(a) along ``axis``."""
    return np.median(b, axis=axis) - np.median(a, axis=axis)


def mean_diff(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean(b) - mean(a) along ``axis`` (the difference of rates of 0/1 values)."""
    return np.mean(b, axis=axis) - np.mean(a, axis=axis)


def _pairwise(a: np.ndarray, b: np.ndarray, axis: int) -> np.ndarray:
    """b_j - a_i for every pair, flattened into the last axis: (..., n_a * n_b)."""
    a = np.moveaxis(np.asarray(a, dtype=np.float64), axis, -1)
    b = np.moveaxis(np.asarray(b, dtype=np.float64), axis, -1)
    d = b[..., None, :] - a[..., :, None]
    return d.reshape(*d.shape[:-2], -1)


def hodges_lehmann(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """The Hodges-Lehmann shift of B against A: the median of b_j - a_i over all n_a n_b pairs (Hodges &
    Lehmann 1963), the location shift the Mann-Whitney test is about; along ``axis`` (vectorised)."""
    return np.median(_pairwise(a, b, axis), axis=-1)


def cliffs_delta(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """Cliff's delta of B against A: P(b > a) - P(b < a) over all pairs, in [-1, 1] (Cliff 1993); U_B / (n_a n_b)
    = (delta + 1) / 2."""
    return np.mean(np.sign(_pairwise(a, b, axis)), axis=-1)


# -- tests ---------------------------------------------------------------------------------------------------


def _doubled_midranks(pooled: np.ndarray) -> np.ndarray:
    """2 x the midrank of every value (integers: a tie group over ranks i..j gets i + j)."""
    return np.rint(2.0 * sps.rankdata(pooled, method="average")).astype(np.int64)


def rank_sum_distribution(scores: np.ndarray, n_b: int) -> np.ndarray:
    """counts[s] = how many of the C(N, n_b) subsets of ``scores`` (N non-negative integers) of size ``n_b`` sum
    to s: the exact permutation null of a rank sum with these (doubled mid-)ranks. float64 counts (exact below
    2^53, relative error ~1e-16 beyond)."""
    top = int(np.sort(scores)[::-1][:n_b].sum())
    dp = np.zeros((n_b + 1, top + 1))
    dp[0, 0] = 1.0
    for r in scores:
        r = int(r)
        if r > top:
            continue
        shifted = dp[:-1, : top + 1 - r].copy()  # subsets without this score, one element short
        dp[1:, r:] += shifted
    return dp[n_b]


def mann_whitney(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *, seed: int = 0
) -> tuple[str, float, float]:
    """(test name, U of B, two-sided p) of the Mann-Whitney test of B against A: exact conditional on the ties for
    up to :data:`EXACT_MAX_N` values, else a seeded permutation test; p = 1 when every value is equal, NaN when an
    arm is empty."""
    xa, xb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n_a, n_b = xa.size, xb.size
    if n_a == 0 or n_b == 0:
        return NO_TEST, math.nan, math.nan
    pooled = np.concatenate([xa, xb])
    scores = _doubled_midranks(pooled)
    w_b = int(scores[n_a:].sum())
    u_b = w_b / 2.0 - n_b * (n_b + 1) / 2.0
    if np.all(pooled == pooled[0]):
        return MW_EXACT, u_b, 1.0
    if n_a + n_b <= EXACT_MAX_N:
        counts = rank_sum_distribution(scores, n_b)
        total = counts.sum()
        lower, upper = counts[: w_b + 1].sum() / total, counts[w_b:].sum() / total
        return MW_EXACT, u_b, float(min(1.0, 2.0 * min(lower, upper)))
    rng = np.random.default_rng(seed)
    perms = np.argsort(rng.random((PERMUTATIONS, n_a + n_b)), axis=1)[:, :n_b]
    sums = scores[perms].sum(axis=1)
    lower = (1 + np.count_nonzero(sums <= w_b)) / (PERMUTATIONS + 1)
    upper = (1 + np.count_nonzero(sums >= w_b)) / (PERMUTATIONS + 1)
    return MW_PERMUTATION, u_b, float(min(1.0, 2.0 * min(lower, upper)))


def fisher(ok_a: int, n_a: int, ok_b: int, n_b: int) -> tuple[float, float]:
    """(B's ok count, two-sided p) of Fisher's exact test on B's and A's ok / not-ok counts: the count is the test's
    statistic, hypergeometric given the table's margins (the sample odds ratio is infinite at 0/5 against 5/5)."""
    res = sps.fisher_exact([[ok_b, n_b - ok_b], [ok_a, n_a - ok_a]], alternative="two-sided")
    return float(ok_b), float(res.pvalue)


def _median(x: np.ndarray) -> float:
    return float(np.median(x)) if x.size else math.nan


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if x.size else math.nan


def _finite(values: Sequence[float] | Sequence[bool]) -> np.ndarray:
    return np.asarray([float(v) for v in values if math.isfinite(float(v))], dtype=np.float64)


def pair_test(
    a: Sequence[float] | Sequence[bool],
    b: Sequence[float] | Sequence[bool],
    *,
    binary: bool,
    metric: str,
    effect: str = HL_SHIFT,
    arm_a: str = "",
    arm_b: str = "",
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> PairTest:
    """Arm B against arm A: Fisher's exact test and the difference of ok rates when ``binary`` (values are
    successes), else the exact Mann-Whitney test with Cliff's delta and the ``effect`` of :data:`VALUE_EFFECTS`:
    the Hodges-Lehmann shift (:data:`HL_SHIFT`), or median(B) - median(A) (:data:`MEDIAN_DIFF`); every effect
    with its bootstrap interval (:func:`bootstrap_ci`, ``seed`` for each). Non-finite values are left out; the
    test carries the medians (binary: the ok rates) of the values kept and the arms' labels."""
    if effect not in VALUE_EFFECTS:
        raise ValueError(f"unknown effect {effect!r} of a value test; one of {', '.join(VALUE_EFFECTS)}")
    xa, xb = _finite(a), _finite(b)
    n_a, n_b, nan = int(xa.size), int(xb.size), math.nan
    if binary:
        rate_a, rate_b = _mean(xa), _mean(xb)
        if not (n_a and n_b):
            test = PairTest(NO_TEST, metric, n_a, n_b, nan, nan, nan, RATE_DIFF, nan, nan, nan)
        else:
            count, p = fisher(int(xa.sum()), n_a, int(xb.sum()), n_b)
            low, high = bootstrap_ci(xa, xb, mean_diff, n_boot=n_boot, confidence=confidence, seed=seed)
            test = PairTest(FISHER, metric, n_a, n_b, count, p, p, RATE_DIFF, float(xb.mean() - xa.mean()), low,
                            high)  # fmt: skip
        return replace(test, median_a=rate_a, median_b=rate_b, arm_a=arm_a, arm_b=arm_b)
    med_a, med_b = _median(xa), _median(xb)
    name, u, p = mann_whitney(xa, xb, seed=seed)
    if name == NO_TEST:
        test = PairTest(NO_TEST, metric, n_a, n_b, u, p, p, effect, nan, nan, nan)
    else:
        value, stat_fn = ((med_b - med_a, median_diff) if effect == MEDIAN_DIFF
                          else (float(hodges_lehmann(xa, xb)), hodges_lehmann))  # fmt: skip
        low, high = bootstrap_ci(xa, xb, stat_fn, n_boot=n_boot, confidence=confidence, seed=seed)
        d_low, d_high = bootstrap_ci(xa, xb, cliffs_delta, n_boot=n_boot, confidence=confidence, seed=seed)
        test = PairTest(name, metric, n_a, n_b, u, p, p, effect, value, low, high, float(cliffs_delta(xa, xb)),
                        d_low, d_high)  # fmt: skip
    return replace(test, median_a=med_a, median_b=med_b, arm_a=arm_a, arm_b=arm_b)


# -- paired by scene -----------------------------------------------------------------------------------------


def signed_rank_distribution(scores: np.ndarray) -> np.ndarray:
    """counts[s] = how many of the 2^n sign assignments of ``scores`` (n non-negative integers, the doubled midranks
    of |d|) give a positive-rank sum of s: the exact null of Wilcoxon's W+ conditional on the ties."""
    top = int(scores.sum())
    counts = np.zeros(top + 1)
    counts[0] = 1.0
    for r in scores:
        r = int(r)
        shifted = counts[: top + 1 - r].copy()
        counts[r:] += shifted
    return counts


def wilcoxon_exact(d: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """(W+, two-sided p, attainable floor) of Wilcoxon's signed-rank test on the paired differences ``d``: zero
    differences are left out (Wilcoxon's convention), tied |d| get midranks, and the null distribution is exact
    over the 2^n sign flips (conditional on the ties). p = min(1, 2 min(P(W+ <= w), P(W+ >= w))); the floor is
    2 / 2^n, the p of n differences all of one sign (1 without a non-zero difference)."""
    x = np.asarray(d, dtype=np.float64)
    x = x[np.isfinite(x) & (x != 0)]
    if x.size == 0:
        return 0.0, 1.0, 1.0
    scores = np.rint(2.0 * sps.rankdata(np.abs(x), method="average")).astype(np.int64)
    w = int(scores[x > 0].sum())
    counts = signed_rank_distribution(scores)
    total = counts.sum()
    lower, upper = counts[: w + 1].sum() / total, counts[w:].sum() / total
    return w / 2.0, float(min(1.0, 2.0 * min(lower, upper))), float(min(1.0, 2.0 ** (1 - x.size)))


def mcnemar_exact(ok_a: Sequence[bool] | np.ndarray, ok_b: Sequence[bool] | np.ndarray) -> tuple[float, float, float]:
    """(scenes where only B is ok, two-sided p, attainable floor) of the exact McNemar test: the binomial test
    (p = 1/2) of the discordant scenes, those where one arm is ok and the other not; floor 2 / 2^n_discordant."""
    a, b = np.asarray(ok_a, dtype=bool), np.asarray(ok_b, dtype=bool)
    only_b, only_a = int(np.sum(b & ~a)), int(np.sum(a & ~b))
    n = only_a + only_b
    if n == 0:
        return 0.0, 1.0, 1.0
    p = float(sps.binomtest(only_b, n, 0.5, alternative="two-sided").pvalue)
    return float(only_b), min(1.0, p), float(min(1.0, 2.0 ** (1 - n)))


def mean_diff_of_pairs(d: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean paired difference along ``axis`` (the difference of ok rates of 0/1 values)."""
    return np.asarray(np.mean(d, axis=axis))


def median_of_pairs(d: np.ndarray, axis: int = -1) -> np.ndarray:
    """The median paired difference along ``axis``."""
    return np.asarray(np.median(d, axis=axis))


def paired_bootstrap_ci(
    d: np.ndarray, statistic: Callable[..., np.ndarray], *, n_boot: int = 2000, confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile interval of ``statistic(d, axis)`` over ``n_boot`` resamples of the scenes (the pairs) with
    replacement, seeded; (NaN, NaN) without a pair. The percentile interval, not BCa: with ten scenes and many
    equal differences the BCa acceleration is undefined as often as not, and one method for every row reads
    the same."""
    if d.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    resampled = d[rng.integers(0, d.size, size=(n_boot, d.size))]
    values = statistic(resampled, axis=1)
    tail = (1.0 - confidence) / 2.0
    return float(np.quantile(values, tail)), float(np.quantile(values, 1.0 - tail))


def paired_test(
    a: Sequence[float] | Sequence[bool],
    b: Sequence[float] | Sequence[bool],
    *,
    binary: bool,
    metric: str,
    arm_a: str = "",
    arm_b: str = "",
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> PairTest:
    """Arm B against arm A paired by scene: ``a[i]`` and ``b[i]`` are the two arms' values on scene i (one value
    a scene: the median of its reruns, or whether most of them were ok). ``binary``: the exact McNemar test with
    the difference of ok rates; else the exact Wilcoxon signed-rank test with the median of the paired
    differences b - a. Every effect has a bootstrap interval over scenes; scenes where either value is not finite
    are left out (n_pairs counts those kept). The test carries each arm's median (binary: its ok rate) of its
    finite per-scene values, a scene the other arm has no value on included, and the arms' labels."""
    xa = np.asarray([float(v) for v in a], dtype=np.float64)
    xb = np.asarray([float(v) for v in b], dtype=np.float64)
    if xa.shape != xb.shape:
        raise ValueError(f"paired values need one value a scene in each arm, got {xa.size} and {xb.size}")
    centre = _mean if binary else _median
    med_a, med_b = centre(xa[np.isfinite(xa)]), centre(xb[np.isfinite(xb)])
    keep = np.isfinite(xa) & np.isfinite(xb)
    xa, xb = xa[keep], xb[keep]
    n = int(xa.size)
    effect_name = PAIRED_RATE_DIFF if binary else PAIRED_MEDIAN
    if n == 0:
        return PairTest(NO_TEST, metric, 0, 0, math.nan, math.nan, math.nan, effect_name, math.nan, math.nan,
                        math.nan, design=PAIRED, median_a=med_a, median_b=med_b, arm_a=arm_a,
                        arm_b=arm_b)  # fmt: skip
    d = xb - xa
    stat_fn: Callable[..., np.ndarray]
    if binary:
        statistic, p, floor = mcnemar_exact(xa > 0.5, xb > 0.5)
        name, effect, stat_fn = MCNEMAR, float(d.mean()), mean_diff_of_pairs
    else:
        statistic, p, floor = wilcoxon_exact(d)
        name, effect, stat_fn = WILCOXON, float(np.median(d)), median_of_pairs
    low, high = paired_bootstrap_ci(d, stat_fn, n_boot=n_boot, confidence=confidence, seed=seed)
    return PairTest(name, metric, n, n, statistic, p, p, effect_name, effect, low, high, design=PAIRED,
                    n_pairs=n, floor=floor, median_a=med_a, median_b=med_b, arm_a=arm_a,
                    arm_b=arm_b)  # fmt: skip


def equivalent(test: PairTest, margin: float) -> bool | None:
    """Whether the test shows the two arms equivalent within +-``margin`` (the effect's unit): its interval lies
    inside the margin; None when the test has no interval. "No difference" is said only from this, never from a
    p above alpha."""
    if not (math.isfinite(test.ci_low) and math.isfinite(test.ci_high)):
        return None
    return -margin <= test.ci_low and test.ci_high <= margin


# -- multiplicity --------------------------------------------------------------------------------------------


def holm_adjust(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (Holm 1979): the i-th smallest of m finite p's becomes
    max_{k <= i} min(1, (m - k + 1) p_(k)); NaN stays NaN and does not count in m. Controls the family-wise error."""
    idx = [i for i, p in enumerate(p_values) if p is not None and math.isfinite(p)]
    order = sorted(idx, key=lambda i: p_values[i])
    m = len(order)
    adjusted = [math.nan] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


def holm_family(tests: Sequence[PairTest]) -> list[PairTest]:
    """The tests with ``p_holm`` set by Holm's adjustment over all of them (one family)."""
    adjusted = holm_adjust([t.p for t in tests])
    return [replace(t, p_holm=p) for t, p in zip(tests, adjusted)]


def untested(test: PairTest, alpha: float = 0.05) -> str | None:
    """Why ``test`` decides nothing, as "no test: REASON" (never "not significant"): it ran on no values (an arm
    or every scene without one), or its attainable floor is not below ``alpha`` (too few scenes, or no scene where
    the arms differ); None for a test that could reject."""
    if test.test == NO_TEST or not math.isfinite(test.p):
        if test.design == PAIRED:
            return "no test: no scene with a value in both arms"
        side = "A" if test.n_a == 0 else "B" if test.n_b == 0 else "either"
        return f"no test: arm {side} has no value" if side != "either" else "no test: no p"
    if test.design == PAIRED and test.floor >= 1.0:
        return f"no test: no scene of {test.n_pairs} where the arms differ"
    if math.isfinite(test.floor) and test.floor >= alpha:
        return (f"no test: the smallest p {test.n_pairs} scene(s) allow is {test.floor:.2g}, not below {alpha:g}"
                if test.n_pairs else f"no test: the smallest attainable p is {test.floor:.2g}")
    return None


def finding(test: PairTest, alpha: float = 0.05, *, adjusted: bool = True, margin: float | None = None,
            reason: str = "") -> str:
    """What a test shows, in the words every table uses: "no test: REASON" when it decides nothing
    (:func:`untested`, or ``reason`` for a test that did not run); "significant" (the Holm-adjusted p below alpha,
    or the unadjusted p when ``adjusted`` is False, said so); "no difference within +-margin" only when the
    effect's interval lies inside ``margin`` (:func:`equivalent`); otherwise "not shown (inconclusive)". Never
    "n.s."."""
    if reason and (test.test == NO_TEST or not math.isfinite(test.p)):
        return f"no test: {reason}"
    why = untested(test, alpha)
    if why is not None:
        return why
    p = test.p_holm if adjusted else test.p
    if p < alpha:
        return Verdict.SIGNIFICANT if adjusted else f"p < {alpha:g} (unadjusted)"
    if margin is not None and equivalent(test, margin):
        return f"no difference within +-{margin:g}"
    return "not shown (inconclusive)" if margin is not None else "not shown (inconclusive; no margin stated)"


def direction(test: PairTest, alpha: float = 0.05, *, holm: bool, higher_is_better: bool | None) -> Verdict:
    """The direction word of B against A: "not shown" unless the test's p (its Holm-adjusted p when ``holm``) is
    below ``alpha`` and its effect is not zero; then "B better" or "B worse" by the sign of the effect and whether
    a higher value is better, or "B higher" / "B lower" for a metric without a direction (``higher_is_better``
    None)."""
    p = test.p_holm if holm else test.p
    if not (math.isfinite(p) and p < alpha) or not math.isfinite(test.effect) or test.effect == 0:
        return Verdict.NOT_SHOWN
    if higher_is_better is None:
        return Verdict.B_HIGHER if test.effect > 0 else Verdict.B_LOWER
    return Verdict.B_BETTER if (test.effect > 0) == higher_is_better else Verdict.B_WORSE


def significance(p_holm: float, alpha: float = 0.05, adjusted: bool = True) -> str:
    """"significant" when the Holm-adjusted p is below alpha, "not significant" otherwise, "n/a" for a p that is
    not finite. ``adjusted`` False (a family left unadjusted on request): "p < alpha (unadjusted)" or "n.s."."""
    if p_holm is None or not math.isfinite(p_holm):
        return Verdict.NOT_APPLICABLE
    if not adjusted:
        return f"p < {alpha:g} (unadjusted)" if p_holm < alpha else "n.s. (unadjusted)"
    return Verdict.SIGNIFICANT if p_holm < alpha else Verdict.NOT_SIGNIFICANT
