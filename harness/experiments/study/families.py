"""Feature-based against direct methods, each system counted once and compared paired by scene.

The families, the paper's own pair and its words are the experiment's (``study.families``, the paper's Sec.
III-C): feature-based, direct and semi-direct (direct image alignment for tracking, features later in its
pipeline). The semi-direct systems are kept apart in the main comparison and counted as direct in a second one,
since the rates measured here are of tracking, which they do directly.

**Each system enters once**, by one arm (:func:`system_arms`): the paper's setting where ``study.families.pair``
names the system (ORB-SLAM2 at 3000 features), else the system's only arm, else its first arm in plan order (said
in the table). Pooling ORB-SLAM2 at 1000 and at 3000 features with ORB-SLAM3 would count one system twice and treat
two settings as replicates of a family.

**Each cross pair of systems** (a feature-based system against a direct one) is tested paired by scene on every
scene family (:func:`harness.experiments.by_scene.arm_tests`: exact McNemar on ok, exact Wilcoxon signed-rank on
tracked fraction), and **Holm's adjustment runs over every test of one comparison on one scene family** (all its
cross pairs and both metrics). Every cross pair, rather than per scene the best system of each family: the best of
k systems per scene is a maximum, biased up for the family with more systems, and it hides which system carries a
difference; the cross pairs show that, and Holm pays for their number. The paper's pair (ORB-SLAM2 at 3000
features against DSO) is stated in advance, so it is its own family of two tests.

A comparison **differs** when a test is significant after Holm; it **agrees** ("no specific advantage") only when
every test's interval lies inside its equivalence margin (``study.margins``); otherwise it cannot tell. Only runs
with a system outcome (ok, lost, not_initialised, diverged) count.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from harness.experiments.by_scene import arm_tests, family_label, scene_values
from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import OUTCOMES, status
from harness.experiments.study.no_difference import no_difference_verdict
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.experiments.verdicts import test_row
from harness.numbers import interval, number_or_na
from harness.stats.pairtest import PAIRED, PairTest, finding, holm_family

FEATURE_BASED, DIRECT, SEMI_DIRECT = "feature-based", "direct", "semi-direct"
PAIR = "the paper's pair"
MAIN = "feature-based vs direct"
FAMILY_METRICS = ("tracked_fraction",)


@dataclass(frozen=True)
class SystemArm:
    """The one arm a system enters the families with: its runs (system outcomes only), label and why."""

    system: str
    label: str
    rule: str
    runs: tuple[FinishedRun, ...]


@dataclass(frozen=True)
class FamilyRow:
    """One cross pair of systems (A of the first family, B of the second) on one scene family: the design, the
    ok counts (scenes ok of common scenes when paired, runs otherwise), the tests (ok, then tracked fraction) with
    their Holm-adjusted p over the comparison's tests, what each shows, and the comparison's verdict."""

    dataset: str
    analogue: str | None
    comparison: str
    group_a: str
    group_b: str
    design: str
    n_pairs: int
    ok_a: int
    n_a: int
    ok_b: int
    n_b: int
    tests: tuple[PairTest, ...]
    words: tuple[str, ...]
    reason: str
    verdict: str
    why: str

    def to_dict(self) -> dict[str, Any]:
        """As ``study.json`` holds it: the fields, each test without the description of its inputs
        (:meth:`~harness.stats.pairtest.PairTest.to_dict`)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["tests"] = tuple(t.to_dict(described=False) for t in self.tests)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FamilyRow:
        """Rebuild from :meth:`to_dict` read back from JSON (null for NaN)."""
        known = {f.name for f in fields(cls)} - {"tests", "words"}
        return cls(**{k: v for k, v in data.items() if k in known},
                   tests=tuple(PairTest.from_dict(t) for t in data.get("tests") or ()),
                   words=tuple(data.get("words") or ()))  # fmt: skip


@dataclass(frozen=True)
class FamilySummary:
    """One family on one scene family: its systems (one arm each), their runs with a system outcome, how many ok,
    and the median over scenes of the per-scene median tracked fraction of its systems."""

    dataset: str
    family: str
    systems: str
    n_runs: int
    n_ok: int
    ok_rate: float
    median_tracked_fraction: float


def system_arms(done: Sequence[FinishedRun], study: StudyConfig) -> dict[str, SystemArm]:
    """System -> its one arm by the module docstring's rule, for the systems of ``study.families``."""
    if study.families is None:
        return {}
    pair = {a.system: a for a in study.families.pair or ()}
    out = {}
    for system in study.families.systems:
        mine = [r for r in done if r.plan.system == system and status(r) in OUTCOMES]
        if not mine:
            continue
        arms = list(dict.fromkeys(r.plan.arm_id for r in mine))
        if system in pair and pair[system].params:
            chosen = [r for r in mine if all(r.plan.params.get(k) == v for k, v in pair[system].params.items())]
            if chosen:
                out[system] = SystemArm(system, pair[system].label(), "the paper's setting", tuple(chosen))
                continue
        rule = "its only arm" if len(arms) == 1 else f"its first of {len(arms)} arms"
        first = [r for r in mine if r.plan.arm_id == arms[0]]
        label = system if len(arms) == 1 else f"{system} {arms[0].split('/')[-1]}"
        out[system] = SystemArm(system, label, rule, tuple(first))
    return out


def _by_family(runs: Sequence[FinishedRun]) -> dict[str, list[FinishedRun]]:
    out: dict[str, list[FinishedRun]] = {}
    for r in runs:
        out.setdefault(family_label(r.plan), []).append(r)
    return out


def _only(arm: SystemArm, family: str) -> list[FinishedRun]:
    return [r for r in arm.runs if family_label(r.plan) == family]


def _comparison(family: str, label: str, pairs: Sequence[tuple[SystemArm, SystemArm]], study: StudyConfig,
                alpha: float, n_boot: int, seed: int) -> list[FamilyRow]:
    """Every pair's tests on ``family``, Holm over all of them, and the comparison's verdict on each row."""
    tested = [(a, b, arm_tests(_only(a, family), _only(b, family), FAMILY_METRICS, arm_a=a.label, arm_b=b.label,
                               n_boot=n_boot, seed=seed))
              for a, b in pairs]  # fmt: skip
    adjusted = holm_family([t for _, _, at in tested for t in at.tests])
    # the claim's own margin where it states one, else the study's per metric
    margin = study.families.margin if study.families is not None else study.margins
    verdict = no_difference_verdict(adjusted, margin, alpha)
    rows, k = [], 0
    for a, b, at in tested:
        mine = tuple(adjusted[k: k + len(at.tests)])
        k += len(at.tests)
        words = tuple(finding(t, alpha, margin=study.margins.get(t.metric), reason=at.reason) for t in mine)
        rows.append(FamilyRow(family, paper_analogue(family, study), label, a.label, b.label, at.design,
                              at.n_pairs, at.ok_a, at.n_a, at.ok_b, at.n_b, mine, words, at.reason,
                              verdict.verdict, verdict.why))  # fmt: skip
    return rows


def family_rows(runs: Sequence[FinishedRun], study: StudyConfig, alpha: float = 0.05, n_boot: int = 2000,
                seed: int = 0) -> list[FamilyRow]:
    """Per scene family: feature-based vs direct; with the semi-direct systems; the paper's pair
    (``study.families.pair``). [] without ``study.families``."""
    if study.families is None:
        return []
    family = study.families.systems
    out = []
    for name, group in _by_family(runs).items():
        arms = system_arms(group, study)
        feature = [a for s, a in arms.items() if family[s] == FEATURE_BASED]
        direct = [a for s, a in arms.items() if family[s] == DIRECT]
        semi = [a for s, a in arms.items() if family[s] == SEMI_DIRECT]
        if not feature or not (direct or semi):
            continue
        if direct:
            out += _comparison(name, MAIN, [(a, b) for a in feature for b in direct], study, alpha, n_boot, seed)
        if semi:
            names = ", ".join(study.names.get(a.system, a.system) for a in semi)
            label = f"feature-based vs direct and semi-direct ({names})"
            out += _comparison(name, label, [(a, b) for a in feature for b in direct + semi], study, alpha, n_boot,
                               seed)  # fmt: skip
        if study.families.pair is not None:
            sa, sb = (arm.system for arm in study.families.pair)
            if sa in arms and sb in arms:
                out += _comparison(name, PAIR, [(arms[sa], arms[sb])], study, alpha, n_boot, seed)
    return out


def family_summaries(runs: Sequence[FinishedRun], study: StudyConfig) -> list[FamilySummary]:
    """Per scene family and family of ``study.families``: its systems' one arm each (:func:`system_arms`)."""
    if study.families is None:
        return []
    out = []
    for name, group in _by_family(runs).items():
        arms = system_arms(group, study)
        for fam in dict.fromkeys(study.families.systems.values()):
            mine = [a for s, a in arms.items() if study.families.systems[s] == fam]
            if not mine:
                continue
            n_runs = sum(len(a.runs) for a in mine)
            n_ok = sum(status(r) == "ok" for a in mine for r in a.runs)
            per_scene = [v.values["tracked_fraction"] for a in mine
                         for v in scene_values(a.runs, ["tracked_fraction"]).values()]  # fmt: skip
            finite = [v for v in per_scene if math.isfinite(v)]
            median = float(np.median(finite)) if finite else math.nan
            out.append(FamilySummary(name, fam, ", ".join(a.label for a in mine), n_runs, n_ok, n_ok / n_runs,
                                     median))
    return out


def family_verdict_rows(rows: Sequence[FamilyRow], alpha: float) -> list[dict[str, Any]]:
    """The families' tests as rows of verdicts.csv (family "families: COMPARISON")."""
    del alpha  # the words are the rows' own
    return [test_row(f"families: {r.comparison}", t, True, r.words[i], r.design,
                     system=f"{r.group_a.split()[0]} vs {r.group_b.split()[0]}", dataset=r.dataset,
                     arm_a=r.group_a, arm_b=r.group_b)
            for r in rows for i, t in enumerate(r.tests)]  # fmt: skip


def family_section(rows: list[FamilyRow], summaries: list[FamilySummary], study: StudyConfig) -> Section:
    sec = Section("Study: feature-based against direct methods")
    if study.families is None:
        sec.para("No families of methods stated in the experiment (study.families).")
        return sec
    by_family: dict[str, list[str]] = {}
    for system, name in study.families.systems.items():
        by_family.setdefault(name, []).append(system)
    margins = ", ".join(f"{m} +-{study.margins[m]:g}" for m in ("success_rate", *FAMILY_METRICS)
                        if m in study.margins) or "none stated"  # fmt: skip
    sec.para("Families: " + "; ".join(f"{name}: {', '.join(systems)}" for name, systems in by_family.items())
             + " (a semi-direct system tracks by direct image alignment, so a second comparison counts it as "
             f"direct). The paper: {study.families.quote}. Each system enters once, by one arm (the paper's setting "
             "where the paper's pair names the system, else its only arm); every cross pair of systems is compared "
             "paired by scene (exact McNemar on ok, exact Wilcoxon signed-rank on tracked fraction), Holm over all "
             "tests of one comparison on one scene family; the paper's pair is its own family. Differs on a test "
             f"significant after Holm; agrees only when every interval lies inside its margin ({margins}); "
             "otherwise cannot tell. Runs with a system outcome only (ok, lost, not_initialised, diverged).")
    sec.add_table(["scene family", "family", "systems (one arm each)", "runs", "ok", "ok rate",
                   "median tracked fraction (over scenes)"], [
        [f.dataset, f.family, f.systems, str(f.n_runs), str(f.n_ok), number_or_na(f.ok_rate),
         number_or_na(f.median_tracked_fraction)] for f in summaries])  # fmt: skip
    if not rows:
        sec.para("No scene family has runs of both families.")
        return sec
    header = ["scene family", "paper's dataset", "comparison", "A", "B", "design (n)", "ok A", "ok B",
              "ok B - A (95 %)", "McNemar p (Holm) / floor", "tracked B - A (95 %)", "Wilcoxon p (Holm) / floor",
              "findings", "verdict of the comparison"]
    body = []
    for r in rows:
        ok, tracked = r.tests[0], r.tests[1]
        design = f"paired ({r.n_pairs})" if r.design == PAIRED else f"{r.design}: {r.reason}"
        body.append([r.dataset, r.analogue or "-", r.comparison, r.group_a, r.group_b, design, f"{r.ok_a}/{r.n_a}",
                     f"{r.ok_b}/{r.n_b}", f"{number_or_na(ok.effect)} {interval(ok.ci_low, ok.ci_high)}",
                     f"{number_or_na(ok.p_holm, 2)} / {number_or_na(ok.floor, 2)}",
                     f"{number_or_na(tracked.effect)} {interval(tracked.ci_low, tracked.ci_high)}",
                     f"{number_or_na(tracked.p_holm, 2)} / {number_or_na(tracked.floor, 2)}", "; ".join(r.words),
                     f"{r.verdict}: {r.why}"])  # fmt: skip
    sec.add_table(header, body)
    return sec
