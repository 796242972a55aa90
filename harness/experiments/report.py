"""``harness report``: an HTML page and a markdown file for one sweep directory.

Contents: the per-arm table (success rate, median [IQR] of each metric), the pairwise comparisons (Mann-Whitney U,
bootstrap CI of the median difference, a verdict only where significant), box plots per metric and arm,
top-down trajectories of every finished run against the ground truth or the GPS track (each tracked segment
Sim(3)-aligned on its own with harness.traj, as in the paper's Fig. 2), a tracking-state timeline per run with its
appearance statistics beneath it (from the run's frames.csv), and the failed runs with their status and log tail.
Figures are PNG files under ``OUT/figures/`` written with matplotlib's Agg backend.
"""

from __future__ import annotations

import csv
import html
import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import ExperimentError, HarnessError
from harness.experiments.config import Experiment
from harness.experiments.stats import ArmKey, ArmSummary, Comparison, compare_arms, numeric_metric_names, summarise_arms
from harness.experiments.sweepdir import SweepRun, load_sweep_runs, read_sweep_experiment, sweep_samples

log = logging.getLogger(__name__)

LOG_TAIL_LINES = 20
MAX_TIMELINE_STATS = 8


@dataclass
class ReportResult:
    html: Path
    markdown: Path
    n_runs: int
    n_figures: int
    figures: list[Path] = field(default_factory=list)
    study: Any = None  # harness.experiments.study.StudyResult when the experiment has a `study:` block


@dataclass
class _Section:
    title: str
    md: list[str] = field(default_factory=list)
    html: list[str] = field(default_factory=list)


def write_report(sweep_dir: str | Path, out_dir: str | Path) -> ReportResult:
    """Write ``out_dir/report.html``, ``out_dir/report.md`` and ``out_dir/figures/*.png`` for ``sweep_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    sweep_dir, out_dir = Path(sweep_dir).resolve(), Path(out_dir)
    experiment = read_sweep_experiment(sweep_dir)
    runs = load_sweep_runs(sweep_dir)
    finished = [r for r in runs if r.record is not None]
    if not finished:
        raise ExperimentError("the sweep has no finished run yet", file=sweep_dir, hint="run `harness sweep` first")
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    samples = sweep_samples(runs)
    metrics = _report_metrics(experiment, samples)
    summaries = summarise_arms(samples, metrics)
    arms = _arm_keys(runs)
    directions = {m: (d.value == "higher") if (d := experiment.direction(m)) else None for m in metrics}
    comparisons = compare_arms(
        samples, arms, metrics, directions=directions, alpha=experiment.alpha, n_boot=experiment.bootstrap,
        seed=experiment.seed, holm=experiment.holm,
    )
    figures: list[Path] = []
    sections = [
        _summary_section(experiment, runs, summaries, metrics),
        _comparison_section(comparisons, experiment.alpha, experiment.holm),
        _boxplot_section(summaries, metrics, fig_dir, figures),
        _trajectory_section(finished, fig_dir, figures),
        _timeline_section(finished, fig_dir, figures),
        _failure_section(finished),
    ]
    study = None
    if experiment.study is not None:  # the paper-study section, after the pairwise comparisons
        from harness.experiments.study import build_study

        study = build_study(experiment, runs, out_dir, fig_dir)
        sections[2:2] = study.sections
        figures += study.figures
    md_path, html_path = out_dir / "report.md", out_dir / "report.html"
    md_path.write_text(_markdown(experiment, sweep_dir, sections), encoding="utf-8")
    html_path.write_text(_html(experiment, sweep_dir, sections), encoding="utf-8")
    return ReportResult(html_path, md_path, len(finished), len(figures), figures, study)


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
            seen[p.arm_id] = ArmKey(p.arm_id, p.system, p.dataset, varied)
    return list(seen.values())


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")[:80]


def _fmt(v: float, digits: int = 4) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g}"


# -- sections ------------------------------------------------------------------------------------------------


def _table(header: list[str], rows: list[list[str]]) -> tuple[list[str], list[str]]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    md = ["\n".join(lines)]  # one markdown block: no blank lines inside a table
    h = ["<table><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr></thead><tbody>"]
    h += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows]
    h.append("</tbody></table>")
    return md, h


def _summary_section(
    experiment: Experiment, runs: list[SweepRun], summaries: dict[str, ArmSummary], metrics: list[str]
) -> _Section:
    sec = _Section("Arms: median [IQR] over repeats")
    n_done = sum(1 for r in runs if r.record is not None)
    sec.md.append(f"{n_done} of {len(runs)} planned runs finished; success = status ok. Cells: median [q1, q3] (n).")
    sec.html.append(f"<p>{sec.md[-1]}</p>")
    header = ["arm", "runs", "success", "statuses"] + metrics
    rows = []
    for arm_id, s in summaries.items():
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(s.status_counts.items()))
        cells = [
            f"{_fmt(m.median)} [{_fmt(m.q1)}, {_fmt(m.q3)}] ({m.n})" if m.n else "–"
            for m in (s.metrics[name] for name in metrics)
        ]
        rows.append([arm_id, str(s.n_runs), f"{s.success_rate:.0%}", statuses, *cells])
    md, h = _table(header, rows)
    sec.md += md
    sec.html += h
    return sec


def _comparison_section(comparisons: list[Comparison], alpha: float, holm: bool) -> _Section:
    sec = _Section("Pairwise comparisons (arms differing in one factor)")
    text = (
        f"Two-sided Mann-Whitney U test of B against A; diff = median(B) - median(A) with a 95 % percentile "
        f"bootstrap CI; success_rate by Fisher's exact test; a verdict only where p < {alpha}"
        + (" after Holm's adjustment over all comparisons." if holm else " (Holm-adjusted p shown for the family).")
    )
    sec.md.append(text)
    sec.html.append(f"<p>{html.escape(text)}</p>")
    if not comparisons:
        sec.md.append("No pair of arms differs in exactly one factor.")
        sec.html.append("<p>No pair of arms differs in exactly one factor.</p>")
        return sec
    header = ["A", "B", "metric", "median A", "median B", "diff", "95% CI", "U", "p", "p (Holm)", "verdict"]
    rows = [
        [c.arm_a, c.arm_b, c.metric, _fmt(c.median_a), _fmt(c.median_b), _fmt(c.diff),
         f"[{_fmt(c.ci_low)}, {_fmt(c.ci_high)}]", _fmt(c.u_statistic), _fmt(c.p_value, 3), _fmt(c.p_holm, 3),
         c.verdict]
        for c in comparisons
    ]
    md, h = _table(header, rows)
    sec.md += md
    sec.html += h
    return sec


def _image(sec: _Section, path: Path, caption: str) -> None:
    rel = f"figures/{path.name}"
    sec.md.append(f"![{caption}]({rel})")
    sec.html.append(f'<figure><img src="{rel}" alt="{html.escape(caption)}"><figcaption>{html.escape(caption)}'
                    "</figcaption></figure>")


def _boxplot_section(
    summaries: dict[str, ArmSummary], metrics: list[str], fig_dir: Path, figures: list[Path]
) -> _Section:
    from harness.experiments import plots

    sec = _Section("Box plots per metric and arm")
    for metric in metrics:
        data = {arm: list(s.metrics[metric].values) for arm, s in summaries.items()}
        if not any(data.values()):
            continue
        path = fig_dir / f"box_{_slug(metric)}.png"
        plots.box_plot(data, metric, path)
        figures.append(path)
        _image(sec, path, f"{metric} per arm (each dot one repeat)")
    return sec


def _trajectory_section(finished: list[SweepRun], fig_dir: Path, figures: list[Path]) -> _Section:
    from harness.experiments import plots

    sec = _Section("Trajectories, top-down (Sim(3)-aligned per tracked segment)")
    by_dataset: dict[str, list[SweepRun]] = {}
    for r in finished:
        by_dataset.setdefault(r.plan.dataset, []).append(r)
    for dataset, group in by_dataset.items():
        source = next((p for r in group if (p := plots.run_dataset_path(Path(r.record.run_dir)))), dataset)
        try:
            reference, ref_kind = plots.load_reference(source)
        except HarnessError as exc:
            sec.md.append(f"{dataset}: no reference trajectory ({exc})")
            sec.html.append(f"<p>{html.escape(sec.md[-1])}</p>")
            reference, ref_kind = None, "none"
        tracks, spans = [], []
        for r in group:
            try:
                table = plots.read_run_frames(Path(r.record.run_dir))
            except HarnessError as exc:
                log.info("no frames for run %s: %s", r.record.run_id, exc)
                continue
            if len(table.table):
                spans.append((float(np.nanmin(table.table.timestamps_s)), float(np.nanmax(table.table.timestamps_s))))
            tracks.append(plots.aligned_track(r.plan.arm_id, r.plan.repeat, table, reference))
        if reference is not None and spans:  # the part of the path the systems were fed
            t0, t1 = min(a for a, _ in spans), max(b for _, b in spans)
            keep = (reference.timestamps_s >= t0 - 0.5) & (reference.timestamps_s <= t1 + 0.5)
            if keep.sum() >= 2:
                reference = reference.subset(keep)
        if not any(t.segments for t in tracks) and reference is None:
            continue
        path = fig_dir / f"traj_{_slug(Path(dataset).name)}.png"
        plots.top_down(reference, ref_kind, tracks, Path(dataset).name, path)
        figures.append(path)
        notes = "; ".join(t.note for t in tracks if t.note)
        _image(sec, path, f"{Path(dataset).name}: runs against {ref_kind}" + (f" ({notes})" if notes else ""))
    return sec


def _timeline_section(finished: list[SweepRun], fig_dir: Path, figures: list[Path]) -> _Section:
    from harness.experiments import plots

    sec = _Section("Tracking state per frame, with the appearance statistics beneath")
    for r in finished:
        run_dir = Path(r.record.run_dir)
        try:
            table = plots.read_run_frames(run_dir)
        except HarnessError as exc:
            sec.md.append(f"{r.plan.arm_id} repeat {r.plan.repeat}: no frames.csv ({exc})")
            sec.html.append(f"<p>{html.escape(sec.md[-1])}</p>")
            continue
        path = fig_dir / f"timeline_{_slug(r.record.run_id)}.png"
        title = f"{r.plan.arm_id} · repeat {r.plan.repeat} · {r.record.status}"
        plots.timeline(table, title, path, MAX_TIMELINE_STATS)
        figures.append(path)
        _image(sec, path, title)
    return sec


def _failure_section(finished: list[SweepRun]) -> _Section:
    sec = _Section("Failed runs")
    failed = [r for r in finished if str(r.record.status) != "ok"]
    if not failed:
        sec.md.append("None: every finished run has status ok.")
        sec.html.append(f"<p>{sec.md[-1]}</p>")
        return sec
    for r in failed:
        run_dir = Path(r.record.run_dir)
        log_path, tail = log_tail(run_dir)
        head = f"{r.plan.arm_id} · repeat {r.plan.repeat} · status **{r.record.status}** · {run_dir}"
        reason = r.record.metrics.get("failure")
        if reason:
            head += f" · {reason}"
        sec.md.append(f"#### {r.plan.arm_id} repeat {r.plan.repeat}: {r.record.status}" + (f" ({reason})" if reason else ""))
        sec.md.append(f"Run directory `{run_dir}`; log `{log_path.name if log_path else '-'}` (last lines):")
        sec.md.append("```\n" + (tail or "(no log)") + "\n```")
        sec.html.append(f"<h4>{html.escape(head.replace('**', ''))}</h4>")
        sec.html.append(f"<pre>{html.escape(tail or '(no log)')}</pre>")
    return sec


def log_tail(run_dir: Path, n_lines: int = LOG_TAIL_LINES) -> tuple[Path | None, str]:
    """The last lines of the run's log (``log.txt``, ``*.log``, ``stderr*`` or ``stdout*``), newest first found."""
    candidates: list[Path] = []
    for pattern in ("log.txt", "*.log", "stderr*", "stdout*", "work/*.log", "work/std*"):
        candidates += [p for p in sorted(run_dir.glob(pattern)) if p.is_file() and p not in candidates]
    for path in candidates:
        try:
            lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            continue
        if lines:
            return path, "\n".join(lines[-n_lines:])
    return (candidates[0] if candidates else None), ""


# -- documents -----------------------------------------------------------------------------------------------


def _markdown(experiment: Experiment, sweep_dir: Path, sections: list[_Section]) -> str:
    lines = [f"# Sweep report: {experiment.name}", ""]
    if experiment.description:
        lines += [experiment.description.strip(), ""]
    lines += [
        f"Sweep directory `{sweep_dir}`; systems {', '.join(experiment.systems)}; {experiment.repeats} repeats per arm.",
        "",
    ]
    for sec in sections:
        lines += [f"## {sec.title}", ""] + [*(x for item in sec.md for x in (item, ""))]
    return "\n".join(lines)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;
font-size:0.85em;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}th{background:#f3f3f3}
img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}pre{background:#f7f7f7;padding:0.6em;overflow-x:auto;
font-size:0.8em}"""


def _html(experiment: Experiment, sweep_dir: Path, sections: list[_Section]) -> str:
    body = [f"<h1>Sweep report: {html.escape(experiment.name)}</h1>"]
    if experiment.description:
        body.append(f"<p>{html.escape(experiment.description.strip())}</p>")
    body.append(f"<p>Sweep directory <code>{html.escape(str(sweep_dir))}</code>; systems "
                f"{html.escape(', '.join(experiment.systems))}; {experiment.repeats} repeats per arm.</p>")
    for sec in sections:
        body.append(f"<h2>{html.escape(sec.title)}</h2>")
        body += sec.html
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(experiment.name)}</title><style>{_CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )


def read_csv_columns(path: Path) -> tuple[list[str], dict[str, list[str]]]:
    """Header and raw string columns of a CSV file."""
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = [h.strip() for h in next(reader, [])]
        cols: dict[str, list[str]] = {h: [] for h in header}
        for row in reader:
            for h, cell in zip(header, row):
                cols[h].append(cell.strip())
    return header, cols


def numeric_column(values: list[str]) -> np.ndarray:
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):
        try:
            out[i] = float(v) if v else np.nan
        except ValueError:
            return np.full(len(values), np.nan)
    return out
