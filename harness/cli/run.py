"""CLI: `harness run`, `harness results` and `harness params`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from harness.cli.options import (
    Wide,
    backend_option,
    dataset_option,
    json_option,
    options_named,
    out_option,
    set_option,
    system_option,
    timeout_option,
)

# (metric, header) of the run/results table; it fits a 100-column terminal. --wide adds WIDE_COLUMNS.
SUMMARY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("status", "status"), ("tracked_fraction", "tracked"), ("correct_fraction", "correct"), ("ate_sim3_rmse", "ATE m"),
    ("n_losses", "losses"), ("runtime_s", "time s"),
)  # fmt: skip
WIDE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("ate_coverage", "cover"), ("init_frame", "init frame"), ("scale_drift_pct_per_100m", "drift %/100m"),
    ("ms_per_frame_median", "ms/frame"), ("peak_rss_mb", "rss MiB"), ("cpu_s", "cpu s"),
)  # fmt: skip


#: The mark after the status of a run on a placeholder calibration, and the note under the table that explains it.
#: One character, so that the table keeps its columns in 100 of them.
PLACEHOLDER_MARK = "*"
PLACEHOLDER_NOTE = ("* placeholder calibration: the dataset has none, so fx = fy = image width, centred, was guessed, "
                    "and the run's numbers are not a result. Rerun with --calibration FILE.")


def _on_placeholder(record: Any) -> bool:
    return record.metrics.get("calibration") == "placeholder"


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def run(
    system: str | None = system_option(None, "System name (see `harness systems`)."),
    dataset: str | None = dataset_option(None, "Catalog name or dataset directory."),
    sets: list[str] = set_option("System parameter key=value (input.KEY=... for the input)."),
    params_file: Path | None = typer.Option(None, "--params", help="YAML/JSON file of system parameters."),
    config: Path | None = typer.Option(None, "--config", help="Rerun a run's config.yaml (or a RunSpec YAML)."),
    backend: str | None = backend_option(None, "local or docker (default: the system's first backend, docker for "
                                          "the four classic systems)."),
    timeout: float | None = timeout_option(None, "Wall-clock limit of the system, seconds."),
    memory_mb: int | None = typer.Option(None, "--memory-mb", help="Memory limit of the system, MiB."),
    repeat: int = typer.Option(1, "--repeat", "-n", min=1, help="Run N times (repeat indices 0..N-1)."),
    out: Path | None = out_option(None, "Output root (default $HARNESS_RUNS or ./runs)."),
    inputs: list[str] = typer.Option(
        [], "--input", help="NAME=PATH: a file the system declares as an input, made absolute, over the parameter "
        "NAME from --config, --params or --set (repeatable; `harness params SYSTEM` marks its inputs)."
    ),
    calibration: Path | None = typer.Option(
        None, "--calibration", help="Calibration YAML (docs/datasets.md) used instead of the dataset's own, for any "
        "dataset (short for --set input.calibration=FILE)."
    ),
    rerun: bool = typer.Option(False, "--rerun", help="Write recording.rrd (Rerun) into the run directory."),
    no_appearance: bool = typer.Option(False, "--no-appearance", help="Skip the appearance statistics join."),
    as_json: bool = json_option("Print metrics.json and the run directory as JSON."),
    wide: Wide = False,
) -> None:
    """Run a system on a dataset: run directory, metrics and a row in runs.sqlite."""
    import json

    from harness.cli.progress import ProgressDisplay
    from harness.run.api import execute_run
    from harness.run.spec import parse_input_items, resolve_run_spec, with_inputs

    with options_named({"timeout_s": "--timeout", "memory_limit_mb": "--memory-mb"}):
        spec = resolve_run_spec(
            config=config, params_file=params_file, sets=sets, system=system or None, dataset=dataset or None,
            backend=backend, timeout_s=timeout, memory_limit_mb=memory_mb, out_root=out, rerun=rerun,
            appearance=not no_appearance, calibration=calibration,
        )
    spec = with_inputs(spec, parse_input_items(inputs))
    with ProgressDisplay() as display:
        records = [execute_run(spec.model_copy(update={"repeat": i}), progress=display) for i in range(repeat)]
    if as_json:
        payload = [{"run_dir": str(r.run_dir), "metrics": r.metrics} for r in records]
        typer.echo(json.dumps(payload[0] if len(payload) == 1 else payload, indent=2))
    else:
        _summary(records, wide=wide, show_dir=True)


def results(
    system: str | None = system_option(None, "Only this system."),
    dataset: str | None = dataset_option(None, "Only this dataset."),
    status: str | None = typer.Option(None, "--status", help="Only this status."),
    out: Path | None = out_option(None, "Output root holding runs.sqlite."),
    as_json: bool = json_option("JSON records."),
    as_csv: bool = typer.Option(False, "--csv", help="CSV with one column per metric."),
    wide: Wide = False,
    rebuild: bool = typer.Option(
        False, "--rebuild", help="Re-insert every run directory under --out missing from runs.sqlite (a corrupt "
        "store is moved aside and built again)."
    ),
) -> None:
    """Query the results store (runs.sqlite under the output root); a read-only store is opened read-only."""
    import json

    from harness.errors import ExperimentError
    from harness.run.store import STORE_NAME, ResultsStore, records_csv
    from harness.settings import runs_root

    root = (out or runs_root()).expanduser()
    if rebuild:
        _rebuild(root)
        return
    if not (root / STORE_NAME).is_file():
        raise ExperimentError("no results store", file=root / STORE_NAME,
                              hint="run `harness run` first or pass --out")
    with ResultsStore(root / STORE_NAME, readonly=None, check=True) as store:
        system = _check_filter(store, "system", system, "--system")
        status = _check_filter(store, "status", status, "--status")
        rows = store.query(system=system, dataset=dataset, status=status)
    if as_json:
        typer.echo(json.dumps([r.model_dump(mode="json") for r in rows], indent=2))
    elif as_csv:
        typer.echo(records_csv(rows), nl=False)
    else:
        _summary(rows, title=f"{len(rows)} runs in {root / STORE_NAME}", wide=wide)


def params_cmd(system: str = system_option(..., "System name.")) -> None:
    """List a system's parameters with their defaults and meaning (for --set / --params; its declared inputs for
    --input)."""
    from rich.console import Console
    from rich.table import Table

    from harness.run.systems import canonical_system, get_runner

    system = canonical_system(system, field="--system")
    runner = get_runner(system)
    table = Table(title=f"{system} parameters")
    for col in ("name", "default", "description"):
        table.add_column(col, overflow="fold")
    for name, field in runner.Params.model_fields.items():
        declared = f"Input: --input {name}=PATH. " if name in runner.declaration.inputs else ""
        table.add_row(name, _fmt(field.default), declared + (field.description or ""))
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    app.command("run")(run)
    app.command("results")(results)
    app.command("params")(params_cmd)


def _check_filter(store: Any, column: str, value: str | None, option: str) -> str | None:
    """``value`` as stored (systems case-insensitively); a value that is neither a known name nor stored raises
    ConfigError listing the valid values."""
    if value is None:
        return None
    from harness.errors import ConfigError, closest

    stored = store.distinct(column)
    if column == "status":
        from harness.run.contract import RunStatus

        valid = [s.value for s in RunStatus]
    else:
        from harness.run.systems import system_names

        valid = sorted(set(system_names()) | set(stored))
    if value in valid:
        return value
    by_lower = {v.lower(): v for v in valid}
    if value.lower() in by_lower:
        return by_lower[value.lower()]
    raise ConfigError(f"unknown {column} '{value}'", field=option, expected="one of: " + ", ".join(valid),
                      hint=closest(value, valid) or None)  # fmt: skip


def _rebuild(root: Path) -> None:
    from harness.run.safety import rebuild_store

    result = rebuild_store(root)
    if result.moved_aside:
        typer.echo(f"the corrupt store was moved to {result.moved_aside}")
    typer.echo(f"{result.store}: {len(result.added)} run(s) added, {result.present} already stored, "
               f"{len(result.skipped)} unreadable run directory(ies) skipped, {len(result.reclaimed)} unfinished run "
               f"folder(s) of killed runs removed")  # fmt: skip
    for run_dir, reason in result.skipped:
        typer.echo(f"  skipped {run_dir}: {reason}")
    for path in result.reclaimed:
        typer.echo(f"  removed {path}")


def short_run_id(run_id: str) -> str:
    """``<key prefix>-r<repeat>-<random>``: the run id without its time stamp (unique enough for a table)."""
    parts = run_id.split("-", 1)
    return parts[1] if len(parts) == 2 and parts[0][:8].isdigit() else run_id


def _summary(records: list[Any], title: str | None = None, wide: bool = False, show_dir: bool = False) -> None:
    """The run/results table: fits a 100-column pipe and any terminal without cutting the run, system, dataset or
    status (``wide`` adds the full id and more metrics)."""
    from rich.markup import escape

    from harness.cli.tables import Col, print_table, table_console

    columns = SUMMARY_COLUMNS + (WIDE_COLUMNS if wide else ())
    cols = [Col("run", key=True), Col("system", key=True), Col("dataset", key=True)]
    cols += [Col(header, key=c == "status", justify="left" if c == "status" else "right") for c, header in columns]
    rows = []
    for r in records:
        warn = ("lost", "late_init", "not_initialised", "diverged")
        colour = "green" if r.status == "ok" else "yellow" if r.status in warn else "red"
        cells = [_fmt(r.metrics.get(c)) for c, _ in columns]
        cells[0] = f"[{colour}]{r.status}[/{colour}]" + (PLACEHOLDER_MARK if _on_placeholder(r) else "")
        rows.append([r.run_id if wide else short_run_id(r.run_id), escape(r.system), escape(r.dataset), *cells])
    console = table_console(220 if wide else 100)
    print_table(console, cols, rows, title=title)
    if any(_on_placeholder(r) for r in records):
        console.print(PLACEHOLDER_NOTE, highlight=False, soft_wrap=True)
    if show_dir and len(records) == 1:
        console.print(f"run directory: {records[0].run_dir}", highlight=False, soft_wrap=True)

