"""Statistics across repeats: per-arm medians and IQRs, success rates, and pairwise arm comparisons.

Pure numpy/scipy. SLAM is nondeterministic run to run, so an arm is a sample of repeats, never one number:
- per arm and metric: median, quartiles (linear interpolation, numpy's default), IQR, n;
- success rate: the fraction of repeats whose status is ok and whose tracked fraction reaches the threshold;
- pairwise: a comparison is a :class:`harness.stats.pairtest.PairTest` (:func:`compare_arms`), which carries the
  medians it compared beside its p-value, effect size and interval (Fisher's exact test and the difference of ok
  rates for successes; the exact Mann-Whitney test with the Hodges-Lehmann shift and Cliff's delta for values). A
  verdict ("B better", "B worse", "B higher", "B lower") is given only when p < alpha, on the Holm-adjusted p over
  the family where asked (:func:`comparison_verdict`, the study's verdicts); otherwise "not shown".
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
    NO_TEST,
    PairTest,
    direction,
    finding,
    holm_family,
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


#: The keys of a verdict in ``study.json`` and ``failure_map.json``, in their order: the fields, and the flat copies
#: of its first two tests (the ok test and the first metric's) that the files have always held.
VERDICT_KEYS = (
    "system", "dataset", "param", "value_a", "value_b", "ok_a", "n_a", "ok_b", "n_b", "fisher_p", "fisher_verdict",
    "median_tracked_a", "median_tracked_b", "mannwhitney_p", "mannwhitney_verdict", "metric", "fisher_p_holm",
    "mannwhitney_p_holm", "holm", "tests", "design", "n_pairs", "reason", "words",
)


@dataclass(frozen=True)
class FeatureVerdict:
    """Arm B (the larger value of ``param``) against arm A on one system and dataset: the ok test (Fisher's, or
    McNemar's paired by scene) and a test on each metric (``tests``, the ok test first, then the verdict's
    ``metric``). The ok counts are of runs (scenes when paired); everything else said of a test is read from it:
    the ``fisher_*`` and ``mannwhitney_*`` properties (the names the files have always used, whatever the test)
    are the first two tests', judged at ``alpha`` from the Holm-adjusted p over the family the verdict was judged
    in (``holm``; unadjusted only on request)."""

    system: str
    dataset: str
    param: str
    value_a: Any
    value_b: Any
    ok_a: int
    n_a: int
    ok_b: int
    n_b: int
    holm: bool = True
    tests: tuple[PairTest, ...] = ()
    design: str = INDEPENDENT  # "paired" by scene, "independent" (reruns of one scene) or "none"
    n_pairs: int = 0  # common scenes of a paired verdict
    reason: str = ""  # why there is no test, or "reruns of one scene (NAME)" for the independent design
    words: tuple[str, ...] = ()  # per test, what it shows (harness.stats.pairtest.finding)
    alpha: float = 0.05  # the level the verdicts are said at (not in the files: the experiment's)

    def test(self, metric: str) -> PairTest | None:
        """The test on ``metric`` ("success_rate" for the ok test), None when it was not tested."""
        return next((t for t in self.tests if t.metric == metric), None)

    def _nth(self, i: int) -> PairTest:
        if len(self.tests) <= i:
            nan = math.nan
            return PairTest(NO_TEST, "tracked_fraction", 0, 0, nan, nan, nan, "", nan, nan, nan)
        return self.tests[i]

    @property
    def metric(self) -> str:
        """The verdict's metric: its first metric test's (tracked fraction by default)."""
        return self._nth(1).metric

    @property
    def fisher_p(self) -> float:
        return self._nth(0).p

    @property
    def fisher_p_holm(self) -> float:
        return self._nth(0).p_holm

    @property
    def fisher_verdict(self) -> str:
        return significance(self.fisher_p_holm, self.alpha, self.holm) if self.tests else ""

    @property
    def mannwhitney_p(self) -> float:
        return self._nth(1).p

    @property
    def mannwhitney_p_holm(self) -> float:
        return self._nth(1).p_holm

    @property
    def mannwhitney_verdict(self) -> str:
        return significance(self.mannwhitney_p_holm, self.alpha, self.holm) if self.tests else ""

    @property
    def median_tracked_a(self) -> float:
        return self._nth(1).median_a

    @property
    def median_tracked_b(self) -> float:
        return self._nth(1).median_b

    def to_dict(self) -> dict[str, Any]:
        """The verdict as the files hold it (:data:`VERDICT_KEYS`): the fields, the first two tests' numbers flat,
        and the tests without the description of their inputs (the first metric's medians are the flat
        ``median_tracked_a``/``_b``); NaN kept (:func:`harness.experiments.document.json_safe` writes null)."""
        out = {k: getattr(self, k) for k in VERDICT_KEYS}
        out["tests"] = tuple(t.to_dict(described=False) for t in self.tests)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, alpha: float = 0.05) -> FeatureVerdict:
        """Rebuild from :meth:`to_dict` output read back from JSON (null for NaN), judged at ``alpha``. What the
        files do not hold of the tests is restored where it is known: the ok rates from the counts, the first
        metric's medians from the flat keys, the labels "param=value" (the medians of a further metric stay NaN).
        Files written before the tests were kept give an empty ``tests``."""
        own = {f for f in cls.__dataclass_fields__} - {"tests", "words", "alpha"}
        fields: dict[str, Any] = {k: v for k, v in data.items() if k in own}
        param = fields.get("param") or ""
        labels = (f"{param}={fields.get('value_a')}", f"{param}={fields.get('value_b')}") if param else ("", "")
        tests = [replace(PairTest.from_dict(t), arm_a=labels[0], arm_b=labels[1]) for t in data.get("tests") or ()]
        if tests:
            rates = (ok / n if n else math.nan for ok, n in ((data["ok_a"], data["n_a"]), (data["ok_b"], data["n_b"])))
            tests[0] = replace(tests[0], median_a=next(rates), median_b=next(rates))
        if len(tests) > 1:
            med_a, med_b = (math.nan if data.get(k) is None else float(data[k])
                            for k in ("median_tracked_a", "median_tracked_b"))  # fmt: skip
            tests[1] = replace(tests[1], median_a=med_a, median_b=med_b)
        return cls(**fields, tests=tuple(tests), words=tuple(data.get("words") or ()), alpha=alpha)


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
    arm_a, arm_b = (f"{param}={value_a}", f"{param}={value_b}") if param else ("", "")
    tests = [pair_test([1.0] * ok_a + [0.0] * (n_a - ok_a), [1.0] * ok_b + [0.0] * (n_b - ok_b), binary=True,
                       metric="success_rate", arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed)]  # fmt: skip
    for metric, (va, vb) in values.items():
        tests.append(pair_test([float(v) for v in va], [float(v) for v in vb], binary=False, metric=metric,
                               arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed))  # fmt: skip
    base = FeatureVerdict(system=system, dataset=dataset, param=param, value_a=value_a, value_b=value_b,
                          ok_a=ok_a, n_a=n_a, ok_b=ok_b, n_b=n_b, holm=holm, tests=tuple(tests))  # fmt: skip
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
        out.append(replace(
            v, tests=mine, holm=holm, alpha=alpha,
            words=tuple(finding(t, alpha, adjusted=holm, margin=margins.get(t.metric), reason=v.reason)
                        for t in mine),
        ))  # fmt: skip
    return out


MIN_SCENES = 2
"""Fewest common scenes for arms to be compared paired by scene."""


def compare_by_scene(
    a: Sequence[Sample], b: Sequence[Sample], metrics: Sequence[str], *, arm_a: str, arm_b: str,
    n_boot: int = 2000, seed: int = 0,
) -> list[PairTest]:
    """Arm B against arm A paired by scene (one value per arm and scene: :func:`scene_value`, :func:`scene_ok`),
    on the scenes both have, when there are at least :data:`MIN_SCENES`: McNemar on ok, Wilcoxon on each metric
    (:func:`harness.stats.pairtest.paired_test`), labelled ``arm_a`` and ``arm_b``. [] when the arms share fewer
    scenes (the caller then compares the runs as independent samples)."""
    sa, sb = _by_scene(a), _by_scene(b)
    common = [k for k in sa if k and k in sb]
    if len(common) < MIN_SCENES:
        return []
    pairs = [("success_rate", [float(scene_ok([s.success for s in sa[k]])) for k in common],
              [float(scene_ok([s.success for s in sb[k]])) for k in common], True)]
    for m in metrics:
        pairs.append((m, [scene_value(_value(s.metrics.get(m)) for s in sa[k]) for k in common],
                      [scene_value(_value(s.metrics.get(m)) for s in sb[k]) for k in common], False))
    return [paired_test(va, vb, binary=binary, metric=metric, arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed)
            for metric, va, vb, binary in pairs]


def _by_scene(samples: Sequence[Sample]) -> dict[str, list[Sample]]:
    out: dict[str, list[Sample]] = {}
    for s in samples:
        out.setdefault(s.scene, []).append(s)
    return out


def higher_is_better(metric: str, directions: Mapping[str, bool | None]) -> bool | None:
    """Whether a higher value of ``metric`` is better (``directions``; True for the ok rate), None when the metric
    has no direction."""
    return True if metric == "success_rate" else directions.get(metric)


def comparison_verdict(test: PairTest, directions: Mapping[str, bool | None], *, alpha: float = 0.05,
                       holm: bool = False) -> Verdict:
    """The direction word of a comparison of :func:`compare_arms` (:func:`harness.stats.pairtest.direction` with
    the metric's direction from ``directions``)."""
    return direction(test, alpha, holm=holm, higher_is_better=higher_is_better(test.metric, directions))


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
    n_boot: int = 2000,
    seed: int = 0,
) -> list[PairTest]:
    """Every one-factor pair of arms on ok and on every metric, labelled with the arms' ids: paired by scene where
    they share >= :data:`MIN_SCENES` scenes (:func:`compare_by_scene`), else the runs as independent samples
    (Fisher's test on ok, the Mann-Whitney test with the Hodges-Lehmann shift on each metric); ``p_holm`` by Holm
    over all of them (the report's family). Their words: :func:`comparison_verdict`."""
    by_arm: dict[str, list[Sample]] = {}
    for s in samples:
        by_arm.setdefault(s.arm_id, []).append(s)
    out: list[PairTest] = []
    for a, b in one_factor_pairs(arms):
        ra, rb = by_arm.get(a.arm_id, []), by_arm.get(b.arm_id, [])
        paired = compare_by_scene(ra, rb, metrics, arm_a=a.arm_id, arm_b=b.arm_id, n_boot=n_boot, seed=seed)
        if paired:
            out += paired
            continue
        out.append(pair_test([float(s.success) for s in ra], [float(s.success) for s in rb], binary=True,
                             metric="success_rate", arm_a=a.arm_id, arm_b=b.arm_id, n_boot=n_boot,
                             seed=seed))  # fmt: skip
        for metric in metrics:
            va = [v for v in (_value(s.metrics.get(metric)) for s in ra) if v is not None]
            vb = [v for v in (_value(s.metrics.get(metric)) for s in rb) if v is not None]
            out.append(pair_test(va, vb, binary=False, metric=metric, arm_a=a.arm_id, arm_b=b.arm_id,
                                 n_boot=n_boot, seed=seed))  # fmt: skip
    return holm_family(out)  # the sweep's family: every comparison of the report


def _value(value: object) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    return None
