"""Two arms compared scene by scene: one value per (arm, scene), then the paired tests of
:mod:`harness.stats.pairtest` on the scenes both arms finished.

The replicate of a comparison is a scene (a world and path of a family), never a rerun of one scene:

- **one value per arm and scene** (:func:`scene_values`): a value metric is the median of the scene's reruns
  that reported it (NaN when none did); the scene is **ok** when a strict majority of its finished runs ended ok
  (2 of 3, 1 of 1; 1 of 2 is not ok: a tie is not "most");
- **paired** (:func:`arm_tests`) when both arms have a value on at least :data:`MIN_PAIRS` common scenes: exact
  McNemar on ok / not ok, exact Wilcoxon signed-rank on each metric; a scene only one arm finished is left out of
  the pair (``n_pairs`` counts the scenes kept);
- **independent** when the two arms share exactly one scene (an older sweep: one dataset, several reruns): the
  tests of two independent samples (Fisher, Mann-Whitney) on the reruns of that one scene, which measure the two
  systems' run-to-run variation on one sequence and say nothing about another scene;
- **no test** when the arms share no scene, with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from harness.experiments.sweep.sweepdir import FinishedRun, PlanEntry, run_metric, run_status
from harness.stats.arms import scene_ok, scene_value
from harness.stats.pairtest import INDEPENDENT, NO_TEST, PAIRED, PairTest, pair_test, paired_test

MIN_PAIRS = 2
"""Fewest common scenes for a paired test (with fewer, one scene's reruns are all there is)."""
OK_METRIC = "success_rate"
"""The metric name of the ok / not-ok test."""
NO_COMMON_SCENE = "one arm has no finished run on a common scene"


def scene_of(plan: PlanEntry) -> str:
    """The scene's label in its family (``seed3``); the dataset's folder name for a plan without scenes."""
    return plan.scene or Path(plan.dataset).name


def family_of(plan: PlanEntry) -> str:
    """The experiment's dataset entry the run belongs to (a scene family; the dataset for a plain entry)."""
    return plan.family or plan.dataset


def family_label(plan: PlanEntry) -> str:
    """The family's name as tables show it (a plain dataset entry by its folder name)."""
    return Path(family_of(plan)).name


@dataclass(frozen=True)
class SceneValue:
    """One arm on one scene: its finished runs, how many ended ok, whether the scene counts as ok (a strict
    majority), and each metric's median over the runs that reported it (NaN when none did)."""

    scene: str
    n_runs: int
    n_ok: int
    values: Mapping[str, float]

    @property
    def ok(self) -> bool:
        return scene_ok([True] * self.n_ok + [False] * (self.n_runs - self.n_ok))


def scene_values(runs: Sequence[FinishedRun], metrics: Sequence[str]) -> dict[str, SceneValue]:
    """Scene label -> :class:`SceneValue` of ``runs`` (one arm's), in first-seen order."""
    by_scene: dict[str, list[FinishedRun]] = {}
    for r in runs:
        by_scene.setdefault(scene_of(r.plan), []).append(r)
    out = {}
    for scene, group in by_scene.items():
        values = {m: scene_value(run_metric(r, m) for r in group) for m in metrics}
        out[scene] = SceneValue(scene, len(group), sum(run_status(r) == "ok" for r in group), values)
    return out


@dataclass(frozen=True)
class ArmTests:
    """Arm B against arm A: the design (``paired`` by scene, ``independent`` reruns of one scene, or ``none``), the
    common scenes, the ok counts (scenes ok for a paired design, runs ok otherwise) and the tests, ok first then
    one per metric (each with the medians it compared); ``reason`` says why there is no test."""

    design: str
    scenes: tuple[str, ...]
    ok_a: int
    n_a: int
    ok_b: int
    n_b: int
    tests: tuple[PairTest, ...]
    reason: str = ""

    @property
    def n_pairs(self) -> int:
        return len(self.scenes) if self.design == PAIRED else 0


def arm_tests(
    runs_a: Sequence[FinishedRun], runs_b: Sequence[FinishedRun], metrics: Sequence[str], *, arm_a: str = "",
    arm_b: str = "", n_boot: int = 2000, seed: int = 0,
) -> ArmTests:
    """The tests of B against A on ok and each of ``metrics`` (module docstring: paired by scene on >= 2 common
    scenes, independent reruns of one common scene, else none), labelled ``arm_a`` and ``arm_b``."""
    va, vb = scene_values(runs_a, metrics), scene_values(runs_b, metrics)
    common = tuple(s for s in va if s in vb)
    if not common:
        none = tuple(replace(_no_test(m), arm_a=arm_a, arm_b=arm_b) for m in (OK_METRIC, *metrics))
        return ArmTests(NO_TEST, (), 0, 0, 0, 0, none, NO_COMMON_SCENE)
    if len(common) < MIN_PAIRS:
        return _independent(runs_a, runs_b, metrics, common[0], arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed)
    a, b = [va[s] for s in common], [vb[s] for s in common]
    tests = [paired_test([float(x.ok) for x in a], [float(x.ok) for x in b], binary=True, metric=OK_METRIC,
                         arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed)]  # fmt: skip
    for m in metrics:
        tests.append(paired_test([x.values[m] for x in a], [x.values[m] for x in b], binary=False, metric=m,
                                 arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed))  # fmt: skip
    return ArmTests(PAIRED, common, sum(x.ok for x in a), len(a), sum(x.ok for x in b), len(b), tuple(tests))


def _independent(
    runs_a: Sequence[FinishedRun], runs_b: Sequence[FinishedRun], metrics: Sequence[str], scene: str, *,
    arm_a: str, arm_b: str, n_boot: int, seed: int,
) -> ArmTests:
    """The older design: the reruns of the one common scene as two independent samples."""
    ra = [r for r in runs_a if scene_of(r.plan) == scene]
    rb = [r for r in runs_b if scene_of(r.plan) == scene]
    ok_a = [float(run_status(r) == "ok") for r in ra]
    ok_b = [float(run_status(r) == "ok") for r in rb]
    tests = [pair_test(ok_a, ok_b, binary=True, metric=OK_METRIC, arm_a=arm_a, arm_b=arm_b, n_boot=n_boot,
                       seed=seed)]  # fmt: skip
    for m in metrics:
        tests.append(pair_test([run_metric(r, m) for r in ra], [run_metric(r, m) for r in rb], binary=False,
                               metric=m, arm_a=arm_a, arm_b=arm_b, n_boot=n_boot, seed=seed))  # fmt: skip
    floored = tuple(replace(t, floor=_independent_floor(t.n_a, t.n_b)) for t in tests)
    return ArmTests(INDEPENDENT, (scene,), int(sum(ok_a)), len(ra), int(sum(ok_b)), len(rb), floored,
                    f"reruns of one scene ({scene})")  # fmt: skip


def _independent_floor(n_a: int, n_b: int) -> float:
    """The smallest two-sided p of Fisher's or the Mann-Whitney test on n_a against n_b values: 2 / C(n_a + n_b,
    n_a), every value of one arm beyond every value of the other (NaN without values)."""
    return min(1.0, 2.0 / math.comb(n_a + n_b, n_a)) if n_a and n_b else math.nan


def _no_test(metric: str) -> PairTest:
    nan = math.nan
    return PairTest(NO_TEST, metric, 0, 0, nan, nan, nan, "", nan, nan, nan)
