"""The study's verdicts of one parameter's two values, and ``verdicts.csv``: every test a report judged, one row each.

Study verdicts (:func:`study_verdicts`): per system and dataset whose arms differ only in ``study.compare``, the
smaller value (A) against the larger (B): Fisher's exact test on the ok counts and the exact Mann-Whitney test on
each metric of ``study.metrics`` that the runs report (tracked fraction, correct fraction), each with its effect size
and bootstrap interval (:func:`harness.experiments.pairtest.pair_test`). All of them are one family: Holm's
adjustment over every test of every system and dataset (``study.holm``, on by default), and "significant" is said
only of an adjusted p below alpha.

``verdicts.csv`` (:func:`write_verdicts_csv`) holds the study's family and the sweep's pairwise comparisons
(family "pairwise", Holm-adjusted over the report's comparisons; the verdict uses the adjusted p only when the
experiment asks for it, ``holm: true``).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from harness.experiments.document import Section, fmt
from harness.experiments.pairtest import FISHER, MW_PERMUTATION, PairTest, significance, untested
from harness.experiments.stats import ArmKey, Comparison, FeatureVerdict, adjust_verdicts, feature_verdict
from harness.experiments.sweep.sweepdir import FinishedRun, SweepRun, finished_runs, run_metric, run_status

CSV_FILE = "verdicts.csv"
CSV_COLUMNS = (
    "family", "test", "metric", "system", "dataset", "arm_a", "arm_b", "n_a", "n_b", "statistic", "p", "p_holm",
    "adjusted", "verdict", "effect_name", "effect", "ci_low", "ci_high", "cliffs_delta", "cliffs_low", "cliffs_high",
)


def study_verdicts(
    runs: Sequence[SweepRun], param: str | None, metrics: Sequence[str], *, alpha: float, holm: bool = True,
    n_boot: int = 2000, seed: int = 0,
) -> list[FeatureVerdict]:
    """Per system and dataset whose arms differ only in ``param`` with exactly two values: A (smaller) against B
    (larger), on the ok counts and on each of ``metrics`` that some run of the pair reports; Holm over the whole
    family when ``holm``."""
    if not param:
        return []
    arms: dict[tuple[str, str], dict[Any, list[FinishedRun]]] = {}
    for r in finished_runs(runs):
        if param not in r.plan.varied or param not in r.plan.params:
            continue
        arms.setdefault((r.plan.system, r.plan.dataset), {}).setdefault(r.plan.params[param], []).append(r)
    out = []
    for (system, dataset), by_value in arms.items():
        if len(by_value) != 2:
            continue
        (va, ra), (vb, rb) = sorted(by_value.items(), key=lambda kv: kv[0])
        values = {m: ([run_metric(r, m) for r in ra], [run_metric(r, m) for r in rb]) for m in metrics}
        reported = {m: v for m, v in values.items() if any(math.isfinite(x) for x in v[0] + v[1])}
        first = metrics[0] if metrics else "tracked_fraction"
        out.append(feature_verdict(
            sum(run_status(r) == "ok" for r in ra), len(ra), sum(run_status(r) == "ok" for r in rb), len(rb),
            reported or {first: values.get(first, ([], []))}, alpha=alpha, holm=holm, system=system,
            dataset=Path(dataset).name, param=param, value_a=va, value_b=vb, n_boot=n_boot, seed=seed,
        ))  # fmt: skip
    return adjust_verdicts(out, alpha=alpha, holm=holm)


def _p(p: float) -> str:
    return "n/a" if p is None or not math.isfinite(p) else f"{p:.4f}"


def _interval(low: float, high: float, digits: int = 3) -> str:
    return "n/a" if not (math.isfinite(low) and math.isfinite(high)) else f"[{fmt(low, digits)}, {fmt(high, digits)}]"


def verdict_section(rows: list[FeatureVerdict], param: str | None, alpha: float, holm: bool = True) -> Section:
    """One table row per test of every verdict: the counts or medians, p, Holm-adjusted p, the verdict, the effect
    and its interval."""
    sec = Section(f"Study: {param or 'parameter'} verdicts")
    if not rows:
        sec.para(f"No system and dataset has exactly two values of {param!r} to compare." if param
                 else "No parameter to compare (study.compare is null).")  # fmt: skip
        return sec
    n_tests = sum(1 for v in rows for t in v.tests if math.isfinite(t.p))
    family = (f"Holm's adjustment over all {n_tests} tests of this table (one family); \"significant\" only where "
              f"the adjusted p is below {alpha:g}" if holm else
              f"no adjustment for the {n_tests} tests (study.holm is false): a p below {alpha:g} is not evidence "
              "of a difference once the number of tests is counted")  # fmt: skip
    sec.para(f"A = the smaller value, B = the larger. Ok runs by Fisher's exact test (two-sided), effect the "
             "difference of ok rates B - A; each metric by the two-sided Mann-Whitney test, exact given the ties, "
             "effect the Hodges-Lehmann shift (median of all B - A differences) with Cliff's delta; intervals are "
             f"seeded 95 % bootstrap intervals. {family}. {_smallest_p_text(rows)}")  # fmt: skip
    header = ["system", "dataset", "A", "B", "test", "A (ok or median)", "B (ok or median)", "p", "p (Holm)",
              "verdict", "effect", "95 % CI", "Cliff's delta [95 % CI]"]
    body = []
    for v in rows:
        for t in v.tests:
            if t.test == FISHER or t.metric == "success_rate":
                sa, sb = f"{v.ok_a}/{v.n_a}", f"{v.ok_b}/{v.n_b}"
                cliff = "-"
            else:
                sa, sb = _median_text(v, t, "a"), _median_text(v, t, "b")
                cliff = f"{fmt(t.cliffs_delta, 3)} {_interval(t.cliffs_low, t.cliffs_high)}"
            body.append([v.system, v.dataset, f"{v.param}={v.value_a}", f"{v.param}={v.value_b}",
                         _test_label(t), sa, sb, _p(t.p), _p(t.p_holm) if holm else "-",
                         _wording(t, alpha, holm), f"{t.effect_name} {fmt(t.effect, 3)}",
                         _interval(t.ci_low, t.ci_high), cliff])  # fmt: skip
    sec.add_table(header, body)
    return sec


def _test_label(t: PairTest) -> str:
    how = ", permutation" if t.test == MW_PERMUTATION else ""
    return "Fisher (ok)" if t.test == FISHER else f"Mann-Whitney ({t.metric}{how})"


def _median_text(v: FeatureVerdict, t: PairTest, arm: str) -> str:
    if t.metric == v.metric:
        med = v.median_tracked_a if arm == "a" else v.median_tracked_b
        return f"{fmt(med, 3)} (n {t.n_a if arm == 'a' else t.n_b})"
    return f"n {t.n_a if arm == 'a' else t.n_b}"


def _smallest_p_text(rows: list[FeatureVerdict]) -> str:
    """What the repeats allow: with n_a and n_b runs the smallest two-sided p either test can give is
    2 / C(n_a + n_b, n_a) (every run of one arm above every run of the other)."""
    sizes = sorted({(min(t.n_a, t.n_b), max(t.n_a, t.n_b)) for v in rows for t in v.tests if t.n_a and t.n_b})
    parts = [f"{a} against {b} runs: 2/{math.comb(a + b, a)} = {2 / math.comb(a + b, a):.2g}" for a, b in sizes]
    return ("The smallest p either test can give, whatever the data (every run of one arm above every run of the "
            f"other): {'; '.join(parts)}.") if parts else ""


def _wording(t: PairTest, alpha: float, holm: bool) -> str:
    return significance(t.p_holm if holm else t.p, alpha, holm)


# -- verdicts.csv ----------------------------------------------------------------------------------------------


def _row(family: str, t: PairTest, adjusted: bool, verdict: str, alpha: float = 0.05, **where: Any
         ) -> dict[str, Any]:
    verdict = untested(t, alpha) or verdict  # a row that ran no test says why, never "n.s."
    row = {"family": family, "test": t.test, "metric": t.metric, **where, "n_a": t.n_a, "n_b": t.n_b,
           "statistic": t.statistic, "p": t.p, "p_holm": t.p_holm, "adjusted": "holm" if adjusted else "none",
           "verdict": verdict, "effect_name": t.effect_name, "effect": t.effect, "ci_low": t.ci_low,
           "ci_high": t.ci_high, "cliffs_delta": t.cliffs_delta, "cliffs_low": t.cliffs_low,
           "cliffs_high": t.cliffs_high}  # fmt: skip
    return row


def verdict_rows(
    comparisons: Iterable[Comparison], arms: Mapping[str, ArmKey], study: Iterable[FeatureVerdict] = (),
    *, alpha: float = 0.05, holm: bool = False,
) -> list[dict[str, Any]]:
    """The rows of ``verdicts.csv``: the sweep's pairwise comparisons (``holm``: whether their verdicts use the
    adjusted p) then every test of the study's verdicts."""
    rows = []
    for c in comparisons:
        if c.test is None:
            continue
        a = arms.get(c.arm_a)
        rows.append(_row("pairwise", c.test, holm, c.verdict, alpha, system=a.system if a else "",
                         dataset=Path(a.dataset).name if a else "", arm_a=c.arm_a, arm_b=c.arm_b))  # fmt: skip
    for v in study:
        for t in v.tests:
            rows.append(_row("study", t, v.holm, _wording(t, alpha, v.holm), alpha, system=v.system, dataset=v.dataset,
                             arm_a=f"{v.param}={v.value_a}", arm_b=f"{v.param}={v.value_b}"))  # fmt: skip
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
