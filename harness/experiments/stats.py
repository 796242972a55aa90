"""Statistics across repeats: per-arm medians and IQRs, success rates, and pairwise arm comparisons.

Pure numpy/scipy. SLAM is nondeterministic run to run, so an arm is a sample of repeats, never one number:
- per arm and metric: median, quartiles (linear interpolation, numpy's default), IQR, n;
- success rate: the fraction of repeats whose status is ok and whose tracked fraction reaches the threshold;
- pairwise: the two-sided Mann-Whitney U test (scipy.stats.mannwhitneyu; exact p for small samples without ties)
  and a seeded bootstrap confidence interval of the difference of medians (B - A) by scipy.stats.bootstrap: BCa
  (bias-corrected and accelerated) where each arm has >= 3 values, percentile otherwise (see
  :func:`bootstrap_ci`). A verdict ("B better", "B worse", "B higher", "B lower") is given only when p < alpha;
  otherwise "n.s.".
  With 2 repeats per arm no difference can be significant (the smallest exact two-sided p is 1/3).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy import stats as sps


@dataclass(frozen=True)
class Sample:
    """One repeat of one arm as the statistics see it."""

    arm_id: str
    status: str
    metrics: Mapping[str, float]
    success: bool


@dataclass(frozen=True)
class MetricSummary:
    """Median and quartiles of one metric over an arm's repeats that reported it (finite values only)."""

    n: int
    median: float
    q1: float
    q3: float
    values: tuple[float, ...]

    @property
    def iqr(self) -> float:
        return self.q3 - self.q1

    @property
    def robust_sigma(self) -> float:
        """IQR / c(n): an estimate of the standard deviation that is unbiased for normal samples of this size
        (c(n) = E[sample IQR] of n standard normal values; c -> 1.349 for large n, c(3) = 0.85, c(5) = 0.99)."""
        return self.iqr / iqr_consistency(self.n) if self.n >= 2 else 0.0


@dataclass(frozen=True)
class ArmSummary:
    """One arm: repeat count, success rate, status counts and the summary of every metric."""

    arm_id: str
    n_runs: int
    n_success: int
    status_counts: Mapping[str, int]
    metrics: Mapping[str, MetricSummary]

    @property
    def success_rate(self) -> float:
        return self.n_success / self.n_runs if self.n_runs else math.nan


@dataclass(frozen=True)
class Comparison:
    """Arm B against arm A on one metric; ``diff`` = median(B) - median(A) with its bootstrap CI."""

    arm_a: str
    arm_b: str
    metric: str
    n_a: int
    n_b: int
    median_a: float
    median_b: float
    diff: float
    ci_low: float
    ci_high: float
    u_statistic: float
    p_value: float
    p_holm: float
    significant: bool
    verdict: str


@functools.lru_cache(maxsize=256)
def iqr_consistency(n: int, reps: int = 40000) -> float:
    """E[IQR] of ``n`` standard normal values with numpy's (linear) quartiles, by a seeded Monte Carlo (exact
    enough: relative standard error < 0.5 %); 1.349 (the population IQR) for n > 200."""
    if n < 2:
        return math.nan
    if n > 200:
        return 1.3489795
    reps = min(reps, 2_000_000 // n)
    x = np.random.default_rng(12345 + n).standard_normal((reps, n))
    q1, q3 = np.percentile(x, [25.0, 75.0], axis=1)
    return float(np.mean(q3 - q1))


def summarise_metric(values: Iterable[float | None]) -> MetricSummary:
    """Median and quartiles of the finite values (NaN fields when there are none)."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    if arr.size == 0:
        return MetricSummary(0, math.nan, math.nan, math.nan, ())
    q1, med, q3 = np.percentile(arr, [25.0, 50.0, 75.0])
    return MetricSummary(int(arr.size), float(med), float(q1), float(q3), tuple(float(v) for v in arr))


def summarise_arms(samples: Iterable[Sample], metrics: Sequence[str] | None = None) -> dict[str, ArmSummary]:
    """Group samples by arm (first-seen order) and summarise; ``metrics`` None means every numeric metric seen."""
    by_arm: dict[str, list[Sample]] = {}
    for s in samples:
        by_arm.setdefault(s.arm_id, []).append(s)
    names = list(metrics) if metrics is not None else numeric_metric_names(s for g in by_arm.values() for s in g)
    out: dict[str, ArmSummary] = {}
    for arm_id, group in by_arm.items():
        counts: dict[str, int] = {}
        for s in group:
            counts[s.status] = counts.get(s.status, 0) + 1
        out[arm_id] = ArmSummary(
            arm_id=arm_id,
            n_runs=len(group),
            n_success=sum(1 for s in group if s.success),
            status_counts=counts,
            metrics={m: summarise_metric(_value(s.metrics.get(m)) for s in group) for m in names},
        )
    return out


def numeric_metric_names(samples: Iterable[Sample]) -> list[str]:
    """Names of metrics with at least one finite numeric value, in first-seen order."""
    names: dict[str, None] = {}
    for s in samples:
        for key, value in s.metrics.items():
            v = _value(value)
            if v is not None and math.isfinite(v):
                names.setdefault(key, None)
    return list(names)


BootstrapMethod = Literal["BCa", "percentile"]

BCA_MIN_N = 3
"""Smallest sample (per group) given a BCa interval; smaller ones get the percentile interval."""


def _median_diff(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(b, axis=axis) - np.median(a, axis=axis)


def _mean_diff(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(b, axis=axis) - np.mean(a, axis=axis)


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


def bootstrap_median_diff_ci(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    method: BootstrapMethod = "BCa",
) -> tuple[float, float]:
    """Seeded bootstrap CI of median(b) - median(a): BCa where the sample allows, else percentile
    (:func:`bootstrap_ci`)."""
    return bootstrap_ci(a, b, _median_diff, n_boot=n_boot, confidence=confidence, seed=seed, method=method)


def compare_samples(
    a: Sequence[float],
    b: Sequence[float],
    *,
    arm_a: str = "A",
    arm_b: str = "B",
    metric: str = "metric",
    higher_is_better: bool | None = None,
    alpha: float = 0.05,
    n_boot: int = 2000,
    seed: int = 0,
) -> Comparison:
    """Mann-Whitney U (two-sided) and a bootstrap CI of the median difference B - A, with a verdict if p < alpha."""
    xa = [float(v) for v in a if math.isfinite(v)]
    xb = [float(v) for v in b if math.isfinite(v)]
    med_a = float(np.median(xa)) if xa else math.nan
    med_b = float(np.median(xb)) if xb else math.nan
    if len(xa) >= 1 and len(xb) >= 1 and len(set(xa) | set(xb)) > 1:
        res = sps.mannwhitneyu(xb, xa, alternative="two-sided", method="auto")
        u, p = float(res.statistic), float(res.pvalue)
    else:  # no data, or every value identical: no evidence of a difference
        u, p = math.nan, 1.0 if xa and xb else math.nan
    low, high = bootstrap_median_diff_ci(xa, xb, n_boot=n_boot, seed=seed)
    significant = bool(math.isfinite(p) and p < alpha)
    return Comparison(
        arm_a=arm_a,
        arm_b=arm_b,
        metric=metric,
        n_a=len(xa),
        n_b=len(xb),
        median_a=med_a,
        median_b=med_b,
        diff=med_b - med_a,
        ci_low=low,
        ci_high=high,
        u_statistic=u,
        p_value=p,
        p_holm=p,
        significant=significant,
        verdict=_verdict(med_b - med_a, significant, higher_is_better),
    )


def compare_success(
    a: Sequence[bool], b: Sequence[bool], *, arm_a: str = "A", arm_b: str = "B", alpha: float = 0.05,
    n_boot: int = 2000, seed: int = 0,
) -> Comparison:
    """Success rates of two arms: Fisher's exact test on the 2x2 table and a 95 % bootstrap CI of rate(B) - rate(A)
    (:func:`bootstrap_ci`)."""
    xa = np.asarray(a, dtype=float)
    xb = np.asarray(b, dtype=float)
    ra = float(xa.mean()) if xa.size else math.nan
    rb = float(xb.mean()) if xb.size else math.nan
    if xa.size and xb.size:
        table = [[int(xb.sum()), int(xb.size - xb.sum())], [int(xa.sum()), int(xa.size - xa.sum())]]
        res = sps.fisher_exact(table, alternative="two-sided")
        p, u = float(res.pvalue), math.nan
        low, high = bootstrap_ci(xa, xb, _mean_diff, n_boot=n_boot, seed=seed)
    else:
        p = u = low = high = math.nan
    significant = bool(math.isfinite(p) and p < alpha)
    return Comparison(arm_a, arm_b, "success_rate", int(xa.size), int(xb.size), ra, rb, rb - ra, low, high, u, p, p,
                      significant, _verdict(rb - ra, significant, True))


@dataclass(frozen=True)
class FeatureVerdict:
    """Arm B (the larger value of ``param``) against arm A on one system and dataset."""

    system: str
    dataset: str
    param: str
    value_a: Any
    value_b: Any
    ok_a: int
    n_a: int
    ok_b: int
    n_b: int
    fisher_p: float
    fisher_verdict: str
    median_tracked_a: float
    median_tracked_b: float
    mannwhitney_p: float
    mannwhitney_verdict: str


def feature_verdict(
    ok_a: int, n_a: int, ok_b: int, n_b: int, tracked_a: Sequence[float] = (), tracked_b: Sequence[float] = (),
    *, alpha: float = 0.05, system: str = "", dataset: str = "", param: str = "", value_a: Any = None,
    value_b: Any = None,
) -> FeatureVerdict:
    """Fisher's exact test (two-sided) on ok_a of n_a against ok_b of n_b, and the Mann-Whitney U test on the
    tracked fractions; each verdict "significant" only at p < alpha."""
    success = compare_success([True] * ok_a + [False] * (n_a - ok_a), [True] * ok_b + [False] * (n_b - ok_b),
                              alpha=alpha)
    mw = compare_samples(list(tracked_a), list(tracked_b), metric="tracked_fraction", alpha=alpha)
    return FeatureVerdict(
        system=system, dataset=dataset, param=param, value_a=value_a, value_b=value_b,
        ok_a=ok_a, n_a=n_a, ok_b=ok_b, n_b=n_b,
        fisher_p=success.p_value, fisher_verdict=significance(success.p_value, alpha),
        median_tracked_a=mw.median_a, median_tracked_b=mw.median_b,
        mannwhitney_p=mw.p_value, mannwhitney_verdict=significance(mw.p_value, alpha),
    )


def _verdict(diff: float, significant: bool, higher_is_better: bool | None) -> str:
    if not significant or not math.isfinite(diff) or diff == 0:
        return "n.s."
    if higher_is_better is None:
        return "B higher" if diff > 0 else "B lower"
    better = (diff > 0) == higher_is_better
    return "B better" if better else "B worse"


def holm_adjust(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (NaN stays NaN), controlling the family-wise error over all comparisons."""
    idx = [i for i, p in enumerate(p_values) if math.isfinite(p)]
    order = sorted(idx, key=lambda i: p_values[i])
    m = len(order)
    adjusted = [math.nan] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


@dataclass(frozen=True)
class ArmKey:
    """What makes an arm: used to pick pairs that differ in exactly one factor."""

    arm_id: str
    system: str
    dataset: str
    params: Mapping[str, object] = field(default_factory=dict)

    def factors(self) -> dict[str, object]:
        return {"system": self.system, **{f"param:{k}": repr(v) for k, v in self.params.items()}}


def one_factor_pairs(arms: Sequence[ArmKey]) -> list[tuple[ArmKey, ArmKey]]:
    """Pairs of arms on the same dataset that differ in exactly one factor (the system or one parameter)."""
    pairs = []
    for i, a in enumerate(arms):
        for b in arms[i + 1 :]:
            if a.dataset != b.dataset:
                continue
            fa, fb = a.factors(), b.factors()
            differing = [k for k in set(fa) | set(fb) if fa.get(k) != fb.get(k)]
            if len(differing) == 1:
                pairs.append((a, b))
    return pairs


def compare_arms(
    samples: Iterable[Sample],
    arms: Sequence[ArmKey],
    metrics: Sequence[str],
    *,
    directions: Mapping[str, bool | None] | None = None,
    alpha: float = 0.05,
    n_boot: int = 2000,
    seed: int = 0,
    holm: bool = False,
) -> list[Comparison]:
    """Compare every one-factor pair of arms on every metric; ``holm`` makes significance use Holm-adjusted p."""
    by_arm: dict[str, list[Sample]] = {}
    for s in samples:
        by_arm.setdefault(s.arm_id, []).append(s)
    directions = directions or {}
    out: list[Comparison] = []
    for a, b in one_factor_pairs(arms):
        out.append(
            compare_success([s.success for s in by_arm.get(a.arm_id, [])],
                            [s.success for s in by_arm.get(b.arm_id, [])],
                            arm_a=a.arm_id, arm_b=b.arm_id, alpha=alpha, n_boot=n_boot, seed=seed)
        )
        for metric in metrics:
            va = [v for v in (_value(s.metrics.get(metric)) for s in by_arm.get(a.arm_id, [])) if v is not None]
            vb = [v for v in (_value(s.metrics.get(metric)) for s in by_arm.get(b.arm_id, [])) if v is not None]
            out.append(
                compare_samples(
                    va, vb, arm_a=a.arm_id, arm_b=b.arm_id, metric=metric,
                    higher_is_better=directions.get(metric), alpha=alpha, n_boot=n_boot, seed=seed,
                )
            )
    adjusted = holm_adjust([c.p_value for c in out])
    final = []
    for c, p_adj in zip(out, adjusted):
        significant = bool(math.isfinite(p_adj) and p_adj < alpha) if holm else c.significant
        final.append(
            Comparison(
                **{**c.__dict__, "p_holm": p_adj, "significant": significant,
                   "verdict": _verdict(c.diff, significant,
                                       True if c.metric == "success_rate" else directions.get(c.metric))}
            )
        )
    return final


def _value(value: object) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    return None


def significance(p_value: float, alpha: float = 0.05) -> str:
    """"significant" only when p < alpha, "not significant" otherwise, "n/a" for a p-value that is not finite."""
    if p_value is None or not math.isfinite(p_value):
        return "n/a"
    return "significant" if p_value < alpha else "not significant"
