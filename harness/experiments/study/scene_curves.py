"""The study's scenes as a population: cumulative curves per scene family, and each system's spread within a scene.

**Cumulative curves** (:func:`scene_curves`), as the monocular-VO benchmarks show results (the TUM monoVO
benchmark: the fraction of runs below each error): per scene family and arm, one value per scene
(:func:`harness.experiments.by_scene.scene_values`: the median of its reruns), then the fraction of the arm's
scenes whose correct fraction is >= x, and whose ATE (Sim(3), m) is <= x. A scene without an ATE (nothing aligned)
never counts as below an error, so a curve ends at the share of scenes that had one; a scene without a correct
fraction counts as 0.

**Spread within a scene** (:func:`scene_spreads`): from the scenes an arm ran more than once (``repeat_scenes``),
the range (max - min) of tracked fraction and of ATE over its reruns on that scene: the system's own
nondeterminism at lockstep pacing, never replicates of a comparison.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.experiments.by_scene import family_label, scene_of, scene_values
from harness.experiments.document import Section, fmt, slug
from harness.experiments.study import plots
from harness.experiments.sweep.sweepdir import FinishedRun, run_metric, run_status

CORRECT, ATE = "correct_fraction", "ate_sim3_rmse"


@dataclass(frozen=True)
class SceneCurve:
    """One arm on one scene family: its per-scene correct fractions and ATEs (NaN where a scene has none), sorted
    ascending with NaN last, and how many scenes."""

    family: str
    arm_id: str
    n_scenes: int
    correct: tuple[float, ...]
    ate: tuple[float, ...]

    def share_correct_at_least(self, x: float) -> float:
        """Fraction of the scenes whose correct fraction is >= ``x`` (NaN counts as 0)."""
        return sum(1 for v in self.correct if (v if math.isfinite(v) else 0.0) >= x) / self.n_scenes

    def share_ate_at_most(self, x: float) -> float:
        """Fraction of the scenes whose ATE is <= ``x`` m (a scene without an ATE never is)."""
        return sum(1 for v in self.ate if math.isfinite(v) and v <= x) / self.n_scenes


def _by(runs: Sequence[FinishedRun], key: str) -> dict[tuple[str, str], list[FinishedRun]]:
    out: dict[tuple[str, str], list[FinishedRun]] = {}
    for r in runs:
        second = r.plan.arm_id if key == "arm" else scene_of(r.plan)
        out.setdefault((family_label(r.plan), second), []).append(r)
    return out


def _sorted(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(sorted(values, key=lambda v: (not math.isfinite(v), v)))


def scene_curves(runs: Sequence[FinishedRun]) -> list[SceneCurve]:
    """One :class:`SceneCurve` per scene family and arm, in plan order."""
    out = []
    for (family, arm_id), group in _by(runs, "arm").items():
        values = list(scene_values(group, [CORRECT, ATE]).values())
        out.append(SceneCurve(family, arm_id, len(values), _sorted([v.values[CORRECT] for v in values]),
                              _sorted([v.values[ATE] for v in values])))  # fmt: skip
    return out


@dataclass(frozen=True)
class SceneSpread:
    """One arm's reruns of one scene: their statuses, tracked fractions and ATEs (m), and the range of each
    (max - min over the reruns that reported it; NaN with fewer than two)."""

    family: str
    scene: str
    arm_id: str
    n_runs: int
    statuses: tuple[str, ...]
    tracked: tuple[float, ...]
    ate: tuple[float, ...]
    tracked_range: float
    ate_range: float


def _range(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return max(finite) - min(finite) if len(finite) >= 2 else math.nan


def scene_spreads(runs: Sequence[FinishedRun]) -> list[SceneSpread]:
    """One :class:`SceneSpread` per arm and scene with at least two finished runs, in plan order."""
    groups: dict[tuple[str, str, str], list[FinishedRun]] = {}
    for r in runs:
        groups.setdefault((family_label(r.plan), scene_of(r.plan), r.plan.arm_id), []).append(r)
    out = []
    for (family, scene, arm_id), group in groups.items():
        if len(group) < 2:
            continue
        tracked = tuple(run_metric(r, "tracked_fraction") for r in group)
        ate = tuple(run_metric(r, ATE) for r in group)
        out.append(SceneSpread(family, scene, arm_id, len(group), tuple(run_status(r) for r in group), tracked, ate,
                               _range(tracked), _range(ate)))  # fmt: skip
    return out


def _arm_label(arm_id: str) -> str:
    """An arm without its family: ``orbslam2 n_features=3000``, ``dso``."""
    parts = arm_id.split("/")
    return parts[0] if parts[-1] == "default" or len(parts) < 3 else f"{parts[0]} {parts[-1]}"


def curves_section(curves: list[SceneCurve], out_dir: Path, fig_dir: Path, figures: list[Path]) -> Section:
    sec = Section("Study: cumulative curves over scenes")
    sec.para("Per scene family, one curve per arm, as the monocular-VO benchmarks show results: left, the fraction of "
             "the arm's scenes whose correct fraction is at least x; right, the fraction whose ATE (Sim(3)-aligned, "
             "m) is at most x. One value per scene, the median of its reruns; a scene without an ATE never counts "
             "as below an error (the curve ends at the share of scenes that had one).")
    families = list(dict.fromkeys(c.family for c in curves))
    if not families:
        sec.para("No finished run.")
        return sec
    for family in families:
        mine = [c for c in curves if c.family == family]
        path = fig_dir / f"study_curves_{slug(family)}.png"
        plots.cumulative_figure(family, [(_arm_label(c.arm_id), c.n_scenes, c.correct, c.ate) for c in mine], path)
        figures.append(path)
        sec.figure(path, f"{family}: share of scenes with correct fraction >= x and ATE <= x, per arm", out_dir)
        sec.add_table(["arm", "scenes", "median correct fraction", "scenes with correct fraction >= 0.5",
                       "scenes with an ATE", "median ATE [m] (scenes with one)"], [
            [_arm_label(c.arm_id), str(c.n_scenes), fmt(_median(c.correct), 3),
             f"{round(c.share_correct_at_least(0.5) * c.n_scenes)}/{c.n_scenes}",
             f"{sum(math.isfinite(v) for v in c.ate)}/{c.n_scenes}", fmt(_median(c.ate), 3)] for c in mine])
    return sec


def _median(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def spread_section(spreads: list[SceneSpread], out_dir: Path, fig_dir: Path, figures: list[Path]) -> Section:
    sec = Section("Study: spread within a scene")
    sec.para("Each arm's reruns of one scene (the scenes of repeat_scenes): the range (max - min) of tracked fraction "
             "and of ATE over the reruns. This is the system's own nondeterminism on one world and path; it is "
             "reported on its own and never used as the replicates of a comparison (those are scenes).")
    if not spreads:
        sec.para("No scene was run more than once by an arm.")
        return sec
    path = fig_dir / "study_spread_within_scene.png"
    plots.spread_figure([(f"{_arm_label(s.arm_id)} {s.family}/{s.scene}", s.tracked, s.ate) for s in spreads], path)
    figures.append(path)
    sec.figure(path, "spread within a scene: each rerun's tracked fraction and ATE, per arm and scene", out_dir)
    sec.add_table(["arm", "scene family", "scene", "reruns", "statuses", "tracked fractions", "range",
                   "ATE [m]", "range [m]"], [
        [_arm_label(s.arm_id), s.family, s.scene, str(s.n_runs), ", ".join(s.statuses),
         ", ".join(fmt(v, 3) for v in s.tracked), fmt(s.tracked_range, 3), ", ".join(fmt(v, 3) for v in s.ate),
         fmt(s.ate_range, 3)] for s in spreads])  # fmt: skip
    return sec
