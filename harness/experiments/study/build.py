"""The paper-study section of ``harness report``: the sweep read as Garforth & Webb's study (ICRA 2019).

Written for a sweep whose experiment has a ``study:`` block (:class:`harness.experiments.config.StudyConfig`):

- **the claims** (:mod:`harness.experiments.study.claim_table`): each claim of the experiment with its test, the
  outcome that would contradict it and when the data cannot;
- **findings**: per arm x scene family, over its scenes (a scene is ok / initialised when most of its runs with a
  system outcome are: ok, lost, not_initialised, diverged; runs that crashed, timed out, ran out of memory or wrote
  bad output say nothing about the system), the run and status counts, the medians over scenes of the tracked
  fraction and the Sim(3) ATE (m), beside the paper's claim for that arm as the experiment states it
  (``study.claims`` on the paper's dataset the family's preset stands for, ``study.analogues``), its test and the
  verdict (:mod:`harness.experiments.study.claims`; "not testable here" by :mod:`harness.experiments.study.testable`);
- **out/back trajectories** (the paper's Fig. 2b): per dataset one panel per system, ground truth and GPS with
  every run's tracked segments, each Sim(3)-aligned on its own onto the reference
  (:func:`harness.traj.tracking.segmented_ate`), coloured by leg: outbound before the reference's turning point
  (:func:`harness.traj.out_and_back.find_turn`), return after it, on the ground plane (x east, y north);
- **point clouds** (Fig. 2c): per dataset and system the ``points.ply`` of the run with most tracked frames, moved
  by the Sim(3) of the map segment the points belong to, top-down over the ground truth;
- **the return leg** (Fig. 2b; :mod:`harness.experiments.study.legs`): each run's return/outbound ratio against
  ground truth and GPS, measured again from its folder, a summary per arm and the paper's words judged from it,
  beside the top-down figures;
- **scale drift** per run against ground truth and GPS with its 95 % interval, or "cannot tell"
  (:mod:`harness.experiments.study.legs_report`); the stored metrics per run stay in ``study.json`` (``scale_drift``);
- **feature-count verdicts**: per system and dataset, the two values of ``study.compare`` (e.g. n_features 1000
  and 3000): Fisher's exact test on the ok counts, the exact Mann-Whitney test on tracked and correct fraction,
  effects with bootstrap intervals, Holm over the family (:mod:`harness.experiments.verdicts`);
- **appearance** (Fig. 3 and 4): ``harness appearance compare`` (:func:`harness.appearance.compare.compare_datasets`)
  over ``study.appearance_datasets``, each computed once with the paper's conventions (skip 30, 10 fps) through
  the appearance cache; a dataset path that does not exist is skipped with a note;
- **the paper's remaining findings** (:mod:`harness.experiments.study.paper_findings`): the appearance orderings, cloud
  density and the ground, loop closure, feature-based against direct, each with a verdict.

Figures go to ``OUT/figures/study_*.png`` and ``OUT/figures/appearance/``; the numbers to ``OUT/study.json``.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.appearance.cache import cache_dir, cached_statistics
from harness.appearance.compare import compare_datasets
from harness.appearance.settings import AppearanceSettings
from harness.catalog.named import open_sequence
from harness.errors import HarnessError
from harness.experiments.config import Experiment, StudyConfig, varied_label
from harness.experiments.document import Section, fmt, json_safe, markdown_page, slug
from harness.experiments.runframes import runs_by_dataset
from harness.experiments.study import plots
from harness.experiments.study.claim_table import claim_rows, claims_section
from harness.experiments.study.claims import (
    CLAIM_RATE,
    claim_verdict,
    matching_claim,
    min_scenes,
    paper_analogue,
    paper_claim,
    scene_outcomes,
)
from harness.experiments.study.common import dataset_name, initialised, interval, metric, status
from harness.experiments.study.cost import cost_section, repeatability, study_cost
from harness.experiments.study.geometry import (
    DatasetReference,
    aligned_points,
    ate_per_length,
    references,
    run_geometry,
    tracked_path_m,
)
from harness.experiments.study.legs import LegStudy, measure_legs
from harness.experiments.study.legs_report import drift_section, leg_section, traj_figure_path
from harness.experiments.study.maps import MapSearch, failure_map_section, map_searches
from harness.experiments.study.scene_curves import curves_section, scene_curves, scene_spreads, spread_section
from harness.experiments.study.testable import family_of, median_or_nan
from harness.experiments.sweep.sweepdir import FinishedRun, SweepRun, SweepSession, finished_runs
from harness.experiments.verdicts import study_verdicts, verdict_section
from harness.numbers import NA
from harness.settings import names_a_path
from harness.stats.arms import FeatureVerdict

log = logging.getLogger(__name__)

#: The study's sections on their own, beside the report.
FINDINGS_FILE = "findings.md"


@dataclass(frozen=True)
class Finding:
    """One arm (a system with its varied parameters) on one scene family (``dataset``: the family's name; a plain
    dataset is a family of one scene), aggregated over its scenes: how many scenes count as ok and initialised
    (more than half of a scene's runs with a system outcome), run counts beside them, medians over the scenes of
    each scene's median (tracked fraction 0..1, ATE in metres), what the paper saw on the dataset the family
    stands for, the test that decides (``test``), the outcome that would contradict it and the verdict."""

    system: str
    dataset: str
    params: str  # the arm's varied parameters, "k=v,..." ("" for a system at its defaults)
    n_scenes: int  # scenes with a run with a system outcome
    n_ok_scenes: int
    n_initialised_scenes: int
    n_runs: int
    n_initialised: int
    n_ok: int
    status_counts: dict[str, int]
    median_tracked_fraction: float  # median over scenes of the scene's median
    median_ate_sim3_rmse: float  # median over scenes of the scene's median
    n_ate: int  # scenes with an ATE
    median_ate_per_length: float  # ATE / aligned length (see aligned_length_m), median over scenes; NaN if none
    analogue: str | None  # the paper's dataset this one stands for
    claim: str
    test: str  # the test that decides (ok_rate), or "none" without a claim
    contradicted_by: str
    agreement: str  # agrees, differs, cannot tell (n scenes), not testable here, no test
    why: str


@dataclass(frozen=True)
class DriftRow:
    """Scale drift of one run (% per 100 m, with its 95 % interval) and its return/outbound scale ratio."""

    arm_id: str
    repeat: int
    status: str
    drift_pct_per_100m: float
    drift_ci95: tuple[float, float] | None
    method: str | None
    return_outbound_ratio: float
    ratio_ci95: tuple[float, float] | None
    tracked_path_m: float  # the reference's path between the first and last tracked frame; NaN without one
    source: str | None = None  # what the headline drift was measured against: gps or ground_truth
    drift_gt_pct_per_100m: float = math.nan  # the joint drift against ground truth where the run has both
    drift_gt_ci95: tuple[float, float] | None = None


@dataclass
class StudyResult:
    """Everything the study section computed (also written to ``study.json``)."""

    findings: list[Finding] = field(default_factory=list)
    verdicts: list[FeatureVerdict] = field(default_factory=list)
    drift: list[DriftRow] = field(default_factory=list)
    appearance_datasets: list[str] = field(default_factory=list)
    map_searches: list[MapSearch] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    json_path: Path | None = None
    paper: Any = None  # the paper's remaining findings (harness.experiments.study.paper_findings.PaperFindings)
    legs: LegStudy | None = None  # the return leg and the drift per reference (harness.experiments.study.legs)


# -- numbers -------------------------------------------------------------------------------------------------


def _median(values: Sequence[float]) -> tuple[float, int]:
    finite = [v for v in values if math.isfinite(v)]
    return (float(np.median(finite)) if finite else math.nan), len(finite)


def _scene_medians(group: Sequence[FinishedRun], value: Callable[[FinishedRun], float]) -> tuple[float, int]:
    """The median over scenes of each scene's median of ``value`` (NaN where none), and the scenes with one."""
    by_scene: dict[str, list[float]] = {}
    for r in group:
        by_scene.setdefault(r.plan.dataset, []).append(value(r))
    return _median([median_or_nan(v) for v in by_scene.values()])


def findings(runs: Sequence[SweepRun], refs: dict[str, DatasetReference], study: StudyConfig) -> list[Finding]:
    """One :class:`Finding` per arm x scene family of the finished runs, in plan order, beside the claims of
    ``study``; path lengths from ``refs``."""
    groups: dict[tuple[str, str], list[FinishedRun]] = {}
    for r in finished_runs(runs):
        groups.setdefault((r.plan.arm_id, family_of(r)), []).append(r)
    out = []
    for (_, family), group in groups.items():
        plan = group[0].plan
        counts: dict[str, int] = {}
        for s in (status(r) for r in group):
            counts[s] = counts.get(s, 0) + 1
        scenes = [s for s in scene_outcomes(group) if s.n_runs]
        tracked, _ = _scene_medians(group, lambda r: metric(r, "tracked_fraction"))
        ate, n_ate = _scene_medians(group, lambda r: metric(r, "ate_sim3_rmse"))
        per_length, _ = _scene_medians(group, lambda r: ate_per_length(
            r, refs[r.plan.dataset].reference if r.plan.dataset in refs else None))
        analogue = paper_analogue(family, study)
        kind, words = paper_claim(study, plan.system, analogue, plan.params)
        claim = matching_claim(study, plan.system, analogue, plan.params)
        test, contra, v = claim_verdict(claim, kind, scenes, group, refs)
        out.append(Finding(
            system=plan.system, dataset=dataset_name(family), params=varied_label(plan.params, plan.varied),
            n_scenes=len(scenes), n_ok_scenes=sum(s.ok for s in scenes),
            n_initialised_scenes=sum(s.initialised for s in scenes), n_runs=len(group),
            n_initialised=sum(1 for r in group if initialised(r)), n_ok=counts.get("ok", 0),
            status_counts=dict(sorted(counts.items())), median_tracked_fraction=tracked,
            median_ate_sim3_rmse=ate, n_ate=n_ate, median_ate_per_length=per_length, analogue=analogue, claim=words,
            test=test, contradicted_by=contra, agreement=v.verdict, why=v.why,
        ))
    return out


def drift_rows(runs: Sequence[SweepRun], refs: dict[str, DatasetReference]) -> list[DriftRow]:
    """Every finished run's scale drift and return/outbound ratio (NaN where not reported), with the path it
    tracked along its dataset's reference in ``refs``."""
    return [
        DriftRow(
            arm_id=r.plan.arm_id, repeat=r.plan.repeat, status=status(r),
            drift_pct_per_100m=metric(r, "scale_drift_pct_per_100m"),
            drift_ci95=interval(r.record.metrics.get("scale_drift_ci95_pct_per_100m")),
            method=r.record.metrics.get("scale_drift_method"),
            return_outbound_ratio=metric(r, "return_outbound_scale_ratio"),
            ratio_ci95=interval(r.record.metrics.get("return_outbound_scale_ratio_ci95")),
            tracked_path_m=tracked_path_m(r, refs[r.plan.dataset].reference if r.plan.dataset in refs else None),
            source=r.record.metrics.get("scale_drift_source"),
            drift_gt_pct_per_100m=metric(r, "scale_drift_gt_pct_per_100m"),
            drift_gt_ci95=interval(r.record.metrics.get("scale_drift_gt_ci95_pct_per_100m")),
        )
        for r in finished_runs(runs)
    ]


# -- sections ------------------------------------------------------------------------------------------------


def _na(v: float, digits: int = 4) -> str:
    return fmt(v, digits, missing=NA)


def _percent(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{100 * v:.2g} %"


def _ci(ci: tuple[float, float] | None) -> str:
    return "n/a" if ci is None else f"[{fmt(ci[0])}, {fmt(ci[1])}]"


def findings_section(rows: list[Finding], study: StudyConfig) -> Section:
    sec = Section("Study: findings against the paper")
    stands_for = ", ".join(f"{preset} for {paper}" for preset, paper in study.analogues.items()) or (
        "none stated in the experiment")
    sec.para("Per system, parameters and scene family, over its scenes (the replicate is a scene; reruns of a "
          "scene measure the system's own nondeterminism). A scene is initialised (at least one tracked frame) "
          "or tracked (status ok) when more than half of its runs with a system outcome (ok, lost, "
          "not_initialised, diverged) are; runs that crashed, timed out or ran out of memory say nothing of the "
          "system. Medians over the scenes of each scene's median (n: scenes with the metric). ATE / length: per "
          "run, the ATE over the distance of the reference each aligned segment spans (frame-weighted mean over "
          "segments, each aligned on its own). The paper's dataset each synthetic preset stands for "
          f"(study.analogues): {stands_for}. Test ok_rate: the exact 95 % Clopper-Pearson interval of the share "
          f"of scenes with the claimed outcome against {CLAIM_RATE:g}: agrees above it, differs below it, cannot "
          f"tell across it or on fewer than {min_scenes()} scenes (too few for either); a claim the data cannot "
          "contradict (a duration longer than the clips, ground truth or GPS the scenes lack) is not testable "
          "here; an arm the paper says nothing of runs no test.")
    header = ["system", "parameters", "family", "paper's dataset", "scenes", "initialised", "tracked (ok)", "runs",
              "statuses", "median tracked fraction", "median ATE Sim(3) [m] (n)", "ATE / length", "paper", "test",
              "contradicted by", "verdict"]
    body = [
        [f.system, f.params or "defaults", f.dataset, f.analogue or "-", str(f.n_scenes),
         f"{f.n_initialised_scenes}/{f.n_scenes}", f"{f.n_ok_scenes}/{f.n_scenes}", str(f.n_runs),
         ", ".join(f"{k} {v}" for k, v in f.status_counts.items()), _na(f.median_tracked_fraction, 3),
         f"{_na(f.median_ate_sim3_rmse)} ({f.n_ate})", _percent(f.median_ate_per_length),
         f.claim, f.test, f.contradicted_by, f"{f.agreement}: {f.why}"]
        for f in rows
    ]
    sec.add_table(header, body)
    return sec


def _system_panels(
    group: list[FinishedRun], systems: Sequence[str], ref: DatasetReference, notes: list[str]
) -> tuple[list[plots.LegPanel], list[plots.CloudPanel]]:
    """Per system with runs in ``group``: its legs panel (segments split at the turn) and its cloud panel (the
    run with the most tracked frames)."""
    panels, clouds = [], []
    for system in systems:
        geos = [run_geometry(r, ref.reference) for r in group if r.plan.system == system]
        if not geos:
            continue
        legs = []
        for g in geos:
            if g.note:
                notes.append(g.note)
            for t, xyz in g.segments:
                out = t <= ref.turn_s if ref.turn_s is not None else np.ones(len(t), bool)
                legs.append((xyz[out], xyz[~out]))
        n_ok = sum(1 for g in geos if status(g.run) == "ok")
        panels.append(plots.LegPanel(f"{system} ({n_ok}/{len(geos)} ok)", legs))
        best = max(geos, key=lambda g: g.n_tracked)
        pts = aligned_points(best) if best.n_tracked else None
        label = f"{system}: {best.run.plan.arm_id.split('/')[-1]} #{best.run.plan.repeat}"
        clouds.append(plots.CloudPanel(label if pts is not None else f"{system}: no map", pts))
    return panels, clouds


def geometry_sections(
    runs: Sequence[SweepRun], systems: Sequence[str], refs: dict[str, DatasetReference], out_dir: Path,
    fig_dir: Path, figures: list[Path], notes: list[str],
) -> tuple[Section, Section]:
    traj = Section("Study: outbound and return legs, top-down (Fig. 2b)")
    cloud = Section("Study: point clouds, top-down (Fig. 2c)")
    traj.para("Each run's tracked segments Sim(3)-aligned on their own onto the ground truth, coloured by leg "
              "(outbound before the reference's turning point, return after it); GPS fixes shifted onto the ground "
              "truth by their median offset (both east-north-up).")
    cloud.para("points.ply of the run with the most tracked frames per system, moved by the Sim(3) alignment of "
               "its map segment; ground truth for scale.")
    for dataset, group in runs_by_dataset(finished_runs(runs)).items():
        name = dataset_name(dataset)
        ref = refs[dataset]
        if ref.reference is None:
            traj.para(ref.turn_note)
        panels, clouds = _system_panels(group, systems, ref, notes)
        if not panels:
            continue
        path = traj_figure_path(fig_dir, name)
        plots.legs_top_down(ref.reference, ref.kind, ref.gps_xyz, panels, f"{name} ({ref.turn_note})", path)
        figures.append(path)
        traj.figure(path, f"{name}: outbound and return legs per system against {ref.kind} and GPS", out_dir)
        path = fig_dir / f"study_points_{slug(name)}.png"
        plots.clouds_top_down(ref.reference, clouds, name, path)
        figures.append(path)
        cloud.figure(path, f"{name}: map points per system, top-down, aligned", out_dir)
    return traj, cloud


def appearance_section(
    study: StudyConfig, out_dir: Path, fig_dir: Path, figures: list[Path], notes: list[str], used: list[str],
) -> Section:
    sec = Section("Study: appearance statistics across datasets (Fig. 3 and 4)")
    if not study.appearance_datasets:
        sec.para("No dataset listed in study.appearance_datasets.")
        return sec
    settings = AppearanceSettings()  # the paper's conventions: skip 30 frames, 10 fps
    dirs: list[Path] = []
    for dataset in study.appearance_datasets:
        if names_a_path(dataset) and not Path(dataset).expanduser().exists():
            notes.append(f"appearance: {dataset_name(dataset)} skipped: {dataset} is not there")
            sec.para(notes[-1])
            continue
        try:
            seq = open_sequence(dataset)
            cached_statistics(seq, settings)
        except HarnessError as exc:
            notes.append(f"appearance: {dataset_name(dataset)} skipped: {exc.message}")
            sec.para(notes[-1])
            continue
        dirs.append(cache_dir(seq, settings))
        used.append(dataset_name(dataset))
    if not dirs:
        sec.para("No appearance table could be computed.")
        return sec
    compared = compare_datasets(dirs, fig_dir / "appearance")
    sec.para("harness appearance compare over the datasets above (paper conventions: skip the first 30 frames, "
          "10 fps); medians, quartiles and KS / Wasserstein distances in "
          f"{compared.markdown.relative_to(out_dir).as_posix()}.")
    for path in compared.figures:
        figures.append(path)
        sec.figure(path, f"{path.stem.replace('_', ' ')}: {', '.join(compared.datasets)}", out_dir)
    return sec


def build_study(experiment: Experiment, runs: list[SweepRun], out_dir: Path, fig_dir: Path,
                sessions: Sequence[SweepSession] = ()) -> StudyResult:
    """Compute the study and its report sections (``experiment.study`` must be set); figures under ``fig_dir``,
    numbers in ``out_dir/study.json``, the sections alone in ``out_dir/findings.md``; ``sessions`` are the sweep's
    (its wall time)."""
    study = experiment.study or StudyConfig()
    result = StudyResult()
    refs = references(runs, result.notes)
    result.findings = findings(runs, refs, study)
    result.verdicts = study_verdicts(runs, study.compare, study.metrics, alpha=experiment.alpha, holm=study.holm,
                                     n_boot=experiment.bootstrap, seed=experiment.seed,
                                     margins=study.margins)  # fmt: skip
    result.drift = drift_rows(runs, refs)
    traj, cloud = geometry_sections(runs, experiment.systems, refs, out_dir, fig_dir, result.figures, result.notes)
    result.legs = legs = measure_legs(finished_runs(runs), study)
    result.notes += legs.notes
    result.sections = [
        claims_section(study),
        findings_section(result.findings, study),
        verdict_section(result.verdicts, study.compare, experiment.alpha, study.holm, study.margins),
        traj,
        leg_section(legs, study, list(result.figures), out_dir, fig_dir, result.figures),
        cloud,
        drift_section(legs.drifts, out_dir, fig_dir, result.figures),
        appearance_section(study, out_dir, fig_dir, result.figures, result.notes, result.appearance_datasets),
    ]
    map_notes: list[str] = []
    result.map_searches = map_searches(study, fig_dir, result.figures, map_notes)
    result.notes += map_notes
    result.sections.append(failure_map_section(result.map_searches, study.failure_maps, map_notes, out_dir))
    from harness.experiments.study.paper_findings import paper_findings

    result.paper = paper_findings(experiment, runs, refs, out_dir, fig_dir)
    result.sections += result.paper.sections
    result.figures += result.paper.figures
    result.notes += result.paper.notes
    done = finished_runs(runs)
    curves, spreads = scene_curves(done), scene_spreads(done)
    result.sections += [curves_section(curves, out_dir, fig_dir, result.figures),
                        spread_section(spreads, out_dir, fig_dir, result.figures)]
    cost, repeats = study_cost(done, sessions), repeatability(done)
    result.sections.append(cost_section(cost, repeats, {r.plan.dataset: dataset_name(r.plan.dataset) for r in done}))
    (out_dir / FINDINGS_FILE).write_text(markdown_page(f"The study: {experiment.name}", [
        f"The study section of the report of `{experiment.name}` ({len(done)} finished runs); numbers in study.json, "
        "tests in verdicts.csv, one row per run in runs.csv."], result.sections), encoding="utf-8")
    result.json_path = out_dir / "study.json"
    result.json_path.write_text(json.dumps(json_safe({
        "claims": [asdict(c) for c in claim_rows(study)],
        "findings": [asdict(f) for f in result.findings],
        "verdicts": [v.to_dict() for v in result.verdicts],
        "scale_drift": [asdict(d) for d in result.drift],
        "scale_drift_by_reference": [asdict(d) for d in legs.drifts],
        "return_leg": [asdict(e) for e in legs.ratios],
        "return_leg_summary": [asdict(s) for s in legs.summaries],
        "appearance_datasets": result.appearance_datasets,
        "failure_maps": [m.to_dict() for m in result.map_searches],
        "paper_findings": result.paper.rows,
        "scene_curves": [asdict(c) for c in curves],
        "spread_within_scene": [asdict(x) for x in spreads],
        "cost": asdict(cost),
        "repeats": [asdict(r) for r in repeats],
        "notes": result.notes,
        "figures": [p.relative_to(out_dir).as_posix() for p in result.figures],
    }), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return result
