"""``harness failure-map``: thin command over :func:`harness.experiments.failure_map.run.run_failure_map`.

Its options that set a field of :class:`harness.experiments.failure_map.grid.FailureMapConfig` are generated from
that field (help and default), so the command is built on first use (:func:`command`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from harness.cli.options import Size, Workers, field_option, out_option, quiet_option, set_option, with_options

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


#: Option -> the FailureMapConfig field it sets, for the options generated from the field (help and default).
FIELDS = {
    "preset": "preset", "repeats": "repeats", "frames": "frames", "fps": "fps", "seed": "seed", "backend": "backend",
    "horizon": "horizon", "window": "window", "bootstrap": "bootstrap", "timeout": "timeout_s",
}  # fmt: skip


def command() -> Callable[..., None]:
    """The ``failure-map`` command function, its options generated from FailureMapConfig's fields."""
    from harness.experiments.failure_map.grid import FailureMapConfig as Config

    def listed(name: str) -> tuple[Any, Any]:  # a list of numbers as one comma-separated value
        default = ",".join(f"{v:g}" for v in Config.model_fields[name].default)
        return field_option(Config, name, default=default, annotation=str, unset="")

    options: dict[str, tuple[Any, Any]] = {
        "system": field_option(Config, "systems", "--system", "-s", default=..., annotation=list[str]),
        "out": (Path | None, out_option(None, "Output and sweep directory (default: "
                                              "$HARNESS_RUNS/failure_map/PRESET).")),
        "lighting": listed("lighting"),
        "wind": listed("wind"),
        "size": (Size, None),
        **{name: field_option(Config, path, "--" + name, *(("-r",) if name == "repeats" else ()))
           for name, path in FIELDS.items()},
        "workers": (Workers, 1),
        "dask": (str | None, typer.Option(None, "--dask", help="Dask scheduler address tcp://HOST:PORT (instead of "
                                          "-j).")),
        "compare": (str | None, typer.Option(None, "--compare", help="PARAM=A,B: run every cell at both values of "
                                             "one system parameter and test B against A, e.g. n_features=1000,3000.")),
        "param": (list[str], set_option("System parameter common to every run, KEY=VALUE (repeatable).")),
        "quiet": (bool, quiet_option("No progress bars.")),
    }
    return with_options(options)(failure_map)


def failure_map(**values: Any) -> None:
    """Map tracked fraction over the synthetic forest's lighting and wind, and rank the appearance statistics by
    how well they predict the next loss of track."""
    from harness.cli.experiments import RunsRaised
    from harness.cli.progress import ProgressDisplay
    from harness.cli.synth import _parse_size
    from harness.experiments.failure_map.run import default_out_dir, parse_config, run_failure_map

    size, compare = values["size"], values["compare"]
    config = parse_config({
        **{path: values[name] for name, path in FIELDS.items()}, "systems": values["system"],
        "lighting": _floats(values["lighting"], "--lighting"), "wind": _floats(values["wind"], "--wind"),
        "size": _parse_size(size) if size else None, "compare": _compare(compare) if compare else {},
        "params": _settings(values["param"]),
    }, source="harness failure-map")
    out_dir = values["out"] or default_out_dir(values["preset"])
    with ProgressDisplay(enabled=not values["quiet"]) as display:  # one live display: stages, then the runs
        result = run_failure_map(config, out_dir, workers=values["workers"], scheduler=values["dask"],
                                 progress=display.callback)  # fmt: skip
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

