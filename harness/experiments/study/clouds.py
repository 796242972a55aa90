"""Fig. 2c as numbers: points per map, how dense each system's cloud is along the path it tracked, and how much
of it lies on the ground.

**On the ground.** The map points are moved into the ground-truth frame (x east, y north, z up, metres) by the
Sim(3) of the map segment they belong to (:func:`harness.experiments.study.build.aligned_points`). The ground under a
point is the ground-truth camera position nearest to it horizontally, lowered by the camera's height above the
ground (the generator's ``camera_height_m``, from the dataset's manifest). A point is on the ground when its height
above that ground lies within half the camera height either way: nearer the ground than the height the camera
travels at. Without ground truth or a known camera height the fraction is not computed.

**Over scenes.** The replicate is a scene: per scene, the median over its runs. Density (test ``paired``): per
scene the log of the ratio of the denser system's points per metre to the arm's; the exact Wilcoxon signed-rank
test over the scenes (:func:`harness.stats.pairtest.paired_test`) with the median ratio and its interval
bootstrapped over scenes. Agrees when p < alpha and the interval of the ratio lies above 1, differs when p < alpha
and it lies below 1 (the other map denser on most scenes contradicts the claim), cannot tell otherwise; when the
scenes are too few for any p below alpha (the test's attainable floor, 2 / 2^n) it cannot tell (n scenes). Ten
scenes all one way give p = 2/1024. The ground (test ``paired``): per scene the fraction on the ground against
one half, by the same test: agrees when the fractions lie significantly above one half, differs when below.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from harness.errors import HarnessError
from harness.experiments.config import StudyConfig
from harness.experiments.document import Section, slug
from harness.experiments.paper_claims import DensityClaim, Falsifiable
from harness.experiments.runframes import dataset_source, runs_by_dataset
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    ClaimVerdict,
    dataset_name,
    no_test,
    not_testable,
    status,
)
from harness.experiments.study.density_plot import density_figure
from harness.experiments.study.geometry import DatasetReference, aligned_points, run_geometry, tracked_path_m
from harness.experiments.study.testable import family_of, median_or_nan, scene_label, untestable
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.numbers import interval, number_or_na
from harness.run.folder import RunFolder
from harness.stats.pairtest import PairTest, paired_test
from harness.synth.embedded import read_generator_params

#: A point is on the ground within this fraction of the camera height above or below the ground.
GROUND_BAND = 0.5
#: The share of a map on the ground that "the majority of the tracked features" speaks of.
GROUND_MAJORITY = 0.5
#: What contradicts each claim on the maps unless the experiment states it.
DENSITY_CONTRADICTED_BY = "the other map denser, paired by scene (Wilcoxon p < alpha, median ratio below 1)"
GROUND_CONTRADICTED_BY = "less than half of the points on the ground, over scenes (Wilcoxon p < alpha)"


@dataclass(frozen=True)
class CloudRow:
    """One run's map: points in points.ply, the reference path it tracked (m), points per metre of that path, and
    the fraction of its (aligned, at most 20000 sampled) points on the ground."""

    arm_id: str
    system: str
    dataset: str
    repeat: int
    status: str
    n_points: int
    tracked_path_m: float
    points_per_m: float
    ground_fraction: float
    below_ground_fraction: float
    family: str = ""  # the scene family (its dataset for a plain entry)
    scene: str = ""  # the scene's label in its family


@dataclass(frozen=True)
class CloudVerdict:
    """One claim on the maps of one arm over a family's scenes (``dataset``: the family), its test, what would
    contradict it, the per-scene values and the verdict."""

    dataset: str
    analogue: str | None
    claim: str
    subject: str
    values: str
    verdict: str
    why: str
    test: str = "paired"
    contradicted_by: str = ""
    n_scenes: int = 0


def height_above_ground(points: np.ndarray, camera_positions: np.ndarray, camera_height_m: float) -> np.ndarray:
    """(N,) height (m) of each point (N,3) above the ground under it: the nearest camera position (M,3)
    horizontally, lowered by ``camera_height_m``; all in one z-up frame."""
    cams = np.asarray(camera_positions, dtype=np.float64)
    _, k = cKDTree(cams[:, :2]).query(np.asarray(points)[:, :2])
    return np.asarray(points)[:, 2] - (cams[k, 2] - camera_height_m)


def ground_fractions(heights: np.ndarray, camera_height_m: float) -> tuple[float, float]:
    """(on the ground, below it) as fractions of the points: within ``GROUND_BAND`` x the camera height of the
    ground, and further below it; NaN without points."""
    if not len(heights):
        return math.nan, math.nan
    band = GROUND_BAND * camera_height_m
    return float(np.mean(np.abs(heights) <= band)), float(np.mean(heights < -band))


def cloud_rows(runs: Sequence[FinishedRun], refs: dict[str, DatasetReference]) -> tuple[list[CloudRow], dict]:
    """A :class:`CloudRow` per finished run with a points.ply, and the aligned points per run id (for figures)."""
    rows, aligned = [], {}
    for dataset, group in runs_by_dataset(runs).items():
        ref = refs.get(dataset)
        reference = ref.reference if ref is not None and ref.kind == "ground truth" else None
        params = read_generator_params(Path(dataset_source(dataset, group)))
        height = params.camera_height_m if params is not None else None
        for r in group:
            try:
                points = RunFolder(Path(r.record.run_dir)).points()
            except HarnessError:
                continue
            if points is None:
                continue
            n_points = len(points[0])
            path_m = tracked_path_m(r, ref.reference if ref is not None else None)
            ground = below = math.nan
            if reference is not None:
                pts = aligned_points(run_geometry(r, reference))
                if pts is not None:
                    aligned[r.record.run_id] = (pts, n_points)
                    if height is not None:
                        ground, below = ground_fractions(height_above_ground(pts, reference.positions, height),
                                                         height)
            rows.append(CloudRow(r.plan.arm_id, r.plan.system, dataset_name(dataset), r.plan.repeat, status(r),
                                 n_points, path_m, n_points / path_m if path_m > 0 else math.nan, ground, below,
                                 family_of(r), scene_label(r)))
    return rows, aligned


def scene_values(rows: Sequence[CloudRow], value: str) -> dict[str, float]:
    """Scene label -> the median over its rows of the field ``value`` (finite values only; scenes without one
    are left out)."""
    by_scene: dict[str, list[float]] = {}
    for r in rows:
        by_scene.setdefault(r.scene or r.dataset, []).append(float(getattr(r, value)))
    medians = {k: median_or_nan(v) for k, v in by_scene.items()}
    return {k: v for k, v in medians.items() if math.isfinite(v)}


def paired_verdict(test: PairTest, alpha: float, above: str, below: str) -> ClaimVerdict:
    """A paired test over scenes read as a claim that the effect is positive: agrees when p < alpha and its
    interval lies above 0 (``above`` says what it shows), differs when p < alpha and below 0 (``below``), "cannot
    tell (n scenes)" when the test's attainable floor is not below alpha, cannot tell otherwise."""
    n = test.n_pairs
    if n == 0:
        return no_test("no scene with a value on both sides")
    text = f"Wilcoxon over {n} scene(s) p = {test.p:.2g}"
    if not test.floor < alpha:
        return ClaimVerdict(f"{CANNOT_TELL} ({n} scene{'s' if n != 1 else ''})",
                       f"{text}; the smallest p {n} scene(s) allow is {test.floor:.2g}, not below {alpha:g}")
    if test.p < alpha and test.ci_low > 0:
        return ClaimVerdict(AGREES, f"{above}: {text}")
    if test.p < alpha and test.ci_high < 0:
        return ClaimVerdict(DIFFERS, f"{below}: {text}")
    return ClaimVerdict(CANNOT_TELL, f"no clear difference: {text}")


def density_verdict(denser: dict[str, float], other: dict[str, float], alpha: float = 0.05,
                    names: tuple[str, str] = ("A", "B")) -> tuple[ClaimVerdict, int]:
    """Points per metre of tracked path of the system the paper found denser (``denser``: scene -> its median)
    against another's (``other``; ``names``: the two systems), paired by scene on the log ratio (module
    docstring); (verdict, scenes compared)."""
    scenes = [k for k in denser if k in other and denser[k] > 0 and other[k] > 0]
    test = paired_test([math.log(other[k]) for k in scenes], [math.log(denser[k]) for k in scenes], binary=False,
                       metric="log_points_per_m_ratio")
    ratio = (f"{sum(denser[k] > other[k] for k in scenes)} of {len(scenes)} scene(s) denser, median ratio "
             f"{math.exp(test.effect):.3g} {interval(math.exp(test.ci_low), math.exp(test.ci_high))}"
             if scenes else "")
    v = paired_verdict(test, alpha, f"{names[0]} denser, {ratio}", f"{names[1]} denser, {ratio}")
    if v.verdict not in (AGREES, DIFFERS) and ratio:
        v = ClaimVerdict(v.verdict, f"{v.why}; {ratio}")
    return v, len(scenes)


def ground_verdict(fractions: dict[str, float], alpha: float = 0.05) -> tuple[ClaimVerdict, int]:
    """"Mostly on the ground" (``fractions``: scene -> the median fraction of its runs' points on the ground),
    tested against one half over scenes (module docstring); (verdict, scenes)."""
    if not fractions:
        return no_test("no scene with an aligned cloud, ground truth and a known camera height"), 0
    values = list(fractions.values())
    test = paired_test([GROUND_MAJORITY] * len(values), values, binary=False, metric="ground_fraction")
    text = (f"more than half on the ground on {sum(v > GROUND_MAJORITY for v in values)} of {len(values)} "
            f"scene(s) (median {np.median(values):.2f})")
    v = paired_verdict(test, alpha, text, text)
    return (ClaimVerdict(v.verdict, f"{v.why}; {text}") if v.verdict not in (AGREES, DIFFERS) else v), len(values)


def _density(here: list[CloudRow], mine: list[CloudRow], density: DensityClaim, label: str, alpha: float
             ) -> tuple[str, str, ClaimVerdict, int]:
    """(subject, values, verdict, scenes) of the density claim on one arm's rows ``mine`` of a family."""
    system = mine[0].system
    denser = scene_values([r for r in here if r.system == density.denser], "points_per_m")
    other = scene_values(mine, "points_per_m")
    v, n = density_verdict(denser, other, alpha, (density.denser, system))
    values = f"points/m per scene {density.denser} {_list(list(denser.values()))}; {system} " + _list(
        list(other.values()))
    return f"{density.denser} vs {system} {label}", values, v, n


def cloud_verdicts(rows: Sequence[CloudRow], datasets: Sequence[str], alpha: float,
                   study: StudyConfig, refs: dict[str, DatasetReference] | None = None) -> list[CloudVerdict]:
    """Per scene family (``datasets``: the families, in order) and arm of the systems the study's claims name:
    the denser system's density against the arm's (``study.density``) and the arm's ground fraction
    (``study.ground``), over the family's scenes; a claim whose needs the scenes lack (``refs``: the scenes'
    references) is not testable here."""
    density, ground = study.density, study.ground
    named = ({density.than} if density is not None else set()) | (set(ground.systems) if ground is not None else set())
    out = []
    for family in datasets:
        name = dataset_name(family)
        analogue = paper_analogue(family, study)
        here = [r for r in rows if (r.family or r.dataset) in (family, name)]
        for arm in sorted({r.arm_id for r in here if r.system in named}):
            mine = [r for r in here if r.arm_id == arm]
            system, label = mine[0].system, arm.split("/")[-1]
            if density is not None and system == density.than:
                subject, values, v, n = _density(here, mine, density, label, alpha)
                v = _testable(density, mine, refs) or v
                out.append(CloudVerdict(name, analogue, density.quote, subject, values, v.verdict, v.why, "paired",
                                        density.contradicted_by or DENSITY_CONTRADICTED_BY, n))
            if ground is not None and system in ground.systems:
                fractions = scene_values(mine, "ground_fraction")
                v, n = ground_verdict(fractions, alpha)
                v = _testable(ground, mine, refs, ("ground_truth",)) or v
                out.append(CloudVerdict(name, analogue, ground.quote, f"{system} {label}", "on the ground per scene "
                                        f"{_list(list(fractions.values()))}", v.verdict, v.why,
                                        (ground.test.value if ground.test else "paired"),
                                        ground.contradicted_by or GROUND_CONTRADICTED_BY, n))
    return out


def _testable(claim: Falsifiable, rows: Sequence[CloudRow], refs: dict[str, DatasetReference] | None,
              needs: tuple[str, ...] = ()) -> ClaimVerdict | None:
    """"not testable here" when the rows' scenes lack what ``claim`` needs (and ``needs``); None otherwise."""
    if refs is None:
        return None
    scenes = [d for d in refs if dataset_name(d) in {r.dataset for r in rows}]
    if not scenes:
        return None
    merged = claim.model_copy(update={"needs": list(dict.fromkeys([*claim.needs, *needs]))})
    reason = untestable(merged, scenes, refs)
    return not_testable(reason) if reason is not None else None


def _list(values: Sequence[float]) -> str:
    return ", ".join(number_or_na(v) for v in values) or "none"


def cloud_section(rows: list[CloudRow], verdicts: list[CloudVerdict], aligned: dict, runs: Sequence[FinishedRun],
                  refs: dict[str, DatasetReference], out_dir: Path, fig_dir: Path, figures: list[Path],
                  study: StudyConfig) -> Section:
    sec = Section("Study: point-cloud density and the ground (Fig. 2c)")
    sec.para("Points: the vertices of each run's points.ply; points/m: over the reference path between the run's "
             "first and last tracked frame. On the ground: the map points moved onto the ground truth by the "
             "Sim(3) of their map segment, within half the camera height (the generator's camera_height_m) of "
             "the ground, the ground being the nearest ground-truth camera position lowered by that height.")
    if study.density is None and study.ground is None:
        sec.para("No claim on the maps (study.density, study.ground) stated in the experiment.")
    sec.para("Each claim over the family's scenes (one value a scene: the median of its runs), test paired: the "
             "exact Wilcoxon signed-rank test over scenes (density: the per-scene log ratio of points per metre; the "
             f"ground: the per-scene fraction against {GROUND_MAJORITY:g}); too few scenes for a p below alpha cannot "
             "tell (n scenes).")
    header = ["family", "paper's dataset", "claim", "runs", "scenes", "values", "test", "contradicted by", "verdict"]
    sec.add_table(header, [[v.dataset, v.analogue or "-", v.claim, v.subject, str(v.n_scenes), v.values, v.test,
                            v.contradicted_by, f"{v.verdict}: {v.why}"] for v in verdicts])
    arms: dict[tuple[str, str], list[CloudRow]] = {}
    for r in rows:
        arms.setdefault((r.dataset, r.arm_id), []).append(r)
    sec.add_table(["dataset", "arm", "runs with a cloud", "median points", "median points/m", "median on the ground",
                   "median below the ground"], [
        [d, a.split("/", 1)[0] + " " + a.split("/")[-1], str(len(g)), number_or_na(_median([c.n_points for c in g])),
         number_or_na(_median([c.points_per_m for c in g])), number_or_na(_median([c.ground_fraction for c in g])),
         number_or_na(_median([c.below_ground_fraction for c in g]))] for (d, a), g in arms.items()])  # fmt: skip
    for dataset, group in runs_by_dataset(runs).items():
        ref = refs.get(dataset)
        panels = []
        for system in dict.fromkeys(r.plan.system for r in group):
            have = [(aligned[run.record.run_id], run) for run in group if run.plan.system == system
                    and run.record.run_id in aligned]
            if have:
                (pts, n), best = max(have, key=lambda x: x[0][1])
                panels.append((f"{system} #{best.plan.repeat} ({n} points)", pts, n))
        if not panels or ref is None or ref.reference is None:
            continue
        path = fig_dir / f"study_density_{slug(dataset_name(dataset))}.png"
        density_figure(ref.reference.positions, panels, f"{dataset_name(dataset)}: map points per m², top-down",
                       path)
        figures.append(path)
        sec.figure(path, f"{dataset_name(dataset)}: top-down density of each system's largest aligned map", out_dir)
    return sec


def _median(values: Sequence[float | int]) -> float:
    f = [v for v in values if math.isfinite(v)]
    return float(np.median(f)) if f else math.nan
