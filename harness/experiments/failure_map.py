"""``harness failure-map``: tracked fraction over the synthetic forest's lighting-change and wind controls.

For every grid point (``lighting`` x ``wind`` of :class:`harness.synth.presets.SynthParams`, the rest from a
preset) the sequence is generated once into ``data_root()/failure_map/<preset>_lighting<L>_wind<W>_<digest>``
(digest: the full generator parameters and the generator version, so other frames, sizes or a new generator get
their own directory and their own run keys), its appearance statistics are computed once (the per-frame
convention the runs join into frames.csv: every frame, no skip; harness.appearance's cache), and every system
runs on it ``repeats`` times through :func:`harness.experiments.sweep.run_sweep` with the output directory as the
sweep directory: resumable (finished keys are skipped), on a local process pool or a Dask cluster, every run a row
of ``OUT/runs.sqlite``. Then the grid is summarised (``failure_map.json``), the per-frame loss model is fitted per
system (``loss_model.json``, :mod:`harness.experiments.loss_model`) and the figures and documents are written
(:mod:`harness.experiments.failure_plots`, :mod:`harness.experiments.failure_report`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import ExperimentError
from harness.experiments import failure_plots, failure_report
from harness.experiments import loss_model as lm
from harness.experiments.failure_grid import SEQUENCE_STATS as SEQUENCE_STATS  # re-exported: part of the API
from harness.experiments.failure_grid import (
    Cell,
    FailureMapConfig,
    GridPoint,
    RunSummary,
    SequenceSummary,
    usable,
)
from harness.experiments.failure_grid import parse_config as parse_config  # re-exported: part of the API
from harness.experiments.sweep import SweepResult, run_sweep
from harness.progress import ProgressFn

log = logging.getLogger(__name__)

EXPERIMENT_NAME = "failure_map"
GRID_DIR = "failure_map"  # under the data root
JSON_FILE = "failure_map.json"
LOSS_MODEL_FILE = "loss_model.json"


@dataclass
class FailureMapResult:
    out_dir: Path
    sweep: SweepResult
    sequences: list[SequenceSummary]
    runs: list[RunSummary]
    cells: list[Cell]
    loss_models: dict[str, dict[str, Any]]
    json_path: Path
    loss_model_path: Path
    html: Path
    markdown: Path
    figures: list[Path] = field(default_factory=list)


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
    from harness.datasets import open_sequence
    from harness.synth.catalog import ensure_generated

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


def _warm_vocabulary(config: FailureMapConfig, progress: ProgressFn | None) -> None:
    """Build the default ORB vocabulary once, here, before parallel runs would each wait for it."""
    from harness.run.systems import get_runner

    needs = [s for s in config.systems if "vocab" in get_runner(s).Params.model_fields]
    if needs and config.params.get("vocab") is None:
        from harness.vocab import default_vocabulary

        default_vocabulary(progress=progress)


def experiment_for(config: FailureMapConfig, points: list[GridPoint], backend: str) -> Any:
    """The sweep experiment of the map: every system on every grid sequence, ``repeats`` times."""
    from harness.experiments.config import parse_experiment

    return parse_experiment(
        {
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
    appearance statistics and the vocabulary, then the sweep's; ``data_root`` overrides where the sequences are kept
    (default ``harness.settings.data_root()/failure_map``)."""
    out = Path(out_dir).resolve()
    backend = choose_backend(config)
    points = grid_points(config, data_root)
    sequences = prepare_sequences(points, progress, gen_workers)
    _warm_vocabulary(config, progress)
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
    from harness.experiments.sweepdir import atomic_write_text

    runs = collect_runs(out, points)
    cells = grid_cells(config, points, runs)
    models = fit_loss_models(config, runs)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures = failure_plots.draw_all(config, sequences, runs, cells, models, fig_dir)
    data = {
        "config": config.model_dump(mode="json"),
        "sweep_dir": str(out),
        "sequences": [asdict(s) for s in sequences],
        "cells": [asdict(c) for c in cells],
        "runs": [asdict(r) for r in runs],
        "sweep": {"planned": sweep.planned, "skipped": sweep.skipped, "executed": sweep.executed,
                  "counts": sweep.counts, "errors": [list(e) for e in sweep.errors]},
    }
    json_path, model_path = out / JSON_FILE, out / LOSS_MODEL_FILE
    atomic_write_text(json_path, json.dumps(json_safe(data), indent=1) + "\n")
    atomic_write_text(model_path, json.dumps(json_safe(models), indent=1) + "\n")
    md, html = failure_report.write_documents(out, config, sequences, cells, runs, models, figures)
    return FailureMapResult(out, sweep, sequences, runs, cells, models, json_path, model_path, html, md, figures)


# -- results -------------------------------------------------------------------------------------------------


def collect_runs(sweep_dir: Path, points: list[GridPoint]) -> list[RunSummary]:
    """Every planned run of the sweep directory on one of ``points``, with its record when finished."""
    from harness.experiments.sweepdir import load_sweep_runs

    by_name = {p.name: p for p in points}
    out = []
    for run in load_sweep_runs(sweep_dir):
        point = by_name.get(Path(run.plan.dataset).name)
        if point is None:
            continue
        rec = run.record
        status = None if rec is None else str(getattr(rec.status, "value", rec.status))
        tracked = None if rec is None else rec.metrics.get("tracked_fraction")
        out.append(RunSummary(
            system=run.plan.system, lighting=point.lighting, wind=point.wind, sequence=point.name,
            repeat=run.plan.repeat, key=run.plan.key, status=status,
            tracked_fraction=float(tracked) if tracked is not None else None,
            run_dir=str(rec.run_dir) if rec is not None else None,
        ))
    return out


def grid_cells(config: FailureMapConfig, points: list[GridPoint], runs: list[RunSummary]) -> list[Cell]:
    """One cell per system and grid point: median [q1, q3] of the usable runs' tracked fractions."""
    cells = []
    for system in config.systems:
        for point in points:
            mine = [r for r in runs if r.system == system and r.sequence == point.name]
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
            cells.append(Cell(system, point.lighting, point.wind, point.name, len(mine),
                              sum(r.status is not None for r in mine), statuses, tracked, med, q1, q3))  # fmt: skip
    return cells


def fit_loss_models(config: FailureMapConfig, runs: list[RunSummary]) -> dict[str, dict[str, Any]]:
    """Per system, the loss model over its usable runs (``{"error": ...}`` when it cannot be fitted)."""
    out: dict[str, dict[str, Any]] = {}
    for system in config.systems:
        tables = []
        for r in runs:
            if r.system != system or not usable(r) or r.run_dir is None:
                continue
            try:
                tables.append(lm.read_run_table(Path(r.run_dir), run_id=Path(r.run_dir).name))
            except ExperimentError as exc:
                log.warning("run %s left out of the loss model: %s", r.run_dir, exc)
        try:
            model = lm.loss_model_from_runs(tables, horizon=config.horizon, window=config.window,
                                            ridge=config.ridge, n_bootstrap=config.bootstrap)  # fmt: skip
            out[system] = model.to_dict()
        except ExperimentError as exc:
            out[system] = {"error": exc.message, "n_runs": len(tables)}
    return out


def json_safe(o: Any) -> Any:
    """``o`` with paths as strings, numpy scalars as Python numbers and NaN/inf as None (strict JSON)."""
    if isinstance(o, dict):
        return {str(k): json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, Path):
        return str(o)
    return o
