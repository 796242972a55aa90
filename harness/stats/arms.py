"""Statistics across repeats: per-arm medians and IQRs, success rates, and pairwise arm comparisons.

Pure numpy/scipy. SLAM is nondeterministic run to run, so an arm is a sample of repeats, never one number:
- per arm and metric: median, quartiles (linear interpolation, numpy's default), IQR, n;
- success rate: the fraction of repeats whose status is ok and whose tracked fraction reaches the threshold;
- pairwise: every p-value, effect size and interval comes from :func:`harness.stats.pairtest.pair_test`
  (Fisher's exact test and the difference of ok rates for successes; the exact Mann-Whitney test with the
  Hodges-Lehmann shift and Cliff's delta for values), beside the difference of medians (B - A) with its bootstrap
  CI. A verdict ("B better", "B worse", "B higher", "B lower") is given only when p < alpha, on the Holm-adjusted p
  over the family where asked (:func:`compare_arms`, the study's verdicts); otherwise "not shown".
- arms that share >= 2 scenes are compared paired by scene (:func:`compare_by_scene`): one value per arm and scene
  (:func:`scene_value`, :func:`scene_ok`), McNemar and Wilcoxon signed-rank on the common scenes.
  With 2 repeats per arm no difference can be significant (the smallest exact two-sided p is 1/3).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from harness.stats.pairtest import BCA_MIN_N as BCA_MIN_N  # re-exported: part of the API
from harness.stats.pairtest import (
    INDEPENDENT,
    BootstrapMethod,
    PairTest,
    finding,
    holm_family,
    median_diff,
    pair_test,
    paired_test,
    significance,
)
from harness.stats.pairtest import bootstrap_ci as bootstrap_ci  # re-exported: part of the API
from harness.stats.pairtest import holm_adjust as holm_adjust  # re-exported: part of the API
from harness.stats.verdict import Verdict


@dataclass(frozen=True)
class Sample:
    """One repeat of one arm as the statistics see it."""

    arm_id: str
    status: str
    metrics: Mapping[str, float]
    success: bool
    scene: str = ""  # the scene of its family ("" when unknown): arms sharing >= 2 scenes are compared paired


def scene_value(values: Iterable[float | None]) -> float:
    """One arm's value on one scene: the median of the finite values of its reruns (NaN when none). Reruns of one
    scene are summarised, never treated as replicates of a comparison."""
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def scene_ok(oks: Sequence[bool]) -> bool:
    """One arm's outcome on one scene: ok when a strict majority of its finished runs were (1 of 2 is not)."""
    return 2 * sum(bool(v) for v in oks) > len(oks)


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
    """Arm B against arm A on one metric; ``diff`` = median(B) - median(A) with its bootstrap CI; ``test`` the
    p-value's test with its effect size and interval (:class:`harness.stats.pairtest.PairTest`)."""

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
    verdict: Verdict
    test: PairTest | None = None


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
    return bootstrap_ci(a, b, median_diff, n_boot=n_boot, confidence=confidence, seed=seed, method=method)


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
    """The exact Mann-Whitney test (:func:`pair_test`) and a bootstrap CI of the median difference B - A, with a
    verdict if p < alpha (this comparison alone; :func:`compare_arms` judges a family)."""
    xa = [float(v) for v in a if math.isfinite(v)]
    xb = [float(v) for v in b if math.isfinite(v)]
    med_a = float(np.median(xa)) if xa else math.nan
    med_b = float(np.median(xb)) if xb else math.nan
    test = pair_test(xa, xb, binary=False, metric=metric, n_boot=n_boot, seed=seed)
    low, high = bootstrap_median_diff_ci(xa, xb, n_boot=n_boot, seed=seed)
    significant = bool(math.isfinite(test.p) and test.p < alpha)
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
        u_statistic=test.statistic,
        p_value=test.p,
        p_holm=test.p,
        significant=significant,
        verdict=_verdict(med_b - med_a, significant, higher_is_better),
        test=test,
    )


def compare_success(
    a: Sequence[bool], b: Sequence[bool], *, arm_a: str = "A", arm_b: str = "B", alpha: float = 0.05,
    n_boot: int = 2000, seed: int = 0,
) -> Comparison:
    """Success rates of two arms: Fisher's exact test on the 2x2 table and a 95 % bootstrap CI of rate(B) - rate(A)
    (:func:`pair_test`)."""
    test = pair_test([float(v) for v in a], [float(v) for v in b], binary=True, metric="success_rate",
                     n_boot=n_boot, seed=seed)  # fmt: skip
    ra = float(np.mean(a)) if len(a) else math.nan
    rb = float(np.mean(b)) if len(b) else math.nan
    significant = bool(math.isfinite(test.p) and test.p < alpha)
    return Comparison(arm_a, arm_b, "success_rate", test.n_a, test.n_b, ra, rb, rb - ra, test.ci_low, test.ci_high,
                      math.nan, test.p, test.p, significant, _verdict(rb - ra, significant, True), test)  # fmt: skip


@dataclass(frozen=True)
class FeatureVerdict:
    """Arm B (the larger value of ``param``) against arm A on one system and dataset: Fisher's exact test on the ok
    counts and the Mann-Whitney test on each metric (``tests``, the first Fisher's); the flat fields repeat the ok
    test and the first metric's (``metric``, by default tracked fraction). The verdicts are said from the
    Holm-adjusted p over the family the verdict was judged in (``holm``; unadjusted only on request)."""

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
    metric: str = "tracked_fraction"
    fisher_p_holm: float = math.nan
    mannwhitney_p_holm: float = math.nan
    holm: bool = True
    tests: tuple[PairTest, ...] = ()
    design: str = INDEPENDENT  # "paired" by scene, "independent" (reruns of one scene) or "none"
    n_pairs: int = 0  # common scenes of a paired verdict
    reason: str = ""  # why there is no test, or "reruns of one scene (NAME)" for the independent design
    words: tuple[str, ...] = ()  # per test, what it shows (harness.stats.pairtest.finding)

    def test(self, metric: str) -> PairTest | None:
        """The test on ``metric`` ("success_rate" for Fisher's), None when it was not tested."""
        return next((t for t in self.tests if t.metric == metric), None)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FeatureVerdict:
        """Rebuild from :func:`dataclasses.asdict` output read back from JSON (null for NaN); files written before
        the tests were kept give an empty ``tests``."""
        floats = {name for name, f in cls.__dataclass_fields__.items() if f.type in ("float", float)}
        tests = tuple(PairTest(**t) for t in data.get("tests") or ())  # PairTest reads null as NaN
        known = set(cls.__dataclass_fields__) - {"tests", "words"}
        fields: dict[str, Any] = {k: math.nan if v is None and k in floats else v
                                  for k, v in data.items() if k in known}
        fields["words"] = tuple(data.get("words") or ())
        return cls(**fields, tests=tests)


def feature_verdict(
    ok_a: int, n_a: int, ok_b: int, n_b: int,
    values: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
    *, alpha: float = 0.05, holm: bool = True, system: str = "", dataset: str = "", param: str = "",
    value_a: Any = None, value_b: Any = None, n_boot: int = 2000, seed: int = 0,
) -> FeatureVerdict:
    """Fisher's exact test on ok_a of n_a against ok_b of n_b, and the exact Mann-Whitney test on each metric of
    ``values`` (name -> (A's values, B's values); the first is the verdict's ``metric``), judged as a family of its
    own (Holm over these tests; :func:`adjust_verdicts` judges several verdicts as one family)."""
    values = dict(values or {"tracked_fraction": ((), ())})
    tests = [pair_test([1.0] * ok_a + [0.0] * (n_a - ok_a), [1.0] * ok_b + [0.0] * (n_b - ok_b), binary=True,
                       metric="success_rate", n_boot=n_boot, seed=seed)]  # fmt: skip
    for metric, (va, vb) in values.items():
        tests.append(pair_test([float(v) for v in va], [float(v) for v in vb], binary=False, metric=metric,
                               n_boot=n_boot, seed=seed))  # fmt: skip
    metric, (va, vb) = next(iter(values.items()))
    fa = [float(v) for v in va if math.isfinite(float(v))]
    fb = [float(v) for v in vb if math.isfinite(float(v))]
    base = FeatureVerdict(
        system=system, dataset=dataset, param=param, value_a=value_a, value_b=value_b,
        ok_a=ok_a, n_a=n_a, ok_b=ok_b, n_b=n_b, fisher_p=tests[0].p, fisher_verdict="",
        median_tracked_a=float(np.median(fa)) if fa else math.nan,
        median_tracked_b=float(np.median(fb)) if fb else math.nan,
        mannwhitney_p=tests[1].p, mannwhitney_verdict="", metric=metric, holm=holm, tests=tuple(tests),
    )
    return adjust_verdicts([base], alpha=alpha, holm=holm)[0]


def adjust_verdicts(verdicts: Sequence[FeatureVerdict], *, alpha: float = 0.05, holm: bool = True,
                    margins: Mapping[str, float] | None = None) -> list[FeatureVerdict]:
    """The verdicts judged as one family: Holm's adjustment over every test of every verdict, each verdict's
    wording from its adjusted p (``holm`` False: from the unadjusted p, and said to be so); ``words`` per test by
    :func:`harness.stats.pairtest.finding` with the metric's equivalence margin from ``margins``."""
    margins = margins or {}
    flat = [t for v in verdicts for t in v.tests]
    adjusted = holm_family(flat) if holm else flat
    out, k = [], 0
    for v in verdicts:
        mine = tuple(adjusted[k : k + len(v.tests)])
        k += len(v.tests)
        fisher, first = mine[0], mine[1]
        out.append(replace(
            v, tests=mine, holm=holm, fisher_p_holm=fisher.p_holm, mannwhitney_p_holm=first.p_holm,
            fisher_verdict=significance(fisher.p_holm, alpha, holm),
            mannwhitney_verdict=significance(first.p_holm, alpha, holm),
            words=tuple(finding(t, alpha, adjusted=holm, margin=margins.get(t.metric), reason=v.reason)
                        for t in mine),
        ))  # fmt: skip
    return out


MIN_SCENES = 2
"""Fewest common scenes for arms to be compared paired by scene."""


def compare_by_scene(
    a: Sequence[Sample], b: Sequence[Sample], metrics: Sequence[str], *, arm_a: str, arm_b: str,
    directions: Mapping[str, bool | None], alpha: float = 0.05, n_boot: int = 2000, seed: int = 0,
) -> list[Comparison]:
    """Arm B against arm A paired by scene (one value per arm and scene: :func:`scene_value`, :func:`scene_ok`),
    on the scenes both have, when there are at least :data:`MIN_SCENES`: McNemar on ok, Wilcoxon on each metric
    (:func:`harness.stats.pairtest.paired_test`); ``diff`` and its interval are the paired effect. [] when the
    arms share fewer scenes (the caller then compares the runs as independent samples)."""
    sa, sb = _by_scene(a), _by_scene(b)
    common = [k for k in sa if k and k in sb]
    if len(common) < MIN_SCENES:
        return []
    pairs = [("success_rate", [float(scene_ok([s.success for s in sa[k]])) for k in common],
              [float(scene_ok([s.success for s in sb[k]])) for k in common], True)]
    for m in metrics:
        pairs.append((m, [scene_value(_value(s.metrics.get(m)) for s in sa[k]) for k in common],
                      [scene_value(_value(s.metrics.get(m)) for s in sb[k]) for k in common], False))
    out = []
    for metric, va, vb, binary in pairs:
        test = paired_test(va, vb, binary=binary, metric=metric, n_boot=n_boot, seed=seed)
        significant = bool(math.isfinite(test.p) and test.p < alpha)
        direction = True if binary else directions.get(metric)
        out.append(Comparison(arm_a, arm_b, metric, test.n_a, test.n_b, scene_value(va), scene_value(vb),
                              test.effect, test.ci_low, test.ci_high, test.statistic, test.p, test.p, significant,
                              _verdict(test.effect, significant, direction), test))  # fmt: skip
    return out


def _by_scene(samples: Sequence[Sample]) -> dict[str, list[Sample]]:
    out: dict[str, list[Sample]] = {}
    for s in samples:
        out.setdefault(s.scene, []).append(s)
    return out


def _verdict(diff: float, significant: bool, higher_is_better: bool | None) -> Verdict:
    if not significant or not math.isfinite(diff) or diff == 0:
        return Verdict.NOT_SHOWN
    if higher_is_better is None:
        return Verdict.B_HIGHER if diff > 0 else Verdict.B_LOWER
    better = (diff > 0) == higher_is_better
    return Verdict.B_BETTER if better else Verdict.B_WORSE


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
        paired = compare_by_scene(by_arm.get(a.arm_id, []), by_arm.get(b.arm_id, []), metrics, arm_a=a.arm_id,
                                  arm_b=b.arm_id, directions=directions, alpha=alpha, n_boot=n_boot, seed=seed)
        if paired:
            out += paired
            continue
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
    adjusted = holm_adjust([c.p_value for c in out])  # the sweep's family: every comparison of the report
    final = []
    for c, p_adj in zip(out, adjusted):
        significant = bool(math.isfinite(p_adj) and p_adj < alpha) if holm else c.significant
        final.append(
            replace(
                c, p_holm=p_adj, significant=significant,
                test=replace(c.test, p_holm=p_adj) if c.test is not None else None,
                verdict=_verdict(c.diff, significant, True if c.metric == "success_rate" else directions.get(c.metric)),
            )
        )
    return final


def _value(value: object) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    return None
