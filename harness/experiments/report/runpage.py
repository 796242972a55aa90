"""The report's run browser: one page per finished run, ``OUT/runs/<run>.html``, beside its own folder
``OUT/runs/<run>/`` of small copies (config.yaml, metrics.json, the log's tail, the Rerun recording when it is
small, the top-down figure, thumbnails of the frames around each loss), so that the report folder opens from disk
and publishes as static files without the sweep folder.

A page holds the status and metrics; the run against its reference, top-down, with correct, incorrect and lost
frames marked; its tracking state and correctness over time on the time axis of its appearance statistics, the
losses marked (the same figure the report's timeline grid shows, ``OUT/figures/timeline_<run>.png``); the frames
around its losses; the log's tail; its files and the command that reruns it.
"""

from __future__ import annotations

import html
import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.catalog.named import open_sequence
from harness.datasets.sequence import Sequence
from harness.errors import HarnessError
from harness.experiments.document import Rich, Section, fmt, html_page, link, slug
from harness.experiments.palette import INCORRECT_COLOUR, STATE_COLOURS
from harness.experiments.report import plots, runplots, thumbs
from harness.experiments.runframes import (
    dataset_source,
    frame_correctness,
    runs_by_dataset,
    sequence_reference,
)
from harness.experiments.sweep.sweepdir import FinishedRun, run_status
from harness.run.folder import RunFolder
from harness.run.schema import CONFIG, RECORDING
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

RUNS_DIR = "runs"
LOG_TAIL_FILE = "log_tail.txt"
PAGE_LOG_LINES = 40
#: A Rerun recording up to this size is copied beside the page; a larger one is named by its path only.
MAX_RECORDING_BYTES = 20_000_000
MAX_TIMELINE_STATS = 8
#: Run statuses, one Okabe-Ito colour each (the frame states' colours where they mean the same; sky blue for a
#: late start that then tracked to the end).
STATUS_COLOURS = {"ok": STATE_COLOURS["ok"], "lost": STATE_COLOURS["lost"],
                  "late_init": "#56B4E9", "diverged": INCORRECT_COLOUR, "not_initialised": "#999999"}
#: The metrics a page and the arms table show first (the rest one click away).
KEY_METRICS = ("tracked_fraction", "correct_fraction", "ate_sim3_rmse", "scale_drift_pct_per_100m", "n_losses",
               "init_frame", "runtime_s")


@dataclass(frozen=True)
class RunPage:
    """A run's page: ``href`` relative to the report folder; ``timeline`` its timeline figure (None without
    frames); ``n_losses`` the losses of track it shows."""

    run_id: str
    href: str
    status: str
    timeline: Path | None
    n_losses: int


def run_href(run_id: str) -> str:
    """The page of run ``run_id``, relative to the report folder."""
    return f"{RUNS_DIR}/{slug(run_id)}.html"


def status_badge(status: str) -> Rich:
    """The status as a coloured badge (its colour from :data:`STATUS_COLOURS`; black for the failures)."""
    colour = STATUS_COLOURS.get(status, "#000000")
    dark = " dark" if colour == "#999999" else ""
    return Rich(f"`{status}`", f'<span class="badge{dark}" style="background:{colour}">{html.escape(status)}</span>')


@dataclass
class _Dataset:
    seq: Sequence | None
    reference: Trajectory | None
    kind: str
    note: str = ""


def _open_dataset(dataset: str, group: list[FinishedRun]) -> _Dataset:
    try:
        seq = open_sequence(dataset_source(dataset, group))
    except HarnessError as exc:
        return _Dataset(None, None, "none", f"dataset not readable here: {exc.message}")
    reference, kind = sequence_reference(seq)
    return _Dataset(seq, reference, kind)


def write_run_pages(finished: list[FinishedRun], out_dir: Path, fig_dir: Path, report_title: str,
                    figures: list[Path]) -> dict[str, RunPage]:
    """Write every run's page under ``out_dir/runs/``; its timeline figure goes to ``fig_dir`` (and ``figures``).
    Returns the pages by run id."""
    pages: dict[str, RunPage] = {}
    for dataset, group in runs_by_dataset(finished).items():
        data = _open_dataset(dataset, group)
        for r in group:
            pages[r.record.run_id] = _write_run_page(r, data, out_dir, fig_dir, report_title, figures)
    return pages


def _write_run_page(r: FinishedRun, data: _Dataset, out_dir: Path, fig_dir: Path, report_title: str,
                    figures: list[Path]) -> RunPage:
    run_id, status = r.record.run_id, run_status(r)
    page = out_dir / run_href(run_id)
    assets = page.with_suffix("")
    assets.mkdir(parents=True, exist_ok=True)
    sections = [_metrics_section(r)]
    timeline, n_losses = None, 0
    try:
        frames: FrameTable | None = RunFolder(Path(r.record.run_dir)).frames()
    except HarnessError as exc:
        frames = None
        sections.append(_note_section("Tracking", f"no frames to draw: {exc.message}"))
    if frames is not None and not len(frames):
        frames = None
        sections.append(_note_section("Tracking", "no frames to draw: frames.csv has no frame"))
    if frames is not None:
        timeline = fig_dir / f"timeline_{slug(run_id)}.png"
        sec, n_losses = _figures_section(r, frames, data, assets, timeline, page.parent)
        figures.append(timeline)
        sections += [sec, _thumbs_section(frames, data, assets, page.parent)]
    sections += [_log_section(r, assets), _files_section(r, assets, page.parent)]
    intro = [f"<p>{link('back to the report', '../report.html').html} · {html.escape(report_title)}</p>",
             f"<p>Status {status_badge(status).html} · system {html.escape(r.plan.system)} · dataset "
             f"{html.escape(Path(r.plan.dataset).name)} · repeat {r.plan.repeat} · run <code>{html.escape(run_id)}"
             "</code></p>"]
    reason = r.record.metrics.get("failure")
    if reason:
        intro.append(f'<p class="flag">Why not ok: {html.escape(str(reason))}</p>')
    heading = f"{r.plan.arm_id} · repeat {r.plan.repeat}"
    page.write_text(html_page(heading, intro, sections, title=f"{heading} ({status})"), encoding="utf-8")
    return RunPage(run_id, run_href(run_id), status, timeline, n_losses)


def _note_section(title: str, text: str) -> Section:
    sec = Section(title)
    sec.para(text)
    return sec


def _scalar(value: Any) -> str:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return "–" if value is None else str(value)
    if isinstance(value, (int, float)):
        return fmt(float(value))
    return json.dumps(value)


def _metrics_section(r: FinishedRun) -> Section:
    sec = Section("Status and metrics")
    m = r.record.metrics
    sec.add_table(["status", *KEY_METRICS], [[status_badge(run_status(r)), *(_scalar(m.get(k)) for k in KEY_METRICS)]])
    params = ", ".join(f"{k}={v}" for k, v in sorted(r.record.params.items()))
    sec.para(f"Parameters: {params}. Fractions are of the frames fed; ATE (m) Sim(3)-aligned per tracked segment; "
             "scale drift in % per 100 m.")
    sec.raw_html("<details><summary>Every metric of metrics.json</summary>")
    sec.add_table(["metric", "value"], [[k, _scalar(v)] for k, v in sorted(m.items())])
    sec.raw_html("</details>")
    return sec


def _figures_section(r: FinishedRun, frames: FrameTable, data: _Dataset, assets: Path, timeline: Path,
                     base: Path) -> tuple[Section, int]:
    sec = Section("Trajectory and tracking over time")
    correct = None
    if data.seq is not None:
        try:
            correct = frame_correctness(frames, data.seq)
        except HarnessError as exc:
            log.info("no correctness for %s: %s", r.record.run_id, exc)
    losses = plots.loss_indices(frames)
    traj = assets / "trajectory.png"
    title = f"{r.plan.arm_id} · repeat {r.plan.repeat}"
    note = runplots.run_top_down(frames, data.reference, data.kind, correct, title, traj)
    sec.figure(traj, f"Top-down against {data.kind}: black line the reference (dot its start), blue line the run's "
               "tracked segments each Sim(3)-aligned on its own, green dots correct frames, purple dots tracked "
               "frames off the path, vermillion crosses where the camera was when the run had no pose"
               + (f" ({note})" if note else "") + (f"; {data.note}" if data.note else ""), base)
    plots.timeline(frames, f"{title} · {run_status(r)}", timeline, MAX_TIMELINE_STATS, correct)
    n_correct = int(np.sum(correct)) if correct is not None else None
    sec.figure(timeline, f"Against time from the first frame fed: the state of each frame, its correctness "
               f"({'not known: no reference' if correct is None else f'{n_correct} of {len(frames)} correct'}), "
               "tracked points and the appearance statistics of that frame; dotted vermillion lines at the "
               f"{len(losses)} loss(es) of track, dashed black lines at map resets", base)
    return sec, len(losses)


def _thumbs_section(frames: FrameTable, data: _Dataset, assets: Path, base: Path) -> Section:
    sec = Section("Frames around the losses of track")
    losses = plots.loss_indices(frames)
    if not len(losses):
        sec.para("No loss of track: every frame after the first tracked one has a pose." if frames.valid.any()
                 else "The run never tracked, so there is no loss to show.")  # fmt: skip
        return sec
    if data.seq is None:
        sec.para(f"{len(losses)} loss(es) of track; no thumbnails: {data.note}")
        return sec
    rows = thumbs.loss_thumbnails(frames, losses, data.seq, assets / "frames")
    for k, row in zip(losses, rows):
        t = float(frames.timestamps_s[k] - frames.timestamps_s[0])
        cells = "".join(
            f'<figure><img src="{html.escape(Path(th.path).relative_to(base).as_posix())}" alt="frame {th.position}">'
            f"<figcaption>{th.offset:+d} · {th.time_s:.2f} s · {html.escape(th.state)}</figcaption></figure>"
            for th in row)  # fmt: skip
        sec.raw_html(f"<h3>Loss at {t:.2f} s (frame {int(k)} fed)</h3><div class=\"thumbs\">{cells}</div>")
    sec.para(f"Each thumbnail is a fed frame from the dataset, {thumbs.WIDTH_PX} px wide; its caption: frames from "
             "the first frame without a pose, time from the first frame fed, the state the system reported.")
    if len(losses) > len(rows):
        sec.para(f"{len(losses) - len(rows)} later loss(es) not shown (see the timeline).")
    return sec


def _log_section(r: FinishedRun, assets: Path) -> Section:
    sec = Section(f"Log (last {PAGE_LOG_LINES} lines)")
    log_path, tail = RunFolder(Path(r.record.run_dir)).log_tail(PAGE_LOG_LINES)
    (assets / LOG_TAIL_FILE).write_text(tail + "\n", encoding="utf-8")
    sec.raw_html(f"<pre>{html.escape(tail or '(no log)')}</pre>")
    if log_path is not None:
        sec.para(f"From {log_path.name} of the run folder.")
    return sec


def _files_section(r: FinishedRun, assets: Path, base: Path) -> Section:
    sec = Section("Files and how to rerun")
    folder = RunFolder(Path(r.record.run_dir))
    run_dir, rrd = folder.path, folder.recording_path
    links: list[str] = []
    for src in (folder.config_path, folder.metrics_path, rrd):
        if not src.is_file() or (src == rrd and src.stat().st_size > MAX_RECORDING_BYTES):
            continue
        shutil.copyfile(src, assets / src.name)
        links.append(link(src.name, f"{assets.name}/{src.name}").html)
    links.append(link(LOG_TAIL_FILE, f"{assets.name}/{LOG_TAIL_FILE}").html)
    sec.raw_html("<p>Copies beside this page: " + " · ".join(links) + "</p>")
    rel = f"{RUNS_DIR}/{assets.name}/{CONFIG}"
    sec.raw_html(f"<p>Rerun it (from the report folder): <code>harness run --config {html.escape(rel)}</code></p>")
    if (assets / RECORDING).is_file():
        sec.raw_html(f"<p>Its Rerun recording: <code>rerun {html.escape(f'{RUNS_DIR}/{assets.name}/{RECORDING}')}"
                     "</code></p>")
    elif rrd.is_file():
        sec.para(f"Its Rerun recording ({rrd.stat().st_size / 1e6:.0f} MB, not copied): rerun {rrd}")
    else:
        sec.para("No Rerun recording (the experiment's `rerun: true` writes one per run).")
    sec.para(f"The run folder it was read from: {run_dir}")
    return sec
