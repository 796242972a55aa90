"""The report's first screen: what was compared on what, the verdicts as sentences with their numbers and what
the design allows, the outliers and failures named with links to their run pages, and the arms table with the
columns that matter (the full table one click away).

An arm's repeats *disagree* when their statuses differ or their tracked or correct fractions span more than
:data:`DISAGREE_SPAN` (a run that went from correct 0.933 to 0.200 between repeats): such an arm is flagged
above everything else, since its median hides what happened.
"""

from __future__ import annotations

import html
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from harness.experiments.config import Experiment
from harness.experiments.document import Cell, Rich, Section, fmt, join_cells, link
from harness.experiments.report.runpage import RunPage, status_badge
from harness.experiments.sweep.sweepdir import FinishedRun, SweepRun, run_metric, run_status
from harness.stats.arms import ArmSummary

#: Repeats whose tracked or correct fractions span more than this disagree.
DISAGREE_SPAN = 0.25
#: The metrics whose verdicts the summary says in words (the study's family is said whole).
HEADLINE_METRICS = ("success_rate", "tracked_fraction", "correct_fraction", "ate_sim3_rmse")
#: The arms table's columns: (metric, heading).
ARM_COLUMNS = (("tracked_fraction", "tracked"), ("correct_fraction", "correct"), ("ate_sim3_rmse", "ATE m"),
               ("scale_drift_pct_per_100m", "drift %/100 m"))


def _by_arm(finished: Sequence[FinishedRun]) -> dict[str, list[FinishedRun]]:
    out: dict[str, list[FinishedRun]] = {}
    for r in finished:
        out.setdefault(r.plan.arm_id, []).append(r)
    return out


def run_link(r: FinishedRun, pages: Mapping[str, RunPage], text: str | None = None) -> Cell:
    """A link to the run's page (``r<repeat>`` by default), or the plain text when it has none."""
    label = text or f"r{r.plan.repeat}"
    page = pages.get(r.record.run_id)
    return link(label, page.href) if page is not None else label


def overview(
    experiment: Experiment, runs: Sequence[SweepRun], finished: Sequence[FinishedRun]
) -> tuple[list[str], list[str]]:
    """The intro's paragraphs, as (markdown, HTML): what was compared, on what, how often, and what came out."""
    datasets = list(dict.fromkeys(Path(r.plan.dataset).name for r in runs))
    arms = list(dict.fromkeys(r.plan.arm_id for r in runs))
    counts = Counter(run_status(r) for r in finished)
    statuses = ", ".join(f"{status_badge(s).html} {n}" for s, n in counts.most_common())
    varied = sorted({k for r in runs for k in r.plan.varied})
    what = (f"{len(arms)} arms ({len(experiment.systems)} system(s): {', '.join(experiment.systems)}"
            + (f"; varied: {', '.join(varied)}" if varied else "") + f") on {len(datasets)} dataset(s) "
            f"({', '.join(datasets)}), {experiment.repeats} repeat(s) each: {len(finished)} of {len(runs)} "
            "planned runs finished.")  # fmt: skip
    md = [f"**Compared:** {what}", "**Statuses:** " + ", ".join(f"{s} {n}" for s, n in counts.most_common())]
    return md, [f"<p><strong>Compared:</strong> {html.escape(what)}</p>",
                f"<p><strong>Statuses:</strong> {statuses}</p>"]


def _smallest_p(n_a: int, n_b: int) -> float:
    """The smallest two-sided p an exact rank or Fisher test can give with ``n_a`` against ``n_b`` runs."""
    return 2 / math.comb(n_a + n_b, n_a) if n_a and n_b else math.nan


#: How the summary names the effects of ``verdicts.csv``.
EFFECT_WORDS = {"hodges_lehmann_shift": "shift (Hodges-Lehmann)", "ok_rate_diff": "difference in ok rate",
                "median_paired_diff": "median paired difference", "median_diff": "difference of medians",
                "paired_ok_rate_diff": "difference in the share of scenes ok"}


def _arm_name(arm: str, system: str) -> str:
    """An arm id without the system and dataset the sentence already names (``n_features=1000``)."""
    parts = arm.split("/")
    return parts[-1] if len(parts) == 3 and parts[0] == system else arm


def verdict_sentence(row: Mapping[str, Any]) -> str:
    """One row of ``verdicts.csv`` in words: B against A, the effect with its interval, p (and Holm's), the
    verdict and the smallest p the design allows."""
    n_a, n_b = int(row["n_a"]), int(row["n_b"])
    system = str(row.get("system") or "")
    where = f"{system} on {row['dataset']}" if system else "arms"
    name = EFFECT_WORDS.get(str(row["effect_name"]), str(row["effect_name"]))
    effect = (f"{name} {fmt(row['effect'], 3)} (95 % CI {fmt(row['ci_low'], 3)} to {fmt(row['ci_high'], 3)})")
    holm = f", Holm-adjusted {fmt(row['p_holm'], 3)}" if row.get("adjusted") == "holm" else ""
    if row.get("design") == "paired":
        design = f"paired by scene on {row.get('n_pairs')} scenes, this test could give p no lower than"
        floor = float(row.get("floor") or math.nan)
    else:
        design, floor = f"with {n_a} against {n_b} runs no test can give p below", _smallest_p(n_a, n_b)
    return (f"{row['metric']}, {where}: {_arm_name(str(row['arm_b']), system)} against "
            f"{_arm_name(str(row['arm_a']), system)}: {effect}, p = {fmt(row['p'], 3)}{holm}: {row['verdict']}; "
            f"{design} {fmt(floor, 2)}.")


def _testable(row: Mapping[str, Any]) -> bool:
    p = row.get("p")
    return isinstance(p, (int, float)) and math.isfinite(p) and int(row["n_a"]) > 0 and int(row["n_b"]) > 0


def verdict_sentences(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], int]:
    """The study's tests and the pairwise tests of :data:`HEADLINE_METRICS` that have values on both sides,
    significant ones first; and how many of those had nothing to test."""
    chosen = [r for r in rows if r["family"] == "study" or r["metric"] in HEADLINE_METRICS]
    chosen.sort(key=lambda r: (str(r["verdict"]) != "significant" and not str(r["verdict"]).startswith("p <"),
                               r["family"] != "study"))  # fmt: skip
    testable = [r for r in chosen if _testable(r)]
    return [verdict_sentence(r) for r in testable], len(chosen) - len(testable)


def disagreeing_arms(finished: Sequence[FinishedRun]) -> dict[str, list[FinishedRun]]:
    """The arms whose repeats disagree (module docstring), with their runs."""
    out = {}
    for arm, group in _by_arm(finished).items():
        if len(group) < 2:
            continue
        spans = []
        for m in ("tracked_fraction", "correct_fraction"):
            vals = [v for r in group if math.isfinite(v := run_metric(r, m))]
            spans.append(max(vals) - min(vals) if vals else 0.0)
        if len({run_status(r) for r in group}) > 1 or max(spans) > DISAGREE_SPAN:
            out[arm] = group
    return out


def _run_values(r: FinishedRun, pages: Mapping[str, RunPage]) -> Rich:
    vals = ", ".join(f"{h} {fmt(run_metric(r, m), 3)}" for m, h in ARM_COLUMNS[:2])
    return join_cells([run_link(r, pages), status_badge(run_status(r)), f"({vals})"])


def flags_section(finished: Sequence[FinishedRun], pages: Mapping[str, RunPage]) -> Section:
    """The outliers (arms whose repeats disagree) and the failures, each run linked to its page."""
    sec = Section("Outliers and failures")
    odd = disagreeing_arms(finished)
    for arm, group in odd.items():
        runs = join_cells([_run_values(r, pages) for r in group], "; ")
        sec.raw_html(f'<p class="flag"><strong>Repeats disagree:</strong> {html.escape(arm)}: {runs.html}</p>',
                     f"**Repeats disagree:** {arm}: {runs.md}")
    failed = [r for r in finished if run_status(r) != "ok"]
    by_status: dict[str, list[FinishedRun]] = {}
    for r in failed:
        by_status.setdefault(run_status(r), []).append(r)
    for status, group in by_status.items():
        items = join_cells([join_cells([r.plan.arm_id, run_link(r, pages)]) for r in group], "; ")
        sec.raw_html(f"<p>{status_badge(status).html} {len(group)}: {items.html}</p>",
                     f"{status} {len(group)}: {items.md}")
    if not odd and not failed:
        sec.para("None: every run is ok and every arm's repeats agree.")
    return sec


def verdicts_section(rows: Sequence[Mapping[str, Any]], alpha: float) -> Section:
    """The verdicts in words (:func:`verdict_sentences`)."""
    sec = Section("Verdicts")
    sentences, untestable = verdict_sentences(rows)
    if not sentences and not untestable:
        sec.para("No pair of arms to compare (arms must differ in exactly one factor).")
        return sec
    sec.para(f"Two-sided tests, significant below {alpha:g}; B against A, effect B - A (Hodges-Lehmann shift for a "
             "metric, difference of ok rates for success); every test with all its columns is a row of "
             "verdicts.csv and of the comparisons below.")
    sec.raw_html("<ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in sentences) + "</ul>",
                 "\n".join(f"- {s}" for s in sentences))
    if untestable:
        sec.para(f"{untestable} headline test(s) had no value on one side (an arm that never tracked has no ATE) "
                 "and are left out here.")
    return sec


def _values_cell(group: Sequence[FinishedRun], metric: str) -> str:
    vals = [run_metric(r, metric) for r in group]
    finite = sorted(v for v in vals if math.isfinite(v))
    if not finite:
        return "–"
    med = finite[len(finite) // 2] if len(finite) % 2 else (finite[len(finite) // 2 - 1] + finite[len(finite) // 2]) / 2
    if len(vals) <= 5:
        return f"{fmt(med, 3)} ({', '.join(fmt(v, 3) for v in vals)})"
    return f"{fmt(med, 3)} [{fmt(finite[0], 3)}-{fmt(finite[-1], 3)}]"


def arms_table(summaries: Mapping[str, ArmSummary], finished: Sequence[FinishedRun],
               pages: Mapping[str, RunPage]) -> tuple[list[str], list[list[Cell]]]:
    """The arms table's header and rows: arm, its runs linked, status counts, then per :data:`ARM_COLUMNS` the
    median and every repeat's value in repeat order (up to 5 repeats; else the median and range)."""
    groups = _by_arm(finished)
    header = ["arm", "runs", "statuses", *(h for _, h in ARM_COLUMNS)]
    rows: list[list[Cell]] = []
    for arm, s in summaries.items():
        group = sorted(groups.get(arm, []), key=lambda r: r.plan.repeat)
        statuses = join_cells([join_cells([status_badge(k), str(v)]) for k, v in sorted(s.status_counts.items())],
                              ", ")  # fmt: skip
        links = join_cells([run_link(r, pages) for r in group]) if group else "–"
        rows.append([arm, links, statuses, *(_values_cell(group, m) for m, _ in ARM_COLUMNS)])
    return header, rows
