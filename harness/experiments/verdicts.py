"""The study's verdicts of one parameter's two values, and ``verdicts.csv``: every test a report judged, one row each.

Study verdicts (:func:`study_verdicts`): per system and scene family whose arms differ only in ``study.compare``,
the smaller value (A) against the larger (B), paired by scene (:mod:`harness.experiments.by_scene`: the exact
McNemar test on ok, the exact Wilcoxon signed-rank test on each metric of ``study.metrics`` that the runs report),
or, for an older sweep with one scene, the independent tests of its reruns (Fisher, Mann-Whitney); each with its
effect size, bootstrap interval and attainable floor. All of them are one family: Holm's adjustment over every test
of every system and family (``study.holm``, on by default); "significant" is said only of an adjusted p below alpha,
"no difference" only of an interval inside the metric's equivalence margin (``study.margins``), "not shown"
otherwise (:func:`harness.stats.pairtest.finding`).

``verdicts.csv`` (:func:`write_verdicts_csv`) holds the sweep's pairwise comparisons (family "pairwise",
Holm-adjusted over the report's comparisons; the verdict uses the adjusted p only when the experiment asks for it,
``holm: true``), the study's family ("study") and the families of methods ("families", the paper's pair among
them); every row says its ``design`` (paired, independent or none), ``n_pairs`` and ``floor``."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from harness.experiments.by_scene import arm_tests, family_label
from harness.experiments.document import Section, fmt
from harness.experiments.sweep.sweepdir import FinishedRun, SweepRun, run_metric
from harness.numbers import interval, p_value
from harness.stats.arms import ArmKey, FeatureVerdict, adjust_verdicts, comparison_verdict
from harness.stats.pairtest import (
    FISHER,
    INDEPENDENT,
    MCNEMAR,
    MW_PERMUTATION,
    NO_TEST,
    PAIRED,
    WILCOXON,
    PairTest,
    significance,
)

CSV_FILE = "verdicts.csv"
NO_RUNS = "an arm has no finished run with a value"
CSV_COLUMNS = (
    "family", "test", "metric", "system", "dataset", "arm_a", "arm_b", "n_a", "n_b", "statistic", "p", "p_holm",
    "adjusted", "verdict", "effect_name", "effect", "ci_low", "ci_high", "cliffs_delta", "cliffs_low", "cliffs_high",
    "design", "n_pairs", "floor",
)


def study_verdicts(
    runs: Sequence[SweepRun], param: str | None, metrics: Sequence[str], *, alpha: float, holm: bool = True,
    n_boot: int = 2000, seed: int = 0, margins: Mapping[str, float] | None = None,
) -> list[FeatureVerdict]:
    """Per system and scene family whose arms differ only in ``param`` with exactly two values: A (smaller) against
    B (larger), on ok and on each of ``metrics`` that some run of the pair reports, paired by scene where the arms
    share >= 2 scenes (:func:`harness.experiments.by_scene.arm_tests`); Holm over the whole table when ``holm``;
    each test's words with the metric's equivalence margin from ``margins``."""
    if not param:
        return []
    arms: dict[tuple[str, str], dict[Any, list[FinishedRun]]] = {}
    for r in runs:  # every planned arm, so that one without a finished run still gets its row ("no test")
        if param not in r.plan.varied or param not in r.plan.params:
            continue
        mine = arms.setdefault((r.plan.system, family_label(r.plan)), {}).setdefault(r.plan.params[param], [])
        if r.record is not None:
            mine.append(FinishedRun(r.plan, r.record))
    out = []
    for (system, family), by_value in arms.items():
        if len(by_value) != 2:
            continue
        (va, ra), (vb, rb) = sorted(by_value.items(), key=lambda kv: kv[0])
        reported = [m for m in metrics if any(math.isfinite(run_metric(r, m)) for r in (*ra, *rb))]
        used = reported or list(metrics[:1]) or ["tracked_fraction"]
        at = arm_tests(ra, rb, used, arm_a=f"{param}={va}", arm_b=f"{param}={vb}", n_boot=n_boot, seed=seed)
        out.append(FeatureVerdict(
            system=system, dataset=family, param=param, value_a=va, value_b=vb, ok_a=at.ok_a, n_a=at.n_a,
            ok_b=at.ok_b, n_b=at.n_b, holm=holm, tests=at.tests, design=at.design, n_pairs=at.n_pairs,
            reason=at.reason,
        ))  # fmt: skip
    return adjust_verdicts(out, alpha=alpha, holm=holm, margins=margins)


def verdict_section(rows: list[FeatureVerdict], param: str | None, alpha: float, holm: bool = True,
                    margins: Mapping[str, float] | None = None) -> Section:
    """One table row per test of every verdict: the design and scenes, the counts or medians, p, Holm-adjusted p,
    the attainable floor, what the test shows, the effect and its interval."""
    sec = Section(f"Study: {param or 'parameter'} verdicts")
    if not rows:
        sec.para(f"No system and scene family has exactly two values of {param!r} to compare." if param
                 else "No parameter to compare (study.compare is null).")  # fmt: skip
        return sec
    n_tests = sum(1 for v in rows for t in v.tests if math.isfinite(t.p))
    family = (f"Holm's adjustment over all {n_tests} tests of this table (one family: every system, scene family "
              f"and metric of the {param} comparison); \"significant\" only where the adjusted p is below {alpha:g}"
              if holm else
              f"no adjustment for the {n_tests} tests (study.holm is false): a p below {alpha:g} is not evidence "
              "of a difference once the number of tests is counted")  # fmt: skip
    stated = ", ".join(f"{m} +-{x:g}" for m, x in (margins or {}).items()) or "none stated"
    sec.para(f"A = the smaller value, B = the larger. Paired by scene where both arms ran on at least two common "
             "scenes (one value per arm and scene: the median of its reruns; ok when most of its runs were ok; a "
             "scene only one arm finished is left out): ok by the exact McNemar test, effect the difference of the "
             "shares of scenes ok; each metric by the exact Wilcoxon signed-rank test, effect the median paired "
             "difference B - A; intervals are seeded 95 % bootstrap intervals over scenes. A sweep with one scene "
             "(older sweeps) is tested as independent samples of its reruns (Fisher, Mann-Whitney): reruns of one "
             f"scene, which say nothing about another scene. {family}. \"No difference\" only where the effect's "
             f"interval lies inside the equivalence margin (study.margins: {stated}); otherwise \"not shown\", with "
             f"the floor (the smallest p the scenes allow) where it is not below alpha. {_smallest_p_text(rows)}"
             )  # fmt: skip
    header = ["system", "family", "A", "B", "design (n)", "test", "A (ok or median)", "B (ok or median)", "p",
              "p (Holm)", "floor", "finding", "effect", "95 % CI", "Cliff's delta [95 % CI]"]
    body = []
    for v in rows:
        for i, t in enumerate(v.tests):
            if t.metric == "success_rate":
                sa, sb = f"{v.ok_a}/{v.n_a}", f"{v.ok_b}/{v.n_b}"
            else:
                sa, sb = _median_text(v, t, "a"), _median_text(v, t, "b")
            cliff = "-" if not math.isfinite(t.cliffs_delta) else (
                f"{fmt(t.cliffs_delta, 3)} {interval(t.cliffs_low, t.cliffs_high)}")
            words = v.words[i] if i < len(v.words) else _wording(t, alpha, holm)
            body.append([v.system, v.dataset, f"{v.param}={v.value_a}", f"{v.param}={v.value_b}",
                         _design_text(v), _test_label(t), sa, sb, p_value(t.p), p_value(t.p_holm) if holm else "-",
                         p_value(t.floor), words, f"{t.effect_name} {fmt(t.effect, 3)}",
                         interval(t.ci_low, t.ci_high), cliff])  # fmt: skip
    sec.add_table(header, body)
    return sec


def _smallest_p_text(rows: list[FeatureVerdict]) -> str:
    """What the reruns of one scene allow (the independent design): with n_a and n_b runs the smallest two-sided p
    either test can give is 2 / C(n_a + n_b, n_a) (every run of one arm above every run of the other)."""
    sizes = sorted({(min(t.n_a, t.n_b), max(t.n_a, t.n_b)) for v in rows if v.design == INDEPENDENT
                    for t in v.tests if t.n_a and t.n_b})  # fmt: skip
    parts = [f"{a} against {b} runs: 2/{math.comb(a + b, a)} = {2 / math.comb(a + b, a):.2g}" for a, b in sizes]
    return ("For reruns of one scene, the smallest p either test can give, whatever the data (every run of one arm "
            f"above every run of the other): {'; '.join(parts)}.") if parts else ""


def _design_text(v: FeatureVerdict) -> str:
    if v.design == PAIRED:
        return f"paired ({v.n_pairs} scenes)"
    return f"independent: {v.reason}" if v.design == INDEPENDENT else f"none: {v.reason}"


def _test_label(t: PairTest) -> str:
    how = ", permutation" if t.test == MW_PERMUTATION else ""
    labels = {FISHER: "Fisher (ok)", MCNEMAR: "McNemar (ok)", WILCOXON: f"Wilcoxon ({t.metric})"}
    return labels.get(t.test, f"Mann-Whitney ({t.metric}{how})" if t.test != NO_TEST else f"none ({t.metric})")


def _median_text(v: FeatureVerdict, t: PairTest, arm: str) -> str:
    """The verdict's first metric: the test's median (over scenes when paired) and n; another metric: n."""
    if t.metric == v.metric:
        return f"{fmt(t.median_a if arm == 'a' else t.median_b, 3)} (n {t.n_a if arm == 'a' else t.n_b})"
    return f"n {t.n_a if arm == 'a' else t.n_b}"


def _wording(t: PairTest, alpha: float, holm: bool) -> str:
    return significance(t.p_holm if holm else t.p, alpha, holm)


# -- verdicts.csv ----------------------------------------------------------------------------------------------


def test_row(family: str, t: PairTest, adjusted: bool, verdict: str, design: str = "", **where: Any
             ) -> dict[str, Any]:
    """One row of ``verdicts.csv`` for test ``t`` of ``family`` (``design`` overrides the test's, e.g. "none")."""
    row = {"family": family, "test": t.test, "metric": t.metric, **where, "n_a": t.n_a, "n_b": t.n_b,
           "statistic": t.statistic, "p": t.p, "p_holm": t.p_holm, "adjusted": "holm" if adjusted else "none",
           "verdict": verdict, "effect_name": t.effect_name, "effect": t.effect, "ci_low": t.ci_low,
           "ci_high": t.ci_high, "cliffs_delta": t.cliffs_delta, "cliffs_low": t.cliffs_low,
           "cliffs_high": t.cliffs_high, "design": design or t.design, "n_pairs": t.n_pairs,
           "floor": t.floor}  # fmt: skip
    return row


def verdict_rows(
    comparisons: Iterable[PairTest], arms: Mapping[str, ArmKey], study: Iterable[FeatureVerdict] = (),
    *, alpha: float = 0.05, holm: bool = False, directions: Mapping[str, bool | None] | None = None,
    extra: Iterable[Mapping[str, Any]] = (),
) -> list[dict[str, Any]]:
    """The rows of ``verdicts.csv``: the sweep's pairwise comparisons (:func:`harness.stats.arms.compare_arms`,
    worded by :func:`harness.stats.arms.comparison_verdict` with the metrics' ``directions``; ``holm``: whether
    from the adjusted p), every test of the study's verdicts, then ``extra`` rows (the families' tests,
    :func:`test_row`)."""
    rows = []
    for t in comparisons:
        a = arms.get(t.arm_a)
        untested = t.test == NO_TEST
        words = f"no test: {NO_RUNS}" if untested else comparison_verdict(t, directions or {}, alpha=alpha, holm=holm)
        rows.append(test_row("pairwise", t, holm, words, "none" if untested else "", system=a.system if a else "",
                             dataset=Path(a.dataset).name if a else "", arm_a=t.arm_a, arm_b=t.arm_b))  # fmt: skip
    for v in study:
        for i, t in enumerate(v.tests):
            words = v.words[i] if i < len(v.words) else _wording(t, alpha, v.holm)
            rows.append(test_row("study", t, v.holm, words, v.design, system=v.system, dataset=v.dataset,
                                 arm_a=f"{v.param}={v.value_a}", arm_b=f"{v.param}={v.value_b}"))  # fmt: skip
    rows.extend(dict(r) for r in extra)
    return rows


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return value


def write_verdicts_csv(path: Path, rows: Iterable[Mapping[str, Any]]) -> Path:
    """Write the rows with :data:`CSV_COLUMNS` (NaN as an empty cell, floats at full precision); returns ``path``."""
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k, "")) for k in CSV_COLUMNS})
    return path
