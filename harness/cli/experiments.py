"""CLI of the experiments area: ``harness sweep``, ``harness report``, ``harness nightly``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from harness.cli.options import Quiet, Workers, out_option, workers_option
from harness.errors import ExperimentError

if TYPE_CHECKING:
    from harness.experiments.nightly.run import NightlyResult


class RegressionDetected(ExperimentError):
    """`harness nightly` found an arm outside its baseline band (exit code 1, as CI systems expect)."""

    exit_code = 1


class RunsRaised(ExperimentError):
    """Some runs of a sweep raised instead of finishing with a status (exit code 1)."""

    exit_code = 1


def _console():
    from rich.console import Console

    return Console(width=None if sys.stdout.isatty() else 200)


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    app.command("sweep")(sweep)
    app.command("report")(report)
    app.command("nightly")(nightly)


def sweep(
    file: Path = typer.Argument(..., help="Experiment YAML (experiments/*.yaml)."),
    out: Path | None = out_option(None, "Sweep directory (default: $HARNESS_RUNS/sweeps/NAME)."),
    workers: Workers = 1,
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Dask scheduler address tcp://HOST:PORT (instead of local workers)."
    ),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="Skip runs already finished in the directory."),
    retry_failed: bool = typer.Option(
        False, "--retry-failed", help="Redo runs that crashed, timed out, ran out of memory or wrote bad output."
    ),
    quiet: Quiet = False,
) -> None:
    """Run every system x dataset x parameter x repeat of an experiment, skipping finished runs."""
    from harness.cli.progress import ProgressDisplay
    from harness.experiments.config import load_experiment
    from harness.experiments.sweep.run import run_sweep
    from harness.settings import runs_root

    experiment = load_experiment(file)
    out_dir = out or runs_root() / "sweeps" / experiment.name
    with ProgressDisplay(transient=False, enabled=not quiet) as display:
        result = run_sweep(
            experiment, out_dir, workers=workers, scheduler=scheduler, resume=resume, retry_failed=retry_failed,
            progress=display.callback, base_dir=file.resolve().parent,
        )
    counts = ", ".join(f"{s} {n}" for s, n in sorted(result.counts.items())) or "none"
    console = _console()
    console.print(
        f"sweep {experiment.name}: {result.planned} planned, {result.skipped} already finished, "
        f"{result.executed} run ({counts}) -> {result.sweep_dir}",
        highlight=False,
    )
    for key, message in result.errors:
        console.print(f"[red]run {key} raised:[/red] {message}", highlight=False)
    if result.errors:
        raise RunsRaised(f"{len(result.errors)} run(s) raised instead of finishing", file=result.sweep_dir)


def report(
    sweep_dir: Path = typer.Argument(..., help="A sweep directory written by `harness sweep`."),
    out: Path | None = out_option(None, "Report directory (default: SWEEP_DIR/report)."),
) -> None:
    """Write report.html and report.md (summary, verdicts, arms, comparisons, figures) and one page per run."""
    from harness.experiments.report.build import write_report

    result = write_report(sweep_dir, out or sweep_dir / "report")
    typer.echo(f"report: {result.html} ({result.n_runs} runs, {result.n_figures} figures, a page per run under "
               f"runs/), {result.markdown} and {result.verdicts}; {result.folder_bytes / 1e6:.1f} MB written in "
               f"{result.write_s:.1f} s")


def nightly(
    file: Path = typer.Argument(..., help="Regression suite (e.g. experiments/nightly.yaml)."),
    baseline: str = typer.Option(..., "--baseline", help="Baseline name in the results database."),
    update_baseline: bool = typer.Option(
        False, "--update-baseline", help="Save this night's runs as the baseline (after comparing with the old one)."
    ),
    root: Path | None = typer.Option(
        None, "--root", help="Nightly root holding runs.sqlite and one sweep per night "
        "(default: $HARNESS_RUNS/nightly/NAME)."
    ),
    junit: Path | None = typer.Option(None, "--junit", help="Write JUnit XML here for CI systems."),
    workers: int = workers_option("Local worker processes."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Dask scheduler address tcp://HOST:PORT."),
    report: bool = typer.Option(True, "--report/--no-report", help="Write the night's report (ROOT/NIGHT/report/)."),
    history: bool = typer.Option(
        True, "--history/--no-history", help="Write the history page of every night (ROOT/history/index.html)."
    ),
    quiet: Quiet = False,
) -> None:
    """Run a regression suite and compare it with a stored baseline; exit code 1 on a regression. Writes the
    night's report and the history page of every night."""
    from harness.cli.progress import ProgressDisplay
    from harness.experiments.nightly.run import run_nightly

    with ProgressDisplay(transient=False, enabled=not quiet) as display:
        result = run_nightly(
            file, baseline, root=root, update_baseline=update_baseline, workers=workers, scheduler=scheduler,
            junit_path=junit, progress=display.callback, report=report, history=history,
        )
    _print_nightly(result)
    if result.regressed and not update_baseline:
        n = result.count("regressed") + result.count("missing")
        raise RegressionDetected(
            f"{n} arm metric(s) regressed against baseline '{baseline}' on a majority of their scenes"
            + (f", {len(result.errors)} run(s) raised" if result.errors else ""),
            file=result.junit_path or result.sweep_dir,
        )


def _print_nightly(result: NightlyResult) -> None:
    from rich.table import Table

    console = _console()
    if result.compared:
        table = Table(title=f"nightly {result.experiment} vs baseline '{result.baseline}', scene by scene")
        for col in ("arm", "scene", "metric", "better", "baseline", "band", "now", "n", "verdict"):
            table.add_column(col, justify="right" if col in ("baseline", "band", "now", "n") else "left")
        colour = {"pass": "green", "regressed": "red", "missing": "red", "improved": "cyan", "new": "yellow"}
        for c in result.checks:
            table.add_row(
                c.arm_id, c.scene, c.metric, c.direction, f"{c.baseline_median:.4g}", f"[{c.low:.4g}, {c.high:.4g}]",
                f"{c.current_median:.4g}", f"{c.n_current}/{c.n_baseline}",
                f"[{colour.get(c.verdict, 'white')}]{c.verdict}[/]",
            )
        console.print(table)
        over = Table(title="verdict over scenes (regressed: a strict majority of the scenes worse)")
        for col in ("arm", "metric", "scenes", "verdict"):
            over.add_column(col)
        for v in result.verdicts:
            over.add_row(v.arm_id, v.metric, v.summary(), f"[{colour.get(v.verdict, 'white')}]{v.verdict}[/]")
        console.print(over)
        console.print(
            f"{result.count('pass')} pass, {result.count('regressed') + result.count('missing')} regressed, "
            f"{result.count('improved')} improved, {result.count('new')} new; "
            f"versions now {result.current_versions}, baseline {result.baseline_versions}",
            highlight=False,
        )
    for key, message in result.errors:
        console.print(f"[red]run {key} raised:[/red] {message}", highlight=False)
    if result.baseline_updated:
        console.print(f"baseline '{result.baseline}' saved in {result.database}", highlight=False)
    if result.junit_path:
        console.print(f"JUnit XML: {result.junit_path}", highlight=False)
    console.print(f"runs: {result.sweep_dir}", highlight=False)
    if result.report_path:
        console.print(f"report: {result.report_path}", highlight=False)
    if result.history_path:
        console.print(f"history: {result.history_path}", highlight=False)
