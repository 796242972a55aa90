"""The nightly history page: every tracked metric of every arm over the nights, with the band each night was
judged by and its regressions marked, each night linked to its report, and under each arm one row per scene of the
latest night it was checked (each scene against its own baseline band) with the verdict over scenes.

``write_history(root)`` reads ``root/runs.sqlite`` (:func:`harness.experiments.nightly.history.load_history`) and
writes ``root/history/index.html``, ``root/history/history.md`` and ``root/history/figures/*.png``: a static,
self-contained folder (no script, font or style sheet from the network), whose links to the nights' reports are
relative, and only to reports that are still there.
"""

from __future__ import annotations

import html
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from harness.errors import ExperimentError
from harness.experiments.document import Rich, Section, fmt, html_page, markdown_page, slug
from harness.experiments.nightly.figures import CAPTION, MetricSeries, metric_series, plot_metric_history
from harness.experiments.nightly.history import History, Night, load_history
from harness.experiments.nightly.scenes import FAILING, ArmVerdict

HISTORY_DIR = "history"
HISTORY_HTML = "index.html"
HISTORY_MD = "history.md"
#: Units of the metrics that have one (the figures' titles).
UNITS = {"ate_sim3_rmse": "m", "gps_ape_sim3_rmse": "m", "scale_drift_pct_per_100m": "% per 100 m",
         "init_frame": "frame", "runtime_s": "s", "ms_per_frame_median": "ms", "peak_rss_mb": "MB"}
VERDICTS = ("pass", "regressed", "improved", "missing", "new")
#: The page's own layout on top of the shared page style: figure grids that use the page's width (one column on
#: a phone), tables that scroll in their own box, long names that wrap.
EXTRA_CSS = """.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(min(100%,360px),1fr));gap:1em}
.grid figure{margin:0}figcaption{font-size:0.85em}.scroll{overflow-x:auto;max-width:100%}
h1,h2,p,figcaption{overflow-wrap:anywhere}td{overflow-wrap:break-word}.regressed{color:#D55E00;font-weight:bold}
.improved{color:#007a5a}.out{color:#D55E00;font-weight:bold}@media (max-width:600px){body{margin:0.6em}}"""


@dataclass
class HistoryResult:
    """What :func:`write_history` wrote, and the nights it marked as regressed per (arm, metric)."""

    html: Path
    markdown: Path
    n_nights: int
    figures: list[Path] = field(default_factory=list)
    regressions: dict[tuple[str, str], list[str]] = field(default_factory=dict)


def _when(night: Night) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(night.created_at))


def _counts(night: Night) -> str:
    statuses: dict[str, int] = {}
    for r in night.runs:
        statuses[r.status] = statuses.get(r.status, 0) + 1
    return ", ".join(f"{s} {n}" for s, n in sorted(statuses.items())) or "none"


def _report_link(root: Path, out_dir: Path, night: Night) -> tuple[str, str]:
    """(markdown, HTML) of the link to the night's report; plain text when it was not written or is gone."""
    if night.report is None:
        return "none written", "none written"
    target = root / night.report
    if not target.is_file():
        return "not kept", "not kept"
    rel = Path(os.path.relpath(target, out_dir)).as_posix()
    return f"[report]({rel})", f'<a href="{html.escape(rel)}">report</a>'


def _scenes_note(v: ArmVerdict) -> str:
    """`` (3 of 5 scenes)`` for an arm of several scenes, nothing for one of a single scene."""
    return f" ({v.n_bad} of {v.n_scenes} scenes)" if v.n_scenes > 1 else ""


def _regressions_by_arm(night: Night) -> list[str]:
    """``arm: metric, metric`` for each arm with a metric regressed or missing over its scenes that night."""
    by_arm: dict[str, list[str]] = {}
    for v in night.arm_verdicts:
        if v.verdict in FAILING:
            by_arm.setdefault(v.arm_id, []).append(
                v.metric + (" (missing)" if v.verdict == "missing" else "") + _scenes_note(v))
    return [f"{arm}: {', '.join(metrics)}" for arm, metrics in by_arm.items()]


def _lone_scenes(night: Night) -> list[str]:
    """``arm scene: metric`` for each scene out of band on the bad side whose arm did not regress on that metric
    over its scenes (shown, not a verdict)."""
    failing = {(v.arm_id, v.metric) for v in night.arm_verdicts if v.verdict in FAILING}
    return [f"{c.arm_id} {c.scene}: {c.metric}" for c in night.checks
            if c.verdict in FAILING and (c.arm_id, c.metric) not in failing]  # fmt: skip


def _nights_section(history: History, root: Path, out_dir: Path) -> Section:
    """The nights, newest first: runs, verdict counts, the regressions named, the link to each report."""
    sec = Section("Nights")
    header = ["night (UTC start)", "compared with", "runs", *VERDICTS[:4], "regressions", "single scenes worse",
              "report"]
    md_rows, html_rows = [], []
    for night in reversed(history.nights):
        regressed = _regressions_by_arm(night)
        baseline = (f"'{night.baseline}' #{night.compared_with}" if night.compared_with is not None
                    else "nothing (first baseline)")  # fmt: skip
        if night.saved_as is not None:
            baseline += f"; saved as #{night.saved_as}"
        cells = [night.name, baseline, _counts(night),
                 *(str(len(night.judged(v))) for v in VERDICTS[:4]), "; ".join(regressed) or "–",
                 "; ".join(_lone_scenes(night)) or "–"]  # fmt: skip
        link_md, link_html = _report_link(root, out_dir, night)
        md_rows.append("| " + " | ".join([*cells, link_md]) + " |")
        row_class = ' class="regressed"' if night.regressed else ""
        tds = "".join(f"<td>{html.escape(c)}</td>" for c in cells)
        html_rows.append(f'<tr id="night-{html.escape(night.name)}"{row_class}>{tds}<td>{link_html}</td></tr>')
    sec.md.append("\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *md_rows]))
    sec.html.append('<div class="scroll"><table><thead><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in header)
                    + "</tr></thead><tbody>" + "".join(html_rows) + "</tbody></table></div>")  # fmt: skip
    return sec


def _figure_caption(series: MetricSeries) -> str:
    regressed = series.marked("regressed") + series.marked("missing")
    text = f"{series.metric} of {series.arm_id} over {len(series.nights)} nights"
    if series.direction:
        text += f" ({series.direction} is better)"
    return text + (f"; regressed: {', '.join(regressed)}." if regressed else "; no regression.")


def _arm_section(history: History, arm_id: str, fig_dir: Path, out_dir: Path, result: HistoryResult) -> Section:
    """One arm: the legend, then a grid of one figure per metric."""
    sec = Section(arm_id)
    sec.para(CAPTION)
    figures = []
    for metric in ["success_rate", *[m for m in history.metrics(arm_id) if m != "success_rate"]]:
        series = metric_series(history, arm_id, metric)
        if not any(series.runs) and not series.verdict.count("missing"):
            continue
        path = plot_metric_history(series, fig_dir / f"{slug(arm_id)}__{slug(metric)}.png", UNITS.get(metric, ""))
        result.figures.append(path)
        result.regressions[(arm_id, metric)] = series.marked("regressed") + series.marked("missing")
        caption = _figure_caption(series)
        rel = path.relative_to(out_dir).as_posix()
        sec.md.append(f"![{caption}]({rel})")
        figures.append(f'<figure><img src="{html.escape(rel)}" alt="{html.escape(caption)}" width="560" height="320" '
                       f'style="height:auto"><figcaption>{html.escape(caption)}</figcaption></figure>')
    sec.html.append('<div class="grid">' + "".join(figures) + "</div>")
    _scenes_table(sec, history, arm_id)
    return sec


def _scenes_table(sec: Section, history: History, arm_id: str) -> None:
    """The latest night that checked ``arm_id``: one row per scene (its runs' median or rate against its own
    baseline band, and the scene's verdict), then the verdict over scenes of each metric."""
    night = next((n for n in reversed(history.nights) if any(c.arm_id == arm_id for c in n.checks)), None)
    if night is None:
        return
    verdicts = [v for v in night.arm_verdicts if v.arm_id == arm_id and v.metric != "*"]
    metrics = [v.metric for v in verdicts]
    checks = {(c.scene, c.metric): c for c in night.checks if c.arm_id == arm_id}
    rows: list[list[str | Rich]] = []
    for scene in night.scenes(arm_id):
        n_runs = sum(1 for r in night.runs if r.arm_id == arm_id and r.scene == scene)
        cells: list[str | Rich] = [scene, str(n_runs)]
        for metric in metrics:
            c = checks.get((scene, metric))
            new = checks.get((scene, "*"))
            text = (f"{fmt(c.current_median)} in [{fmt(c.low)}, {fmt(c.high)}]: {c.verdict}" if c is not None
                    else "new scene" if new is not None else "–")  # fmt: skip
            bad = c is not None and c.verdict in FAILING
            cells.append(Rich(text, f'<span class="out">{html.escape(text)}</span>') if bad else text)
        rows.append(cells)
    over: list[str | Rich] = ["over scenes", str(sum(1 for r in night.runs if r.arm_id == arm_id))]
    for v in verdicts:
        text = f"{v.summary()}: {v.verdict}"
        over.append(Rich(text, f'<span class="out">{html.escape(text)}</span>') if v.verdict in FAILING else text)
    rows.append(over)
    sec.para(f"Scenes of {arm_id} on night {night.name}: each scene's median (for success_rate the fraction of "
             "runs ok) against that scene's own baseline band, and the verdict over scenes: regressed when a strict "
             "majority of the scenes compared is worse (a single scene out of band is shown, not a verdict).")
    sec.add_table(["scene", "runs", *metrics], rows)


def _intro(history: History, root: Path) -> list[str]:
    first, last = history.nights[0], history.nights[-1]
    counts = ", ".join(f"{len(last.judged(v))} {v}" for v in VERDICTS)
    text = [f"{len(history.nights)} night(s) of the nightly suite '{last.experiment}', from {_when(first)} to "
            f"{_when(last)}, read from {root.name}/runs.sqlite. The latest night, {last.name}, against baseline "
            f"'{last.baseline}': {counts}."]  # fmt: skip
    bad = [v for v in last.arm_verdicts if v.verdict in FAILING]
    if bad:
        text.append("Regressed on the latest night: " + "; ".join(_regression_text(last, v) for v in bad) + ".")
    lone = _lone_scenes(last)
    if lone:
        text.append("Worse on single scenes only (shown, not a regression): " + "; ".join(lone) + ".")
    return text


def _regression_text(night: Night, v: ArmVerdict) -> str:
    """The regression of ``v`` in words: the band of its one scene, or how many of its scenes were worse."""
    checks = [c for c in night.checks if c.arm_id == v.arm_id and c.metric == v.metric]
    if len(checks) == 1:
        c = checks[0]
        return (f"{c.metric} of {c.arm_id}, median {fmt(c.current_median)} outside the band "
                f"[{fmt(c.low)}, {fmt(c.high)}] ({c.direction} is better)")  # fmt: skip
    worse = ", ".join(c.scene for c in checks if c.verdict in FAILING)
    return f"{v.metric} of {v.arm_id}, worse on {v.n_bad} of {v.n_scenes} scenes ({worse}; {v.direction} is better)"


def write_history(root: str | Path, out_dir: str | Path | None = None) -> HistoryResult:
    """Write the history page of the nightly root ``root`` into ``out_dir`` (default ``root/history``)."""
    import matplotlib

    matplotlib.use("Agg")
    from harness.experiments.sweep.sweepdir import open_store

    root = Path(root).resolve()
    database = root / "runs.sqlite"
    if not database.is_file():
        raise ExperimentError("no results database", file=database, hint="run `harness nightly` first")
    store = open_store(database, readonly=None)
    try:
        history = load_history(store)
    finally:
        store.close()
    if not history.nights:
        raise ExperimentError("the results database has no recorded night", file=database,
                              hint="run `harness nightly` first")  # fmt: skip
    out = Path(out_dir).resolve() if out_dir is not None else root / HISTORY_DIR
    fig_dir = out / "figures"
    result = HistoryResult(out / HISTORY_HTML, out / HISTORY_MD, len(history.nights))
    sections = [_nights_section(history, root, out)]
    sections += [_arm_section(history, arm, fig_dir, out, result) for arm in history.arms()]
    title = f"Nightly history: {history.nights[-1].experiment}"
    intro = _intro(history, root)
    out.mkdir(parents=True, exist_ok=True)
    result.markdown.write_text(markdown_page(title, intro, sections))
    page = html_page(title, [f"<p>{html.escape(t)}</p>" for t in intro], sections)
    head = '<meta name="viewport" content="width=device-width, initial-scale=1">' + f"<style>{EXTRA_CSS}</style>"
    result.html.write_text(page.replace("</head>", head + "</head>", 1))
    for stale in set(fig_dir.glob("*.png")) - set(result.figures):  # figures of arms or metrics no longer tracked
        stale.unlink()
    return result
