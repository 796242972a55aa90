"""Nightly regression: run a suite, compare every scene of every arm with the same scene's stored baseline using
bands from its spread, and judge each arm over its scenes (:mod:`.scenes`: a strict majority of the scenes out of
band on the bad side is a regression; one scene alone is not, when the arm has several).

Band of one arm, scene and metric (documented in docs/experiments.md, "Regression bands"):

    sigma  = max(IQR_baseline / c(n), floor),  floor = max(abs_floor[metric], rel_floor[metric] * |median_baseline|)
    band   = median_baseline +- k * sigma

IQR / c(n) is the robust standard deviation of the baseline's n repeats of that scene, unbiased for normal samples
of that size (:func:`harness.stats.arms.iqr_consistency`); the floor stops the band from collapsing when the
few repeats happen to agree. The suite's new median outside the band on the bad side
(by the metric's direction) is a regression, on the good side an improvement. The success rate (status ok) is
banded binomially: ``p_baseline +- max(k * sqrt(p (1 - p) / n_baseline), 1 / n_baseline)``.

Layout under the nightly root (default ``$HARNESS_RUNS/nightly/<experiment>``):
``runs.sqlite`` (every nightly run plus the baselines tables) and one sweep directory per night
``<UTC time>/`` (experiment.yaml, plan.json, its own runs.sqlite, runs/, and the night's report in report/);
``history/`` the history page of every night (:mod:`.page`), rewritten after each night.
"""

from __future__ import annotations

import logging
import math
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from harness.errors import ExperimentError, HarnessError
from harness.experiments.config import Direction, Experiment, RegressionConfig, load_experiment
from harness.experiments.nightly.baselines import BandCheck, NightlyRun, legacy_scene, load_baseline, save_baseline
from harness.experiments.nightly.history import record_night
from harness.experiments.nightly.page import write_history
from harness.experiments.nightly.scenes import (
    FAILING,
    IMPROVED,
    MISSING,
    NEW,
    PASS,
    REGRESSED,
    ArmVerdict,
    arm_verdicts,
)
from harness.experiments.sweep.executors import RunFn
from harness.experiments.sweep.run import run_sweep
from harness.experiments.sweep.sweepdir import (
    SweepRun,
    finished_runs,
    load_sweep_runs,
    open_store,
    run_status,
)
from harness.progress import ProgressFn
from harness.stats.arms import summarise_metric

log = logging.getLogger(__name__)

#: Metrics compared by default (the run store's metrics that describe tracking and accuracy, not speed).
DEFAULT_METRICS: tuple[str, ...] = (
    "tracked_fraction",
    "correct_fraction",
    "longest_tracked_fraction",
    "n_losses",
    "init_frame",
    "ate_sim3_rmse",
    "ate_coverage",
    "scale_drift_pct_per_100m",
)

#: Smallest sigma per metric when the file does not set one (units of the metric).
DEFAULT_ABS_FLOORS: dict[str, float] = {
    "tracked_fraction": 0.01,
    "correct_fraction": 0.01,
    "longest_tracked_fraction": 0.01,
    "ate_coverage": 0.01,
    "n_losses": 0.33,  # one more loss than the baseline median is a regression at k=3
    "init_frame": 1.0,
    "ate_sim3_rmse": 0.005,  # metres
    "scale_drift_pct_per_100m": 1.0,
    "success_rate": 0.0,
}

#: Relative floors that differ from ``rel_floor``: monocular ATE and scale drift vary by tens of percent run to run
#: (orbslam3 on one 70-frame clip here: ATE 0.08-0.26 m over repeats), more than 3 repeats reliably show.
DEFAULT_REL_FLOORS: dict[str, float] = {
    "ate_sim3_rmse": 0.25,
    "gps_ape_sim3_rmse": 0.25,
    "scale_drift_pct_per_100m": 0.25,
}

__all__ = ["IMPROVED", "MISSING", "NEW", "PASS", "REGRESSED", "check_arms", "judge", "metric_band", "run_nightly"]


@dataclass(frozen=True)
class Band:
    """Tolerance band of one metric: ``centre +- k * sigma``."""

    centre: float
    sigma: float
    k: float

    @property
    def low(self) -> float:
        return self.centre - self.k * self.sigma

    @property
    def high(self) -> float:
        return self.centre + self.k * self.sigma


@dataclass
class NightlyResult:
    experiment: str
    baseline: str
    sweep_dir: Path
    database: Path
    checks: list[BandCheck] = field(default_factory=list)  # one per (arm, scene, metric)
    verdicts: list[ArmVerdict] = field(default_factory=list)  # one per (arm, metric), over its scenes
    baseline_versions: dict[str, str] = field(default_factory=dict)
    current_versions: dict[str, str] = field(default_factory=dict)
    baseline_updated: bool = False
    compared: bool = True
    junit_path: Path | None = None
    errors: list[tuple[str, str]] = field(default_factory=list)
    report_path: Path | None = None  # this night's report (None when not asked for or no run finished)
    history_path: Path | None = None  # the history page of every night (None when not asked for)

    @property
    def regressed(self) -> bool:
        """Whether an arm regressed over its scenes (or a run raised); a single scene out of band is not enough
        when the arm has several."""
        return any(v.verdict in FAILING for v in self.verdicts) or bool(self.errors)

    def count(self, verdict: str) -> int:
        """The (arm, metric) verdicts over scenes equal to ``verdict``."""
        return sum(1 for v in self.verdicts if v.verdict == verdict)


# -- pure band math ------------------------------------------------------------------------------------------


def metric_band(values: list[float], metric: str, cfg: RegressionConfig) -> Band | None:
    """Band from the baseline repeats' finite values (None when there are none)."""
    summary = summarise_metric(values)
    if summary.n == 0:
        return None
    abs_floor = cfg.abs_floor.get(metric, DEFAULT_ABS_FLOORS.get(metric, 0.0))
    rel_floor = cfg.rel_floors.get(metric, DEFAULT_REL_FLOORS.get(metric, cfg.rel_floor))
    floor = max(abs_floor, rel_floor * abs(summary.median))
    sigma = max(summary.robust_sigma, floor)
    if sigma == 0.0:  # a metric that is exactly 0 in every repeat and has no floor: any change counts
        sigma = np.finfo(float).eps
    return Band(summary.median, sigma, cfg.k)


def success_band(successes: list[bool], k: float) -> Band:
    """Binomial band of the success rate: ``p +- k * max(sqrt(p (1 - p) / n), 1 / (k n))``."""
    n = len(successes)
    p = sum(successes) / n
    sigma = max(math.sqrt(p * (1 - p) / n), 1.0 / (k * n))
    return Band(p, sigma, k)


def judge(value: float, band: Band, direction: Direction) -> str:
    """pass inside the band; regressed/improved outside it on the bad/good side; missing when value is NaN."""
    if not math.isfinite(value):
        return MISSING
    if band.low - 1e-12 <= value <= band.high + 1e-12:
        return PASS
    above = value > band.high
    good = above if direction is Direction.higher else not above
    return IMPROVED if good else REGRESSED


class Replicate(Protocol):
    """A run as the band checks see it: a baseline's or tonight's (:class:`NightlyRun`; a
    :class:`harness.stats.arms.Sample` is one of a single scene)."""

    @property
    def arm_id(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def metrics(self) -> Mapping[str, Any]: ...


def _by_scene(runs: Sequence[Replicate]) -> dict[tuple[str, str], list[Replicate]]:
    out: dict[tuple[str, str], list[Replicate]] = {}
    for r in runs:
        out.setdefault((r.arm_id, legacy_scene(r.arm_id, getattr(r, "scene", ""))), []).append(r)
    return out


def check_arms(
    baseline: Sequence[Replicate], current: Sequence[Replicate], metrics: list[str], experiment: Experiment
) -> list[BandCheck]:
    """Every (arm, scene, metric) of the current suite against the same scene's baseline band; an arm absent from
    the baseline, or a scene absent from the arm's baseline, is 'new' (never a failure). A run without a scene
    (written before scenes) is on its arm's dataset (:func:`legacy_scene`)."""
    cfg = experiment.regression
    base_by = _by_scene(baseline)
    checks: list[BandCheck] = []
    for (arm_id, scene), cur in _by_scene(current).items():
        base = base_by.get((arm_id, scene))
        if not base:
            checks.append(BandCheck(arm_id, "*", "", 0, len(cur), math.nan, math.nan, math.nan, math.nan, NEW, scene))
            continue
        band = success_band([s.status == "ok" for s in base], cfg.k)
        rate = sum(s.status == "ok" for s in cur) / len(cur)
        checks.append(_row(arm_id, scene, "success_rate", Direction.higher, len(base), len(cur), band, rate))
        for metric in metrics:
            direction = experiment.direction(metric)
            values = _finite(s.metrics.get(metric) for s in base)
            mband = metric_band(values, metric, cfg)
            if mband is None or direction is None:
                continue  # not measured by the baseline: nothing to hold the suite to
            cur_values = _finite(s.metrics.get(metric) for s in cur)
            median = float(np.median(cur_values)) if cur_values else math.nan
            checks.append(_row(arm_id, scene, metric, direction, len(values), len(cur_values), mband, median))
    return checks


def _row(
    arm_id: str, scene: str, metric: str, direction: Direction, n_b: int, n_c: int, band: Band, value: float
) -> BandCheck:
    return BandCheck(
        arm_id, metric, direction.value, n_b, n_c, band.centre, value, band.low, band.high,
        judge(value, band, direction), scene,
    )


def _finite(values: Any) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out.append(float(v))
    return out


# -- the nightly run -----------------------------------------------------------------------------------------


def default_nightly_root(experiment: Experiment) -> Path:
    from harness.settings import runs_root

    return runs_root() / "nightly" / experiment.name


def _new_sweep_dir(root: Path) -> Path:
    """``root/<UTC time>`` (``_`` appended until no such directory exists)."""
    sweep_dir = root / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    while sweep_dir.exists():
        sweep_dir = sweep_dir.with_name(sweep_dir.name + "_")
    return sweep_dir


def _save_as_baseline(
    store: Any, baseline: str, experiment: str, runs: list[SweepRun], versions: dict[str, str], sweep_dir: Path
) -> int:
    """Save the finished runs of this night as baseline ``baseline``; returns its id."""
    return save_baseline(store, baseline, experiment, nightly_runs(runs), versions, str(sweep_dir))


def nightly_runs(runs: list[SweepRun]) -> list[NightlyRun]:
    """The finished runs of a night by arm, repeat and scene (the plan's scene label)."""
    return [
        NightlyRun(r.plan.arm_id, r.plan.repeat, r.record.run_id, run_status(r), dict(r.record.metrics),
                   legacy_scene(r.plan.arm_id, r.plan.scene))
        for r in finished_runs(runs)
    ]


def run_nightly(
    experiment_path: str | Path,
    baseline: str,
    *,
    root: str | Path | None = None,
    update_baseline: bool = False,
    workers: int = 1,
    scheduler: Any | None = None,
    junit_path: str | Path | None = None,
    progress: ProgressFn | None = None,
    run_fn: RunFn | None = None,
    report: bool = True,
    history: bool = True,
) -> NightlyResult:
    """Run the suite into a fresh sweep directory, compare with baseline ``baseline`` and (with
    ``update_baseline``) save this night's runs as the new baseline of that name. The night is recorded in the
    results database with its checks; with ``report`` its report is written to ``<sweep dir>/report/``, with
    ``history`` the history page of every night to ``ROOT/history/`` (:mod:`.page`).

    Without ``update_baseline`` a missing baseline is an ExperimentError raised before anything runs. The result's
    ``regressed`` says whether any arm regressed (the CLI maps it to exit code 1); nothing here exits.
    """
    path = Path(experiment_path)
    experiment = load_experiment(path)
    root = (Path(root) if root is not None else default_nightly_root(experiment)).resolve()
    database = root / "runs.sqlite"
    store = open_store(database)
    try:
        stored = load_baseline(store, baseline)
        if stored is None and not update_baseline:
            raise ExperimentError(
                f"no baseline named '{baseline}' in the results database",
                file=database,
                field="baseline",
                hint="create it with --update-baseline",
            )
        sweep_dir = _new_sweep_dir(root)
        sweep = run_sweep(
            experiment, sweep_dir, workers=workers, scheduler=scheduler, resume=False, progress=progress,
            run_fn=run_fn, base_dir=path.resolve().parent,
        )
        runs = load_sweep_runs(sweep_dir)
        for run in finished_runs(runs):  # every nightly run also lands in the long-lived database
            store.add(run.record)
        current = nightly_runs(runs)
        versions = _versions(runs)
        result = NightlyResult(
            experiment=experiment.name, baseline=baseline, sweep_dir=sweep_dir, database=database,
            current_versions=versions, errors=list(sweep.errors), compared=stored is not None,
        )
        if stored is not None:
            metrics = list(experiment.regression.metrics or experiment.metrics or DEFAULT_METRICS)
            result.checks = check_arms(list(stored.runs), current, metrics, experiment)
            result.verdicts = arm_verdicts(result.checks)
            result.baseline_versions = stored.system_versions
        saved_as = None
        if update_baseline:
            saved_as = _save_as_baseline(store, baseline, experiment.name, runs, versions, sweep_dir)
            result.baseline_updated = True
        documents = _can_draw() if report or history else False
        result.report_path = _night_report(sweep_dir) if report and documents else None
        record_night(
            store, sweep_dir.name, experiment=experiment.name, baseline=baseline,
            runs=current, checks=result.checks, verdicts=result.verdicts,
            compared_with=stored.baseline_id if stored is not None else None, saved_as=saved_as,
            n_errors=len(result.errors),
            report=result.report_path.relative_to(root).as_posix() if result.report_path is not None else None,
        )
    finally:
        store.close()
    if junit_path is not None:
        result.junit_path = write_junit(result, Path(junit_path))
    if history and documents:
        result.history_path = write_history(root).html
    return result


def _can_draw() -> bool:
    """Whether matplotlib (the ``[viz]`` extra) is there for the report and the history; a warning when not: the
    regression's verdict does not depend on them."""
    import importlib.util

    if importlib.util.find_spec("matplotlib") is not None:
        return True
    log.warning("no report or history page: they need matplotlib (pip install 'forest-slam-harness[viz]')")
    return False


def _night_report(sweep_dir: Path) -> Path | None:
    """Write the night's report into ``sweep_dir/report``; None (with a warning) when it cannot be written, e.g.
    because no run finished: the regression's verdict does not depend on it."""
    from harness.experiments.report.build import write_report

    try:
        return write_report(sweep_dir, sweep_dir / "report").html.resolve()
    except HarnessError as exc:
        log.warning("no report for %s: %s", sweep_dir, exc)
        return None


def _versions(runs: list[Any]) -> dict[str, str]:
    out: dict[str, str] = {}
    for run in runs:
        if run.record is not None:
            out.setdefault(run.record.system, str(run.record.version))
    return out


# -- JUnit ---------------------------------------------------------------------------------------------------


def write_junit(result: NightlyResult, path: Path) -> Path:
    """One testsuite, one testcase per (arm, metric) judged over its scenes, each scene's band check a line of its
    text; a regression over scenes is a failure, a run that raised an error."""
    verdicts = result.verdicts
    suite = ET.Element(
        "testsuite",
        name=f"nightly.{result.experiment}",
        tests=str(len(verdicts) + len(result.errors)),
        failures=str(sum(1 for v in verdicts if v.verdict in FAILING)),
        errors=str(len(result.errors)),
        skipped=str(sum(1 for v in verdicts if v.verdict == NEW)),
        timestamp=time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime()),
    )
    props = ET.SubElement(suite, "properties")
    ET.SubElement(props, "property", name="baseline", value=result.baseline)
    for system, version in sorted(result.current_versions.items()):
        ET.SubElement(props, "property", name=f"version.{system}", value=version)
    for system, version in sorted(result.baseline_versions.items()):
        ET.SubElement(props, "property", name=f"baseline_version.{system}", value=version)
    for v in verdicts:
        case = ET.SubElement(suite, "testcase", classname=v.arm_id, name=v.metric)
        lines = [f"{v.metric} over scenes: {v.summary()} (a verdict needs {v.needed}): {v.verdict}"]
        lines += [_check_text(c) for c in result.checks if c.arm_id == v.arm_id and c.metric == v.metric]
        text = "\n".join(lines)
        if v.verdict in FAILING:
            ET.SubElement(case, "failure", message=f"{v.verdict}: {v.metric}", type=v.verdict).text = text
        elif v.verdict == NEW:
            ET.SubElement(case, "skipped", message="arm not in the baseline")
        else:
            ET.SubElement(case, "system-out").text = text
    for key, message in result.errors:
        case = ET.SubElement(suite, "testcase", classname="harness", name=f"run {key}")
        ET.SubElement(case, "error", message="run raised", type="error").text = message
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.indent(suite)
    ET.ElementTree(suite).write(path, encoding="utf-8", xml_declaration=True)
    return path


def _check_text(c: BandCheck) -> str:
    what = "rate" if c.metric == "success_rate" else "median"
    return (
        f"scene {c.scene}: current {what} {c.current_median:.6g} (n={c.n_current}), baseline {what} "
        f"{c.baseline_median:.6g} (n={c.n_baseline}), band [{c.low:.6g}, {c.high:.6g}], {c.direction} is better: "
        f"{c.verdict}"
    )
