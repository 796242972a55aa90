"""Feature-based against direct methods: tracked (status ok) rates and tracked fractions by family.

The families, the paper's own pair and its words are the experiment's (``study.families``, the paper's Sec.
III-C): feature-based, direct and semi-direct (direct image alignment for tracking, features later in its
pipeline). The semi-direct systems are kept apart in the main comparison and counted as direct in a second one,
since the rates measured here are of tracking, which they do directly.

The paper saw "no specific advantage in this environment for feature-based vs. direct methods". A comparison
differs when Fisher's exact test on the ok counts or the Mann-Whitney U test on tracked fractions is significant;
it agrees when neither is and both bootstrap 95 % intervals (of the difference of ok rates, of the difference of
median tracked fractions) lie within +-:data:`EQUIVALENCE_MARGIN`; otherwise it cannot tell. Only runs with a
system outcome (ok, lost, not_initialised, diverged) count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.paper_claims import SystemArm
from harness.experiments.report.runframes import runs_by_dataset
from harness.experiments.stats import Comparison, compare_samples, compare_success
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    OUTCOMES,
    Verdict,
    dataset_name,
    fmt_ci,
    fmt_num,
    metric,
    status,
)
from harness.experiments.sweep.sweepdir import FinishedRun

FEATURE_BASED, DIRECT, SEMI_DIRECT = "feature-based", "direct", "semi-direct"
#: A difference of ok rate or of median tracked fraction within this is "no specific advantage".
EQUIVALENCE_MARGIN = 0.2


@dataclass(frozen=True)
class FamilyRow:
    dataset: str
    analogue: str | None
    comparison: str
    group_a: str
    group_b: str
    ok_a: int
    n_a: int
    ok_b: int
    n_b: int
    ok_diff: float
    ok_ci: tuple[float, float]
    fisher_p: float
    median_tracked_a: float
    median_tracked_b: float
    tracked_ci: tuple[float, float]
    mannwhitney_p: float
    verdict: str
    why: str


def family_verdict(ok: Comparison, tracked: Comparison, alpha: float = 0.05,
                   margin: float = EQUIVALENCE_MARGIN) -> Verdict:
    """The module docstring's rule on B - A (the ok-rate and tracked-fraction comparisons)."""
    if not (ok.n_a and ok.n_b):
        return Verdict(CANNOT_TELL, "a family has no run with a system outcome")
    for c, what in ((ok, "ok rate"), (tracked, "tracked fraction")):
        if math.isfinite(c.p_value) and c.p_value < alpha:
            ahead = "B" if c.diff > 0 else "A"
            return Verdict(DIFFERS, f"{what}: {ahead} ahead, p = {c.p_value:.2g}")
    inside = all(math.isfinite(c.ci_low) and -margin <= c.ci_low and c.ci_high <= margin for c in (ok, tracked))
    if inside:
        return Verdict(AGREES, f"no significant difference, both intervals within +-{margin:g}")
    return Verdict(CANNOT_TELL, f"no significant difference, but an interval reaches beyond +-{margin:g}")


def _compare(dataset: str, label: str, a: Sequence[FinishedRun], b: Sequence[FinishedRun], names: tuple[str, str],
             alpha: float, study: StudyConfig) -> FamilyRow:
    ok = compare_success([status(r) == "ok" for r in a], [status(r) == "ok" for r in b], alpha=alpha)
    tracked = compare_samples([metric(r, "tracked_fraction") for r in a], [metric(r, "tracked_fraction") for r in b],
                              alpha=alpha)
    v = family_verdict(ok, tracked, alpha)
    return FamilyRow(dataset_name(dataset), paper_analogue(dataset, study), label, names[0], names[1],
                     sum(status(r) == "ok" for r in a), len(a), sum(status(r) == "ok" for r in b), len(b), ok.diff,
                     (ok.ci_low, ok.ci_high), ok.p_value, tracked.median_a, tracked.median_b,
                     (tracked.ci_low, tracked.ci_high), tracked.p_value, v.verdict, v.why)


@dataclass(frozen=True)
class FamilySummary:
    """One family on one dataset: its systems, runs with a system outcome, how many ok, the median tracked
    fraction."""

    dataset: str
    family: str
    systems: str
    n_runs: int
    n_ok: int
    ok_rate: float
    median_tracked_fraction: float


def family_summaries(runs: Sequence[FinishedRun], study: StudyConfig) -> list[FamilySummary]:
    """Per dataset and family of ``study.families`` with runs that have a system outcome."""
    family = study.families.systems if study.families is not None else {}
    out = []
    for dataset, group in runs_by_dataset(runs).items():
        for name in dict.fromkeys(family.values()):
            mine = [r for r in group if status(r) in OUTCOMES and family.get(r.plan.system) == name]
            if not mine:
                continue
            n_ok = sum(status(r) == "ok" for r in mine)
            tracked = [metric(r, "tracked_fraction") for r in mine if math.isfinite(metric(r, "tracked_fraction"))]
            out.append(FamilySummary(dataset_name(dataset), name, _systems(mine), len(mine), n_ok, n_ok / len(mine),
                                     float(np.median(tracked)) if tracked else math.nan))
    return out


def _arm_runs(done: Sequence[FinishedRun], arm: SystemArm) -> tuple[list[FinishedRun], str]:
    """The runs of ``arm``'s system that set its parameter values (all its runs when none does), and their
    label."""
    mine = [r for r in done if r.plan.system == arm.system]
    at_paper = [r for r in mine if all(r.plan.params.get(k) == v for k, v in arm.params.items())] or mine
    return at_paper, arm.label() if at_paper is not mine else arm.system


def family_rows(runs: Sequence[FinishedRun], study: StudyConfig, alpha: float = 0.05) -> list[FamilyRow]:
    """Per dataset: feature-based vs direct; feature-based vs direct with the semi-direct systems; the paper's
    pair (``study.families.pair``). None without ``study.families``."""
    if study.families is None:
        return []
    family = study.families.systems
    out = []
    for dataset, group in runs_by_dataset(runs).items():
        done = [r for r in group if status(r) in OUTCOMES and r.plan.system in family]
        feature = [r for r in done if family[r.plan.system] == FEATURE_BASED]
        direct = [r for r in done if family[r.plan.system] == DIRECT]
        semi = [r for r in done if family[r.plan.system] == SEMI_DIRECT]
        if not feature and not direct:
            continue
        out.append(_compare(dataset, "feature-based vs direct", feature, direct,
                            (_systems(feature), _systems(direct)), alpha, study))
        if semi:
            out.append(_compare(dataset, f"feature-based vs direct and semi-direct ({_names(semi, study)})", feature,
                                direct + semi, (_systems(feature), _systems(direct + semi)), alpha, study))
        if study.families.pair is not None:
            (a, label_a), (b, label_b) = (_arm_runs(done, arm) for arm in study.families.pair)
            if a and b:
                out.append(_compare(dataset, "the paper's pair", a, b, (label_a, label_b), alpha, study))
    return out


def _names(runs: Sequence[FinishedRun], study: StudyConfig) -> str:
    """The systems of ``runs`` as the paper names them (``study.names``)."""
    return ", ".join(study.names.get(s, s) for s in dict.fromkeys(r.plan.system for r in runs))


def _systems(runs: Sequence[FinishedRun]) -> str:
    return ", ".join(dict.fromkeys(r.plan.system for r in runs)) or "none"


def family_section(rows: list[FamilyRow], summaries: list[FamilySummary], study: StudyConfig) -> Section:
    sec = Section("Study: feature-based against direct methods")
    if study.families is None:
        sec.para("No families of methods stated in the experiment (study.families).")
        return sec
    by_family: dict[str, list[str]] = {}
    for system, name in study.families.systems.items():
        by_family.setdefault(name, []).append(system)
    sec.para("Families: " + "; ".join(f"{name}: {', '.join(systems)}" for name, systems in by_family.items())
             + " (a semi-direct system tracks by direct image alignment, so a second comparison counts it as "
             f"direct). The paper: {study.families.quote}. Differs when Fisher's exact test on the ok counts or the "
             "Mann-Whitney U test on tracked fraction is significant; agrees when neither is and both 95 % "
             f"bootstrap intervals of B - A lie within +-{EQUIVALENCE_MARGIN:g}; runs with a system outcome only "
             "(ok, lost, not_initialised, diverged).")
    sec.add_table(["dataset", "family", "systems", "runs", "ok", "ok rate", "median tracked fraction"], [
        [f.dataset, f.family, f.systems, str(f.n_runs), str(f.n_ok), fmt_num(f.ok_rate),
         fmt_num(f.median_tracked_fraction)] for f in summaries])  # fmt: skip
    if not rows:
        sec.para("No dataset has runs of both families.")
        return sec
    header = ["dataset", "paper's dataset", "comparison", "A", "B", "ok A", "ok B", "ok B - A (95 %)", "Fisher p",
              "median tracked A", "median tracked B", "tracked B - A (95 %)", "Mann-Whitney p", "verdict"]
    sec.add_table(header, [[
        r.dataset, r.analogue or "-", r.comparison, r.group_a, r.group_b, f"{r.ok_a}/{r.n_a}", f"{r.ok_b}/{r.n_b}",
        f"{fmt_num(r.ok_diff)} {fmt_ci(r.ok_ci)}", fmt_num(r.fisher_p, 2), fmt_num(r.median_tracked_a),
        fmt_num(r.median_tracked_b), fmt_ci(r.tracked_ci), fmt_num(r.mannwhitney_p, 2), f"{r.verdict}: {r.why}",
    ] for r in rows])  # fmt: skip
    return sec
