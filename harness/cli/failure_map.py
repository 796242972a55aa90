"""``harness failure-map``: thin command over :func:`harness.experiments.failure_map.run.run_failure_map`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from harness.cli.options import (
    Fps,
    Size,
    Workers,
    backend_option,
    frames_option,
    out_option,
    quiet_option,
    seed_option,
    set_option,
    system_option,
    timeout_option,
)

if TYPE_CHECKING:
    from harness.experiments.failure_map.run import FailureMapResult


def _floats(text: str, option: str) -> list[float]:
    from harness.errors import ConfigError

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values:
        raise ConfigError(f"'{text}' is not a comma-separated list of numbers", field=option, expected="e.g. 0,0.5,1")
    return values


def _compare(text: str) -> dict[str, object]:
    from harness.errors import ConfigError
    from harness.run.spec import parse_sets

    name, _, values = text.partition("=")
    if not name.strip() or len([v for v in values.split(",") if v.strip()]) != 2:
        raise ConfigError(f"'{text}' is not PARAM=A,B", field="--compare", expected="e.g. n_features=1000,3000")
    return parse_sets([f"{name}=[{values}]"])[0]


def _settings(items: list[str]) -> dict[str, object]:
    from harness.errors import ConfigError
    from harness.run.spec import parse_sets

    params, inputs = parse_sets(items)
    if inputs:
        raise ConfigError(f"input options are not settable here: {sorted(inputs)}", field="--set",
                          expected="system parameters, e.g. --set idle_ratio=1")  # fmt: skip
    return params


def failure_map(
    system: list[str] = system_option(..., "System to map (repeatable)."),
    out: Path | None = out_option(None, "Output and sweep directory (default: $HARNESS_RUNS/failure_map/PRESET)."),
    preset: str = typer.Option("forest", "--preset", help="Synthetic preset giving everything but lighting and wind."),
    lighting: str = typer.Option("0,0.25,0.5,0.75,1", "--lighting", help="Lighting-change values, comma-separated."),
    wind: str = typer.Option("0,0.5,1", "--wind", help="Wind values, comma-separated."),
    repeats: int = typer.Option(3, "--repeats", "-r", help="Runs of every system on every sequence."),
    frames: int | None = frames_option("Frames per sequence [300]."),
    size: Size = None,
    fps: Fps = None,
    seed: int = seed_option(0, "World seed (the same scene at every grid point)."),
    backend: str = backend_option("auto", "auto | local | docker.", short=False),
    workers: Workers = 1,
    dask: str | None = typer.Option(None, "--dask", help="Dask scheduler address tcp://HOST:PORT (instead of -j)."),
    horizon: int = typer.Option(5, "--horizon", help="Loss model: a loss within this many frames."),
    window: int = typer.Option(5, "--window", help="Loss model: statistics averaged over frames t-window..t."),
    bootstrap: int = typer.Option(1000, "--bootstrap", help="Loss model: cluster-bootstrap resamples over runs."),
    timeout: float = timeout_option(600.0, "Wall-clock limit of one run, seconds."),
    compare: str | None = typer.Option(None, "--compare", help="PARAM=A,B: run every cell at both values of one "
                                       "system parameter and test B against A, e.g. n_features=1000,3000."),
    param: list[str] = set_option("System parameter common to every run, KEY=VALUE (repeatable)."),
    quiet: bool = quiet_option("No progress bars."),
) -> None:
    """Map tracked fraction over the synthetic forest's lighting and wind, and rank the appearance statistics by
    how well they predict the next loss of track."""
    from harness.cli.experiments import RunsRaised
    from harness.cli.progress import ProgressDisplay
    from harness.cli.synth import _parse_size
    from harness.experiments.failure_map.run import default_out_dir, parse_config, run_failure_map

    config = parse_config({
        "systems": system, "preset": preset, "lighting": _floats(lighting, "--lighting"),
        "wind": _floats(wind, "--wind"), "repeats": repeats, "frames": frames,
        "size": _parse_size(size) if size else None, "fps": fps, "seed": seed, "backend": backend,
        "horizon": horizon, "window": window, "bootstrap": bootstrap, "timeout_s": timeout,
        "compare": _compare(compare) if compare else {}, "params": _settings(param),
    }, source="harness failure-map")
    out_dir = out or default_out_dir(preset)
    with ProgressDisplay(enabled=not quiet) as display:  # one live display: stages, then the runs
        result = run_failure_map(config, out_dir, workers=workers, scheduler=dask, progress=display.callback)
    _print(result)
    if result.sweep.errors:
        raise RunsRaised(f"{len(result.sweep.errors)} run(s) raised instead of finishing", file=result.out_dir)


def _print(result: FailureMapResult) -> None:
    from rich.table import Table

    from harness.cli.experiments import _console

    console = _console()
    table = Table(title="median tracked fraction")
    for col in ("arm", "lighting", "wind", "runs", "tracked"):
        table.add_column(col, justify="left" if col == "arm" else "right")
    for c in result.cells:
        med = "–" if c.median is None else f"{c.median:.3f}"
        table.add_row(c.arm, f"{c.lighting:g}", f"{c.wind:g}", f"{len(c.tracked)}/{c.n_planned}", med)
    console.print(table)
    for system, model in result.loss_models.items():
        if "effects" not in model:
            console.print(f"{system}: no loss model ({model.get('error')})", highlight=False)
            continue
        ranked = ", ".join(f"{e['statistic']} {e['coef']:+.2f} [{e['ci_low']:+.2f}, {e['ci_high']:+.2f}]"
                           for e in model["effects"])  # fmt: skip
        console.print(f"{system} loss model ({model['n_events']} losses, {model['n_runs']} runs): {ranked}",
                      highlight=False)  # fmt: skip
    from harness.experiments.failure_map.loss_summary import across_arms

    for statement in across_arms(result.loss_models):
        console.print(statement, highlight=False)
    for cmp in result.comparisons:
        v = cmp.verdict
        console.print(f"{v.system} lighting {cmp.lighting:g} wind {cmp.wind:g}: {v.param}={v.value_a} ok "
                      f"{v.ok_a}/{v.n_a}, {v.param}={v.value_b} ok {v.ok_b}/{v.n_b}; Fisher p {v.fisher_p:.3g} (Holm "
                      f"{v.fisher_p_holm:.3g}), Mann-Whitney p {v.mannwhitney_p:.3g} (Holm {v.mannwhitney_p_holm:.3g})"
                      f"{' (shown)' if cmp.holds else ''}",
                      highlight=False)  # fmt: skip
    if result.comparisons:
        console.print(f"found preset: {result.found_preset}" if result.found_preset else
                      "no grid point shows a significant difference", highlight=False)  # fmt: skip
    s = result.sweep
    for key, message in s.errors:
        console.print(f"[red]run {key} raised:[/red] {message}", highlight=False)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(s.counts.items())) or "none"
    console.print(f"failure map: {s.planned} planned, {s.skipped} already finished, {s.executed} run ({counts})",
                  highlight=False)  # fmt: skip
    console.print(f"report: {result.html} and {result.markdown}; grid {result.json_path}; "
                  f"loss model {result.loss_model_path}", highlight=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add this area's command to the root app."""
    app.command("failure-map")(failure_map)
