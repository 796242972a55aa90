"""Fig. 2c as numbers: points per map, how dense each system's cloud is along the path it tracked, and how much
of it lies on the ground.

**On the ground.** The map points are moved into the ground-truth frame (x east, y north, z up, metres) by the
Sim(3) of the map segment they belong to (:func:`harness.experiments.study.build.aligned_points`). The ground under a
point is the ground-truth camera position nearest to it horizontally, lowered by the camera's height above the
ground (the generator's ``camera_height_m``, from the dataset's manifest). A point is on the ground when its height
above that ground lies within half the camera height either way: nearer the ground than the height the camera
travels at. Without ground truth or a known camera height the fraction is not computed.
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
from harness.experiments.report.runframes import dataset_source, runs_by_dataset
from harness.experiments.stats import compare_samples
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    Verdict,
    dataset_name,
    fmt_num,
    status,
)
from harness.experiments.study.density_plot import density_figure
from harness.experiments.study.geometry import DatasetReference, aligned_points, run_geometry, tracked_path_m
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.formats.ply import read_ply
from harness.run.schema import POINTS
from harness.synth.catalog import read_generator_params

#: A point is on the ground within this fraction of the camera height above or below the ground.
GROUND_BAND = 0.5
#: Fewer runs with a cloud than this on either side: the density comparison cannot tell.
MIN_RUNS = 2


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


@dataclass(frozen=True)
class CloudVerdict:
    dataset: str
    analogue: str | None
    claim: str
    subject: str
    values: str
    verdict: str
    why: str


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
            path = Path(r.record.run_dir) / POINTS
            if not path.is_file():
                continue
            try:
                n_points = len(read_ply(path)[0])
            except HarnessError:
                continue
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
                                 n_points, path_m, n_points / path_m if path_m > 0 else math.nan, ground, below))
    return rows, aligned


def density_verdict(denser: Sequence[float], other: Sequence[float], alpha: float = 0.05,
                    names: tuple[str, str] = ("A", "B")) -> Verdict:
    """The points per metre of tracked path of the system the paper found denser (``denser``, one value per run)
    against another's (``other``; ``names``: the two systems): agrees when the first's are higher (Mann-Whitney
    p < alpha, bootstrap interval of the median difference above zero), differs when lower, cannot tell otherwise
    or with fewer than :data:`MIN_RUNS` runs on a side."""
    a = [v for v in denser if math.isfinite(v)]
    b = [v for v in other if math.isfinite(v)]
    if min(len(a), len(b)) < MIN_RUNS:
        return Verdict(CANNOT_TELL, f"{len(a)} {names[0]} and {len(b)} {names[1]} run(s) with a cloud, fewer than "
                       f"{MIN_RUNS}")
    c = compare_samples(b, a, alpha=alpha)
    text = f"median {c.median_b:.3g} vs {c.median_a:.3g} points/m, p = {c.p_value:.2g}"
    if c.p_value < alpha and c.ci_low > 0:
        return Verdict(AGREES, f"{names[0]} denser: {text}")
    if c.p_value < alpha and c.ci_high < 0:
        return Verdict(DIFFERS, f"{names[1]} denser: {text}")
    return Verdict(CANNOT_TELL, f"no clear difference: {text}")


def ground_verdict(fractions: Sequence[float]) -> Verdict:
    """"Mostly on the ground" (one fraction per run): agrees when every run with a measured cloud has more than
    half of its points on the ground, differs when none has, cannot tell when the runs disagree or none is measured."""
    f = [v for v in fractions if math.isfinite(v)]
    if not f:
        return Verdict(CANNOT_TELL, "no run with an aligned cloud, ground truth and a known camera height")
    above = sum(v > 0.5 for v in f)
    text = f"{above} of {len(f)} run(s) with more than half on the ground (median {np.median(f):.2f})"
    if above == len(f):
        return Verdict(AGREES, text)
    if above == 0:
        return Verdict(DIFFERS, text)
    return Verdict(CANNOT_TELL, text)


def cloud_verdicts(rows: Sequence[CloudRow], datasets: Sequence[str], alpha: float,
                   study: StudyConfig) -> list[CloudVerdict]:
    """Per dataset and arm of the systems the study's claims name: the denser system's density against the arm's
    (``study.density``), and the arm's ground fraction (``study.ground``)."""
    density, ground = study.density, study.ground
    named = ({density.than} if density is not None else set()) | (set(ground.systems) if ground is not None else set())
    out = []
    for dataset in datasets:
        name = dataset_name(dataset)
        analogue = paper_analogue(dataset, study)
        here = [r for r in rows if r.dataset == name]
        for arm in sorted({r.arm_id for r in here if r.system in named}):
            mine = [r for r in here if r.arm_id == arm]
            system, label = mine[0].system, arm.split("/")[-1]
            if density is not None and system == density.than:
                denser = [r.points_per_m for r in here if r.system == density.denser]
                v = density_verdict(denser, [r.points_per_m for r in mine], alpha, (density.denser, system))
                out.append(CloudVerdict(name, analogue, density.quote, f"{density.denser} vs {system} {label}",
                                        f"points/m {density.denser} {_list(denser)}; {system} "
                                        f"{_list([r.points_per_m for r in mine])}", v.verdict, v.why))
            if ground is not None and system in ground.systems:
                v = ground_verdict([r.ground_fraction for r in mine])
                out.append(CloudVerdict(name, analogue, ground.quote, f"{system} {label}", "on the ground "
                                        f"{_list([r.ground_fraction for r in mine])}", v.verdict, v.why))
    return out


def _list(values: Sequence[float]) -> str:
    return ", ".join(fmt_num(v) for v in values) or "none"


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
    header = ["dataset", "paper's dataset", "claim", "runs", "values", "verdict"]
    sec.add_table(header, [[v.dataset, v.analogue or "-", v.claim, v.subject, v.values, f"{v.verdict}: {v.why}"]
                           for v in verdicts])
    arms: dict[tuple[str, str], list[CloudRow]] = {}
    for r in rows:
        arms.setdefault((r.dataset, r.arm_id), []).append(r)
    sec.add_table(["dataset", "arm", "runs with a cloud", "median points", "median points/m", "median on the ground",
                   "median below the ground"], [
        [d, a.split("/", 1)[0] + " " + a.split("/")[-1], str(len(g)), fmt_num(_median([c.n_points for c in g])),
         fmt_num(_median([c.points_per_m for c in g])), fmt_num(_median([c.ground_fraction for c in g])),
         fmt_num(_median([c.below_ground_fraction for c in g]))] for (d, a), g in arms.items()])  # fmt: skip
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
