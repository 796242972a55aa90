"""``harness report``: an HTML page, a markdown file and one page per run for one sweep directory, in one folder
that opens from disk and publishes as static files (no network at view time).

Contents, in reading order: what was compared on what, the verdicts in words with their numbers and what the
design allows, the outliers (arms whose repeats disagree) and failures linked to their run pages
(:mod:`harness.experiments.report.summary`); the per-arm table (the columns that matter, every metric's median
[IQR] one click away); the pairwise comparisons (one :class:`~harness.stats.pairtest.PairTest` a row: paired by
scene where the arms share scenes, else the exact Mann-Whitney test with the Hodges-Lehmann shift and Fisher's exact
test on success; the medians compared, the effect with its bootstrap CI; a verdict only below alpha, on
Holm-adjusted p with ``holm: true``); the study's sections; box plots per metric and arm; top-down trajectories
of every finished run against the ground truth or the GPS track (each tracked segment Sim(3)-aligned on its own
with harness.traj, as in the paper's Fig. 2); every run's timeline; the failed runs with their log tail. Each run
has its page (:mod:`harness.experiments.report.runpage`). Figures are PNG files under ``OUT/figures/`` written with
matplotlib's Agg backend; every test, with its p, Holm-adjusted p, effect and interval, is a row of
``OUT/verdicts.csv`` (:mod:`harness.experiments.verdicts`); ``OUT/report_cost.json`` measures the folder.
"""

from __future__ import annotations

import html
import json
import logging
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import ExperimentError, HarnessError
from harness.experiments.config import Experiment
from harness.experiments.document import Rich, Section, fmt, html_page, link, markdown_page, slug
from harness.experiments.report import plots, summary
from harness.experiments.report.runpage import RunPage, write_run_pages
from harness.experiments.runframes import dataset_source, load_reference, runs_by_dataset
from harness.experiments.study.build import StudyResult, build_study
from harness.experiments.sweep.sweepdir import (
    FinishedRun,
    SweepRun,
    finished_runs,
    load_sweep_runs,
    read_sessions,
    read_sweep_experiment,
    run_status,
    sweep_samples,
)
from harness.experiments.verdicts import CSV_FILE, verdict_rows, write_verdicts_csv
from harness.formats.run_table import RUN_TABLE, RUN_TABLE_MD, run_row, run_table_markdown, write_run_table
from harness.run.folder import RunFolder
from harness.run.schema import RECORDING
from harness.stats.arms import (
    ArmKey,
    ArmSummary,
    compare_arms,
    comparison_verdict,
    numeric_metric_names,
    summarise_arms,
)
from harness.stats.pairtest import PairTest
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

MAX_TIMELINE_STATS = 8


@dataclass
class ReportResult:
    html: Path
    markdown: Path
    verdicts: Path
    n_runs: int
    n_figures: int
    figures: list[Path] = field(default_factory=list)
    study: StudyResult | None = None  # when the experiment has a `study:` block
    pages: list[RunPage] = field(default_factory=list)  # the run browser, one page per finished run
    write_s: float = math.nan  # wall time to write the whole folder, seconds (report_cost.json)
    folder_bytes: int = 0  # size of the folder's files but report_cost.json, bytes


#: The report folder's own measure of itself (:func:`write_cost`), and its sentence.
COST_FILE = "report_cost.json"
COST_MD = "report_cost.md"
COST_FILES = (COST_FILE, COST_MD)


def write_cost(out_dir: Path, sweep_dir: Path, n_runs: int, write_s: float) -> dict[str, Any]:
    """Write ``out_dir/report_cost.json`` and its sentence ``report_cost.md`` (:func:`cost_markdown`): the
    folder's files and bytes (all of them, then the figures, the Rerun recordings copied beside the run pages, the
    rest of the run pages with their copies and thumbnails, the rest), the runs it shows and the seconds it took to
    write, measured before these two files were added; returns what it wrote."""
    files = [p for p in out_dir.rglob("*") if p.is_file() and p.name not in COST_FILES]
    parts = {"figures": 0, "recordings": 0, "runs": 0, "other": 0}
    for f in files:
        rel = f.relative_to(out_dir).parts
        part = "recordings" if f.name == RECORDING else rel[0] if rel[0] in parts and len(rel) > 1 else "other"
        parts[part] += f.stat().st_size
    cost = {"sweep": sweep_dir.name, "experiment": read_sweep_experiment(sweep_dir).name, "runs": n_runs,
            "files": len(files), "bytes": sum(parts.values()), "bytes_by_part": parts, "write_s": round(write_s, 2),
            "cpu_count": os.cpu_count()}  # fmt: skip
    (out_dir / COST_FILE).write_text(json.dumps(cost, indent=1) + "\n", encoding="utf-8")
    (out_dir / COST_MD).write_text(cost_markdown(cost), encoding="utf-8")
    return cost


def cost_markdown(cost: dict[str, Any]) -> str:
    """The report folder's cost (``report_cost.json``) as one markdown sentence."""
    parts = cost["bytes_by_part"]

    def mb(n: float) -> str:
        return f"{n / 1e6:.1f} MB"

    return (f"The report of the `{cost['experiment']}` sweep ({cost['runs']} runs) is {mb(cost['bytes'])} in "
            f"{cost['files']} files: figures {mb(parts['figures'])}, the Rerun recordings copied beside the run pages "
            f"{mb(parts['recordings'])}, the rest of the run pages (copies of config.yaml, metrics.json and the log's "
            f"tail, top-down figures, thumbnails) {mb(parts['runs'])}, the rest {mb(parts['other'])}; writing it "
            f"took {cost['write_s']:.1f} s on a machine with {cost['cpu_count']} CPUs.\n")


def write_report(sweep_dir: str | Path, out_dir: str | Path) -> ReportResult:
    """Write ``out_dir/report.html``, ``out_dir/report.md``, ``out_dir/figures/*.png``, ``out_dir/verdicts.csv`` and
    ``out_dir/runs.csv`` (one row per finished run, :mod:`harness.formats.run_table`) with its markdown table
    ``out_dir/runs.md`` for ``sweep_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    started = time.perf_counter()
    sweep_dir, out_dir = Path(sweep_dir).resolve(), Path(out_dir)
    experiment = read_sweep_experiment(sweep_dir)
    runs = load_sweep_runs(sweep_dir)
    finished = finished_runs(runs)
    if not finished:
        raise ExperimentError("the sweep has no finished run yet", file=sweep_dir, hint="run `harness sweep` first")
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    samples = sweep_samples(runs)
    metrics = _report_metrics(experiment, samples)
    summaries = summarise_arms(samples, metrics)
    arms = _arm_keys(runs)
    directions = {m: (d.value == "higher") if (d := experiment.direction(m)) else None for m in metrics}
    comparisons = compare_arms(samples, arms, metrics, n_boot=experiment.bootstrap, seed=experiment.seed)
    figures: list[Path] = []
    pages = write_run_pages(finished, out_dir, fig_dir, experiment.name, figures)
    study = None
    if experiment.study is not None:  # the paper-study section, after the pairwise comparisons
        study = build_study(experiment, runs, out_dir, fig_dir, read_sessions(sweep_dir))
    rows = verdict_rows(comparisons, {a.arm_id: a for a in arms}, study.verdicts if study is not None else (),
                        alpha=experiment.alpha, holm=experiment.holm, directions=directions,
                        extra=study.paper.verdict_rows if study is not None else ())  # fmt: skip
    sections = [
        summary.verdicts_section(rows, experiment.alpha),
        summary.flags_section(finished, pages),
        _arms_section(experiment, runs, summaries, metrics, finished, pages),
        _comparison_section(comparisons, directions, experiment.alpha, experiment.holm),
        *(study.sections if study is not None else []),
        _boxplot_section(summaries, metrics, fig_dir, figures),
        _trajectory_section(finished, fig_dir, figures, pages),
        _timeline_section(finished, pages),
        _failure_section(finished, pages),
    ]
    if study is not None:
        figures += study.figures
    md_path, html_path = _write_documents(experiment, sweep_dir, out_dir, sections, runs)
    run_rows = [run_row(r.plan.arm_id, r.plan.system, r.plan.dataset, r.plan.repeat,
                        {k: r.plan.params.get(k) for k in r.plan.varied}, run_status(r), r.record.metrics)
                for r in finished]  # fmt: skip
    write_run_table(out_dir / RUN_TABLE, run_rows)
    (out_dir / RUN_TABLE_MD).write_text(run_table_markdown(run_rows))
    csv_path = write_verdicts_csv(out_dir / CSV_FILE, rows)
    cost = write_cost(out_dir, sweep_dir, len(finished), time.perf_counter() - started)
    return ReportResult(html_path, md_path, csv_path, len(finished), len(figures), figures, study,
                        pages=list(pages.values()), write_s=cost["write_s"], folder_bytes=cost["bytes"])


# -- data ----------------------------------------------------------------------------------------------------


def _report_metrics(experiment: Experiment, samples: list[Any]) -> list[str]:
    if experiment.metrics:
        return list(experiment.metrics)
    names = numeric_metric_names(samples)
    try:
        from harness.run.store import METRIC_COLUMNS

        preferred = [m for m in METRIC_COLUMNS if m in names]
    except ImportError:  # pragma: no cover
        preferred = []
    extra = [m for m in ("n_keyframes", "n_map_points") if m in names]
    return [m for m in preferred if m != "n_frames"] + extra


def _arm_keys(runs: list[SweepRun]) -> list[ArmKey]:
    seen: dict[str, ArmKey] = {}
    for r in runs:
        p = r.plan
        if p.arm_id not in seen:
            varied = {k: p.params[k] for k in p.varied if k in p.params}
            seen[p.arm_id] = ArmKey(p.arm_id, p.system, p.family or p.dataset, varied)  # a family's arms share it
    return list(seen.values())


# -- sections ------------------------------------------------------------------------------------------------


def _arms_section(
    experiment: Experiment, runs: list[SweepRun], summaries: dict[str, ArmSummary], metrics: list[str],
    finished: list[FinishedRun], pages: dict[str, RunPage],
) -> Section:
    """The arms table with the columns that matter (:func:`summary.arms_table`), then every metric's median [IQR]
    behind a click."""
    sec = Section("Arms")
    n_done = sum(1 for r in runs if r.record is not None)
    sec.para(f"{n_done} of {len(runs)} planned runs finished; success = status ok. Tracked and correct: fractions "
             "of the frames fed; ATE: Sim(3)-aligned RMSE per tracked segment (m); drift: scale drift in % per "
             "100 m. Cells: the median, then every repeat's value in repeat order; each run links to its page.")
    sec.add_table(*summary.arms_table(summaries, finished, pages))
    sec.raw_html("<details><summary>Every metric: median [q1, q3] (n) per arm</summary>")
    header = ["arm", "runs", "success", "statuses"] + metrics
    rows: list[list[str | Rich]] = []
    for arm_id, s in summaries.items():
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(s.status_counts.items()))
        cells = [
            f"{fmt(m.median)} [{fmt(m.q1)}, {fmt(m.q3)}] ({m.n})" if m.n else "–"
            for m in (s.metrics[name] for name in metrics)
        ]
        rows.append([arm_id, str(s.n_runs), f"{s.success_rate:.0%}", statuses, *cells])
    sec.add_table(header, rows)
    sec.raw_html("</details>")
    return sec


def _comparison_section(comparisons: list[PairTest], directions: Mapping[str, bool | None], alpha: float,
                        holm: bool) -> Section:
    sec = Section("Pairwise comparisons (arms differing in one factor)")
    sec.para(
        "Arms that share at least two scenes: paired by scene (one value per arm and scene, the median of its "
        "reruns; ok by majority), the exact Wilcoxon signed-rank test with its effect the median paired difference "
        "B - A, success_rate by the exact McNemar test with the difference of the shares of scenes ok; other pairs: "
        "the two-sided Mann-Whitney test of B against A, exact given the ties, with the Hodges-Lehmann shift, "
        "success_rate by Fisher's exact test with the difference of ok rates; medians over scenes (paired) or runs, "
        "ok rates for success_rate; every effect with a seeded 95 % bootstrap CI; a verdict only where p < "
        f"{alpha}"
        + (f" after Holm's adjustment over all {len(comparisons)} comparisons." if holm else
           f", unadjusted for the {len(comparisons)} comparisons (Holm-adjusted p shown beside it; `holm: true` "
           "judges on it).")  # fmt: skip
    )
    if not comparisons:
        sec.para("No pair of arms differs in exactly one factor.")
        return sec
    header = ["A", "B", "metric", "median A", "median B", "effect", "95% CI", "statistic", "p", "p (Holm)",
              "verdict"]
    rows = [
        [t.arm_a, t.arm_b, t.metric, fmt(t.median_a), fmt(t.median_b), f"{t.effect_name} {fmt(t.effect)}",
         f"[{fmt(t.ci_low)}, {fmt(t.ci_high)}]", fmt(t.statistic), fmt(t.p, 3), fmt(t.p_holm, 3),
         comparison_verdict(t, directions, alpha=alpha, holm=holm)]
        for t in comparisons
    ]
    sec.raw_html(f"<details><summary>All {len(comparisons)} comparisons</summary>")
    sec.add_table(header, rows)
    sec.raw_html("</details>")
    return sec


def _boxplot_section(
    summaries: dict[str, ArmSummary], metrics: list[str], fig_dir: Path, figures: list[Path]
) -> Section:
    """One box plot per metric; the headline metrics first, the rest behind a click."""
    sec = Section("Box plots per metric and arm")
    headline = [m for m in summary.HEADLINE_METRICS + ("scale_drift_pct_per_100m",) if m in metrics]
    rest = [m for m in metrics if m not in headline]
    for group in (headline, rest):
        if group is rest and rest:
            sec.raw_html(f"<details><summary>The other {len(rest)} metrics</summary>")
        for metric in group:
            data = {arm: list(s.metrics[metric].values) for arm, s in summaries.items()}
            if not any(data.values()):
                continue
            path = fig_dir / f"box_{slug(metric)}.png"
            plots.box_plot(data, metric, path)
            figures.append(path)
            sec.figure(path, f"{metric} per arm: each dot one repeat, the box its quartiles, the line the median "
                       "(each run's page is linked from the arms table)", links=[link("arms table", "#arms")])
        if group is rest and rest:
            sec.raw_html("</details>")
    return sec


def _dataset_tracks(
    group: list[FinishedRun], reference: Trajectory | None
) -> tuple[list[plots.Track], Trajectory | None]:
    """Every run's aligned track, and the reference cut to the time span the runs were fed (0.5 s margin)."""
    tracks, spans = [], []
    for r in group:
        try:
            frames = RunFolder(Path(r.record.run_dir)).frames()
        except HarnessError as exc:
            log.info("no frames for run %s: %s", r.record.run_id, exc)
            continue
        if len(frames):
            t = frames.timestamps_s
            spans.append((float(np.nanmin(t)), float(np.nanmax(t))))
        tracks.append(plots.aligned_track(r.plan.arm_id, r.plan.repeat, frames, reference))
    if reference is not None and spans:  # the part of the path the systems were fed
        t0, t1 = min(a for a, _ in spans), max(b for _, b in spans)
        keep = (reference.timestamps_s >= t0 - 0.5) & (reference.timestamps_s <= t1 + 0.5)
        if keep.sum() >= 2:
            reference = reference.subset(keep)
    return tracks, reference


def _page_links(group: list[FinishedRun], pages: dict[str, RunPage]) -> list[Rich]:
    """Links to the run pages of ``group``, each named by its arm's varied parameters (or system) and repeat."""
    out = []
    for r in group:
        page = pages.get(r.record.run_id)
        if page is not None:
            name = r.plan.arm_id.split("/", 2)[-1] if r.plan.varied else r.plan.system
            out.append(link(f"{name} r{r.plan.repeat}", page.href))
    return out


def _trajectory_section(finished: list[FinishedRun], fig_dir: Path, figures: list[Path],
                        pages: dict[str, RunPage]) -> Section:
    sec = Section("Trajectories, top-down (Sim(3)-aligned per tracked segment)")
    for dataset, group in runs_by_dataset(finished).items():
        reference: Trajectory | None
        try:
            reference, ref_kind = load_reference(dataset_source(dataset, group))
        except HarnessError as exc:
            sec.para(f"{dataset}: no reference trajectory ({exc})")
            reference, ref_kind = None, "none"
        tracks, reference = _dataset_tracks(group, reference)
        if not any(t.segments for t in tracks) and reference is None:
            continue
        name = Path(dataset).name
        path = fig_dir / f"traj_{slug(name)}.png"
        plots.top_down(reference, ref_kind, tracks, name, path)
        figures.append(path)
        notes = "; ".join(t.note for t in tracks if t.note)
        sec.figure(path, f"{name}: black line the {ref_kind} (dot its start), one colour per arm, each line a "
                   "run's tracked segment Sim(3)-aligned on its own" + (f" ({notes})" if notes else "")
                   + "; runs:", links=_page_links(group, pages))
    return sec


def _timeline_section(finished: list[FinishedRun], pages: dict[str, RunPage]) -> Section:
    """Every run's timeline (drawn with its page) in one grid behind a click, each linked to its page."""
    sec = Section("Tracking state per frame, with the appearance statistics beneath")
    shown = [(r, p) for r in finished if (p := pages.get(r.record.run_id)) is not None and p.timeline is not None]
    sec.para(f"{len(shown)} runs; each strip: the state of every frame fed (green ok, orange recently lost, "
             "vermillion lost, grey not initialised), then its correctness, tracked points and appearance statistics "
             "against the same time axis; dotted lines at losses of track. Each links to its run page.")
    sec.raw_html(f"<details><summary>Every run's timeline ({len(shown)})</summary>")
    for r, page in shown:
        assert page.timeline is not None
        title = f"{r.plan.arm_id} · repeat {r.plan.repeat} · {r.record.status}"
        sec.figure(page.timeline, title, links=[link("run page", page.href)])
    sec.raw_html("</details>")
    return sec


def _failure_section(finished: list[FinishedRun], pages: dict[str, RunPage]) -> Section:
    sec = Section("Failed runs")
    failed = [r for r in finished if str(r.record.status) != "ok"]
    if not failed:
        sec.para("None: every finished run has status ok.")
        return sec
    for r in failed:
        run_dir = Path(r.record.run_dir)
        log_path, tail = RunFolder(run_dir).log_tail()
        head = f"{r.plan.arm_id} · repeat {r.plan.repeat} · status **{r.record.status}** · {run_dir}"
        reason = r.record.metrics.get("failure")
        if reason:
            head += f" · {reason}"
        sec.md.append(f"#### {r.plan.arm_id} repeat {r.plan.repeat}: {r.record.status}"
                      + (f" ({reason})" if reason else ""))
        sec.md.append(f"Run directory `{run_dir}`; log `{log_path.name if log_path else '-'}` (last lines):")
        sec.md.append("```\n" + (tail or "(no log)") + "\n```")
        page = pages.get(r.record.run_id)
        more = f" · {link('run page', page.href).html}" if page is not None else ""
        sec.html.append(f"<details><summary>{html.escape(head.replace('**', ''))}{more}</summary>"
                        f"<pre>{html.escape(tail or '(no log)')}</pre></details>")
    return sec


# -- documents -----------------------------------------------------------------------------------------------


def _intro(experiment: Experiment, sweep_dir: Path, runs: list[SweepRun]) -> tuple[list[str], list[str]]:
    """The paragraphs above the sections, as (markdown, HTML): what was compared, then the sweep folder."""
    md, h = summary.overview(experiment, runs, finished_runs(runs))
    if experiment.description:
        md.append(experiment.description.strip())
        h.append(f"<p>{html.escape(experiment.description.strip())}</p>")
    md.append(f"Sweep directory `{sweep_dir}`.")
    h.append(f"<p>Sweep directory <code>{html.escape(str(sweep_dir))}</code>; each run's page holds copies of "
             "its small files, so this folder stands on its own.</p>")
    return md, h


def _write_documents(
    experiment: Experiment, sweep_dir: Path, out_dir: Path, sections: list[Section], runs: list[SweepRun]
) -> tuple[Path, Path]:
    intro_md, intro_html = _intro(experiment, sweep_dir, runs)
    heading = f"Sweep report: {experiment.name}"
    md_path, html_path = out_dir / "report.md", out_dir / "report.html"
    md_path.write_text(markdown_page(heading, intro_md, sections), encoding="utf-8")
    html_path.write_text(html_page(heading, intro_html, sections, title=experiment.name), encoding="utf-8")
    return md_path, html_path
