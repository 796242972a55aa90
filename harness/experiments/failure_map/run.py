"""``harness failure-map``: tracked fraction over the synthetic forest's lighting-change and wind controls.

For every grid point (``lighting`` x ``wind`` of :class:`harness.synth.presets.SynthParams`, the rest from a
preset) the sequence is generated once into ``data_root()/failure_map/<preset>_lighting<L>_wind<W>_<digest>``
(digest: the full generator parameters and the generator version, so other frames, sizes or a new generator get
their own directory and their own run keys), its appearance statistics are computed once (the per-frame
convention the runs join into frames.csv: every frame, no skip; harness.appearance's cache), and every system
runs on it ``repeats`` times through :func:`harness.experiments.sweep.run.run_sweep` with the output directory as the
sweep directory: resumable (finished keys are skipped), on a local process pool or a Dask cluster, every run a row
of ``OUT/runs.sqlite``. With ``compare`` (one system parameter, two values) every run is made at both values and
each system at each grid point gets Fisher's exact test on its ok counts and the exact Mann-Whitney test on its
tracked fractions, Holm-adjusted over every test of the map (``holm``, on by default: a search over many cells
finds small p by chance); the grid points where B beats A significantly on both are listed, and the strongest
is written to ``found_preset.yaml`` (the preset's lighting and wind there), or the report says that none was found.
Then the grid is summarised (``failure_map.json``), the per-frame loss model is fitted per arm (``loss_model.json``,
:mod:`harness.experiments.failure_map.loss_model`) and the figures and documents are written
(:mod:`harness.experiments.failure_map.plots`, :mod:`harness.experiments.failure_map.document`).
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import ExperimentError, HarnessError
from harness.experiments.document import json_safe
from harness.experiments.failure_map import document as failure_report
from harness.experiments.failure_map import loss_model as lm
from harness.experiments.failure_map import plots as failure_plots
from harness.experiments.failure_map.grid import SEQUENCE_STATS as SEQUENCE_STATS  # re-exported: part of the API
from harness.experiments.failure_map.grid import (
    Arm,
    Cell,
    CellComparison,
    FailureMapConfig,
    GridPoint,
    RunSummary,
    SequenceSummary,
    usable,
)
from harness.experiments.failure_map.grid import parse_config as parse_config  # re-exported: part of the API
from harness.experiments.sweep.run import SweepResult, run_sweep
from harness.progress import ProgressFn
from harness.stats.arms import adjust_verdicts, feature_verdict

log = logging.getLogger(__name__)

EXPERIMENT_NAME = "failure_map"
GRID_DIR = "failure_map"  # under the data root, and the maps' default home under the runs root
JSON_FILE = "failure_map.json"
LOSS_MODEL_FILE = "loss_model.json"
FOUND_PRESET_FILE = "found_preset.yaml"


@dataclass
class FailureMapResult:
    out_dir: Path
    sweep: SweepResult
    sequences: list[SequenceSummary]
    runs: list[RunSummary]
    cells: list[Cell]
    loss_models: dict[str, dict[str, Any]]
    comparisons: list[CellComparison]
    found_preset: Path | None  # where B beats A most clearly, when some grid point shows it
    json_path: Path
    loss_model_path: Path
    html: Path
    markdown: Path
    figures: list[Path] = field(default_factory=list)


@dataclass(frozen=True)
class FoundPreset:
    """The preset a failure map saved where B beats A most clearly (``found_preset.yaml``)."""

    name: str
    lighting: float
    wind: float
    system: str  # the system that showed it there
    path: Path


@dataclass
class FailureMapSummary:
    """What a finished failure map says about its compared parameter, read back from ``failure_map.json``."""

    out_dir: Path
    config: FailureMapConfig
    comparisons: list[CellComparison]
    found: FoundPreset | None  # what found_preset.yaml says, when the map saved one
    n_planned: int
    n_finished: int
    compare_figure: Path | None  # figures/heatmap_compare.png, when drawn


def default_out_dir(name: str) -> Path:
    """Where a failure map called ``name`` is kept unless told otherwise: ``$HARNESS_RUNS/failure_map/<name>``."""
    from harness.settings import runs_root

    return runs_root() / GRID_DIR / name


# -- grid ----------------------------------------------------------------------------------------------------


def grid_points(config: FailureMapConfig, root: Path | None = None) -> list[GridPoint]:
    """Every (lighting, wind) of the config, lighting outermost, with its generator parameters and directory."""
    from harness.settings import data_root
    from harness.synth.generate import GENERATOR_VERSION
    from harness.synth.presets import make_params

    base = Path(root) if root is not None else data_root() / GRID_DIR
    camera = {"width": config.size[0], "height": config.size[1]} if config.size else None
    points = []
    for lighting in config.lighting:
        for wind in config.wind:
            params = make_params(config.preset, lighting=lighting, wind=wind, frames=config.frames, fps=config.fps,
                                 seed=config.seed, camera=camera)  # fmt: skip
            blob = json.dumps({"params": params.model_dump(mode="json"), "generator": GENERATOR_VERSION},
                              sort_keys=True)  # fmt: skip
            digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
            name = f"{config.preset}_lighting{lighting:g}_wind{wind:g}_{digest}"
            points.append(GridPoint(lighting, wind, params, base / name))
    return points


def prepare_sequences(
    points: list[GridPoint], progress: ProgressFn | None = None, workers: int | None = None
) -> list[SequenceSummary]:
    """Generate every sequence not yet in place (harness.synth's cached, atomic generation) and compute its
    appearance statistics once (harness.appearance's cache, the settings the runs join: every frame, no skip)."""
    from harness.appearance import AppearanceSettings, cached_statistics
    from harness.appearance.table import summarise
    from harness.catalog.named import open_sequence
    from harness.synth.embedded import ensure_generated

    settings = AppearanceSettings(fps=None, skip=0)
    out = []
    for point in points:
        ensure_generated(point.params, point.path, progress=progress, workers=workers)
        seq = open_sequence(str(point.path))
        table = cached_statistics(seq, settings, progress=progress)
        out.append(SequenceSummary(point.name, point.lighting, point.wind, str(point.path), len(seq),
                                   summarise(table)))  # fmt: skip
    return out


def choose_backend(config: FailureMapConfig) -> str:
    """The backend of every run: the config's, or for ``auto`` local when every system runs locally here, else
    docker. ExperimentError naming the system when a system cannot run on it."""
    from harness.run.systems import get_runner

    runners = {name: get_runner(name) for name in config.systems}
    backend = config.backend
    if backend == "auto":
        backend = "local" if all(r.unavailable_reason("local") is None for r in runners.values()) else "docker"
    for name, runner in runners.items():
        reason = runner.unavailable_reason(backend)
        if reason:
            raise ExperimentError(f"{name} cannot run on the {backend} backend: {reason}", field="systems",
                                  hint="choose another --backend or leave the system out")
    return backend


def _warm_inputs(config: FailureMapConfig, progress: ProgressFn | None) -> None:
    """Resolve once, here, the declared inputs of every system (building a default on first use), before
    parallel runs would each wait for it."""
    from harness.run.systems import get_runner

    for system in config.systems:
        runner = get_runner(system)
        if runner.declaration.inputs:
            fields = runner.Params.model_fields
            runner.resolved_inputs(runner.parse_params({k: v for k, v in config.params.items() if k in fields}),
                                   progress=progress)  # fmt: skip


def experiment_for(config: FailureMapConfig, points: list[GridPoint], backend: str) -> Any:
    """The sweep experiment of the map: every system on every grid sequence (at both compared values), ``repeats``
    times."""
    from harness.experiments.config import parse_experiment

    grid = {"grid": dict(config.compare)} if config.compare else {}
    return parse_experiment(
        {
            **grid,
            "name": EXPERIMENT_NAME,
            "description": f"failure map: {', '.join(config.systems)} on preset {config.preset} over lighting "
                           f"{config.lighting} x wind {config.wind}",
            "systems": list(config.systems),
            "datasets": [str(p.path) for p in points],
            "params": dict(config.params),
            "repeats": config.repeats,
            "timeout_s": config.timeout_s,
            "memory_limit_mb": config.memory_limit_mb,
            "backend": backend,
            "appearance": True,
            "lost_below": config.lost_below,
        },
        source="failure-map",
    )


def run_failure_map(
    config: FailureMapConfig,
    out_dir: str | Path,
    *,
    workers: int = 1,
    scheduler: Any | None = None,
    progress: ProgressFn | None = None,
    data_root: Path | None = None,
    gen_workers: int | None = None,
) -> FailureMapResult:
    """Generate the grid, run every system x sequence x repeat not yet in ``out_dir`` (the sweep directory), and
    write ``failure_map.json``, ``loss_model.json``, ``failure_map.html``/``.md`` and ``figures/*.png`` there.

    ``workers``/``scheduler`` are those of :func:`run_sweep`; ``progress`` receives the events of generation,
    appearance statistics and the systems' default inputs, then the sweep's; ``data_root`` overrides where the
    sequences are kept (default ``harness.settings.data_root()/failure_map``)."""
    out = Path(out_dir).resolve()
    backend = choose_backend(config)
    points = grid_points(config, data_root)
    sequences = prepare_sequences(points, progress, gen_workers)
    _warm_inputs(config, progress)
    experiment = experiment_for(config, points, backend)
    sweep = run_sweep(experiment, out, workers=workers, scheduler=scheduler, progress=progress)
    return write_failure_map(config, out, points, sequences, sweep)


def write_failure_map(
    config: FailureMapConfig, out: Path, points: list[GridPoint], sequences: list[SequenceSummary],
    sweep: SweepResult,
) -> FailureMapResult:
    """Read the sweep back, summarise the grid, fit the loss models and write every output file."""
    import matplotlib

    matplotlib.use("Agg")
    from harness.experiments.sweep.sweepdir import atomic_write_text

    runs = collect_runs(config, out, points)
    cells = grid_cells(config, points, runs)
    comparisons = compare_cells(config, points, runs)
    models = fit_loss_models(config, runs, points)
    found = write_found_preset(config, points, comparisons, out / FOUND_PRESET_FILE)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures = failure_plots.draw_all(config, sequences, runs, cells, comparisons, models, fig_dir)
    data = {
        "config": config.model_dump(mode="json"),
        "sweep_dir": str(out),
        "sequences": [asdict(s) for s in sequences],
        "cells": [asdict(c) for c in cells],
        "comparisons": [c.to_dict() for c in comparisons],
        "found_preset": str(found) if found else None,
        "runs": [asdict(r) for r in runs],
        "sweep": {"planned": sweep.planned, "skipped": sweep.skipped, "executed": sweep.executed,
                  "counts": sweep.counts, "errors": [list(e) for e in sweep.errors]},
    }
    json_path, model_path = out / JSON_FILE, out / LOSS_MODEL_FILE
    atomic_write_text(json_path, json.dumps(json_safe(data), indent=1) + "\n")
    atomic_write_text(model_path, json.dumps(json_safe(models), indent=1) + "\n")
    md, html = failure_report.write_documents(out, config, sequences, cells, runs, comparisons, found, models,
                                              figures)  # fmt: skip
    return FailureMapResult(out, sweep, sequences, runs, cells, models, comparisons, found, json_path, model_path,
                            html, md, figures)  # fmt: skip


# -- results -------------------------------------------------------------------------------------------------


def collect_runs(config: FailureMapConfig, sweep_dir: Path, points: list[GridPoint]) -> list[RunSummary]:
    """Every planned run of the sweep directory on one of ``points`` and one of the config's arms, with its record
    when finished."""
    from harness.experiments.sweep.sweepdir import load_sweep_runs

    by_name = {p.name: p for p in points}
    param = config.compare_param
    labels = {arm.label for arm in config.arms()}
    out = []
    for run in load_sweep_runs(sweep_dir):
        point = by_name.get(Path(run.plan.dataset).name)
        arm = Arm(run.plan.system) if param is None else Arm(run.plan.system, param, run.plan.params.get(param))
        if point is None or arm.label not in labels:
            continue
        rec = run.record
        status = None if rec is None else str(getattr(rec.status, "value", rec.status))
        tracked = None if rec is None else rec.metrics.get("tracked_fraction")
        out.append(RunSummary(
            system=run.plan.system, arm=arm.label, lighting=point.lighting, wind=point.wind, sequence=point.name,
            repeat=run.plan.repeat, key=run.plan.key, status=status,
            tracked_fraction=float(tracked) if tracked is not None else None,
            run_dir=str(rec.run_dir) if rec is not None else None,
        ))
    return out


def grid_cells(config: FailureMapConfig, points: list[GridPoint], runs: list[RunSummary]) -> list[Cell]:
    """One cell per arm and grid point: median [q1, q3] of the usable runs' tracked fractions."""
    cells = []
    for arm in config.arms():
        for point in points:
            mine = [r for r in runs if r.arm == arm.label and r.sequence == point.name]
            statuses: dict[str, int] = {}
            for r in mine:
                if r.status is not None:
                    statuses[r.status] = statuses.get(r.status, 0) + 1
            tracked = [r.tracked_fraction for r in mine if usable(r) and r.tracked_fraction is not None]
            q1: float | None = None
            med: float | None = None
            q3: float | None = None
            if tracked:
                q1, med, q3 = (float(v) for v in np.percentile(tracked, [25, 50, 75]))
            cells.append(Cell(arm.system, arm.label, point.lighting, point.wind, point.name, len(mine),
                              sum(r.status is not None for r in mine), statuses, tracked, med, q1, q3))  # fmt: skip
    return cells


def compare_cells(config: FailureMapConfig, points: list[GridPoint], runs: list[RunSummary]) -> list[CellComparison]:
    """Per system and grid point, arm B (the second compared value) against arm A over the usable runs; empty
    when the map compares nothing."""
    param = config.compare_param
    if param is None:
        return []
    value_a, value_b = config.compare_values
    verdicts, where = [], []
    for system in config.systems:
        label_a, label_b = Arm(system, param, value_a).label, Arm(system, param, value_b).label
        for point in points:
            here = [r for r in runs if r.sequence == point.name and usable(r)]
            ra, rb = [r for r in here if r.arm == label_a], [r for r in here if r.arm == label_b]
            tracked = ([r.tracked_fraction for r in ra if r.tracked_fraction is not None],
                       [r.tracked_fraction for r in rb if r.tracked_fraction is not None])  # fmt: skip
            verdicts.append(feature_verdict(
                sum(r.status == "ok" for r in ra), len(ra), sum(r.status == "ok" for r in rb), len(rb),
                {"tracked_fraction": tracked}, alpha=config.alpha, holm=config.holm, system=system,
                dataset=point.name, param=param, value_a=value_a, value_b=value_b,
            ))  # fmt: skip
            where.append(point)
    out = []
    for v, point in zip(adjust_verdicts(verdicts, alpha=config.alpha, holm=config.holm), where):
        p_ok, p_tracked = (v.fisher_p_holm, v.mannwhitney_p_holm) if config.holm else (v.fisher_p, v.mannwhitney_p)
        holds = (p_ok < config.alpha and p_tracked < config.alpha and v.ok_b > v.ok_a
                 and v.median_tracked_b > v.median_tracked_a)  # fmt: skip
        out.append(CellComparison(point.lighting, point.wind, point.name, v, bool(holds)))
    return out


def write_found_preset(
    config: FailureMapConfig, points: list[GridPoint], comparisons: list[CellComparison], path: Path
) -> Path | None:
    """Where B beats A most clearly (smallest larger-of-the-two p, then the largest gain in ok runs): the preset
    with that lighting and wind, and the evidence, as YAML at ``path``; None (and ``path`` removed) when no grid
    point shows it."""
    import yaml

    from harness.experiments.sweep.sweepdir import atomic_write_text

    held = [c for c in comparisons if c.holds]
    if not held:
        path.unlink(missing_ok=True)
        return None
    best = min(held, key=lambda c: (max(c.verdict.fisher_p_holm, c.verdict.mannwhitney_p_holm),
                                    -(c.verdict.ok_b - c.verdict.ok_a)))  # fmt: skip
    point = next(p for p in points if p.name == best.sequence)
    v = best.verdict
    doc = {
        "name": f"{config.preset}_{v.param}_split",
        "base_preset": config.preset,
        "lighting": best.lighting,
        "wind": best.wind,
        "found_by": {
            "system": v.system, "param": v.param, "a": v.value_a, "b": v.value_b, "ok_a": f"{v.ok_a}/{v.n_a}",
            "ok_b": f"{v.ok_b}/{v.n_b}", "fisher_p": v.fisher_p, "mannwhitney_p": v.mannwhitney_p,
            "fisher_p_holm": v.fisher_p_holm, "mannwhitney_p_holm": v.mannwhitney_p_holm, "holm": config.holm,
            "median_tracked_a": v.median_tracked_a, "median_tracked_b": v.median_tracked_b, "alpha": config.alpha,
        },
        "generator_params": point.params.model_dump(mode="json"),
    }  # fmt: skip
    atomic_write_text(path, yaml.safe_dump(json_safe(doc), sort_keys=False))
    return path


def read_failure_map(out_dir: str | Path) -> FailureMapSummary:
    """Read the ``failure_map.json`` that :func:`write_failure_map` left in ``out_dir``; ExperimentError naming the
    file when it is missing or is not one."""
    from harness.stats.arms import FeatureVerdict

    path = Path(out_dir) / JSON_FILE
    if not path.is_file():
        raise ExperimentError("no failure map here", file=path,
                              hint="run `harness failure-map ... --out DIR` to make it")  # fmt: skip
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        config = parse_config(data["config"], source=path)
        comparisons = [
            CellComparison(float(c["lighting"]), float(c["wind"]), str(c["sequence"]),
                           FeatureVerdict.from_dict(c["verdict"], alpha=config.alpha), bool(c["holds"]))
            for c in data["comparisons"]
        ]  # fmt: skip
        runs = data["runs"]
        found_path = Path(data["found_preset"]) if data["found_preset"] else None
        found = read_found_preset(found_path) if found_path is not None and found_path.is_file() else None
    except (ValueError, KeyError, TypeError) as exc:
        raise ExperimentError(f"not a failure map's summary: {exc}", file=path,
                              expected="the failure_map.json written by harness failure-map") from exc  # fmt: skip
    figure = Path(out_dir) / "figures" / failure_plots.COMPARE_FIGURE
    return FailureMapSummary(
        out_dir=Path(out_dir), config=config, comparisons=comparisons,
        found=found, n_planned=len(runs),
        n_finished=sum(r.get("status") is not None for r in runs), compare_figure=figure if figure.is_file() else None,
    )  # fmt: skip


def read_found_preset(path: Path) -> FoundPreset:
    """Read a ``found_preset.yaml`` written by :func:`write_found_preset`."""
    import yaml

    try:
        from harness.formats.yamlio import load_yaml

        doc = load_yaml(path.read_text(encoding="utf-8"))
        return FoundPreset(str(doc["name"]), float(doc["lighting"]), float(doc["wind"]),
                           str(doc["found_by"]["system"]), path)  # fmt: skip
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise ExperimentError(f"not a found preset: {exc}", file=path,
                              expected="name, lighting, wind and found_by.system, as harness failure-map writes them"
                              ) from exc  # fmt: skip


def ground_truths(points: list[GridPoint]) -> dict[str, Any]:
    """Sequence name -> its ground-truth trajectory (world-from-camera), None where it has none."""
    from harness.catalog.named import open_sequence

    out: dict[str, Any] = {}
    for point in points:
        try:
            out[point.name] = open_sequence(str(point.path)).ground_truth
        except HarnessError as exc:
            log.warning("no ground truth for %s: %s", point.path, exc)
            out[point.name] = None
    return out


def fit_loss_models(
    config: FailureMapConfig, runs: list[RunSummary], points: list[GridPoint] | None = None
) -> dict[str, dict[str, Any]]:
    """Per arm, the loss model over its usable runs (``{"error": ...}`` when it cannot be fitted), with the camera's
    rotation rate and speed from each sequence's ground truth as covariates when every run of the arm has them."""
    truths = ground_truths(points or [])
    out: dict[str, dict[str, Any]] = {}
    for arm in config.arms():
        tables, motion_missing = [], []
        for r in runs:
            if r.arm != arm.label or not usable(r) or r.run_dir is None:
                continue
            try:
                table = lm.read_run_table(Path(r.run_dir), run_id=Path(r.run_dir).name)
            except ExperimentError as exc:
                log.warning("run %s left out of the loss model: %s", r.run_dir, exc)
                continue
            truth = truths.get(r.sequence)
            try:
                table = lm.with_motion(table, truth) if truth is not None else table
            except ExperimentError as exc:
                log.warning("run %s: no camera motion: %s", r.run_dir, exc)
            if truth is None or lm.MOTION_FEATURES[0] not in table.stats:
                motion_missing.append(table.run_id)
            tables.append(table)
        features = lm.FEATURES + (lm.MOTION_FEATURES if tables and not motion_missing else ())
        try:
            model = lm.loss_model_from_runs(tables, features=features, horizon=config.horizon, window=config.window,
                                            ridge=config.ridge, n_bootstrap=config.bootstrap)  # fmt: skip
            if motion_missing:
                model.note = (f"no camera-motion covariates: {len(motion_missing)} run(s) without ground truth at "
                              f"their frame times (e.g. {motion_missing[0]})")  # fmt: skip
            out[arm.label] = model.to_dict()
        except ExperimentError as exc:
            out[arm.label] = {"error": exc.message, "n_runs": len(tables)}
    return out
