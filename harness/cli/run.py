"""CLI: `harness run`, `harness results`, `harness params` and `harness vocab build|default`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

# (metric, header) of the run/results table; it fits a 100-column terminal. --wide adds WIDE_COLUMNS.
SUMMARY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("status", "status"), ("tracked_fraction", "tracked"), ("ate_sim3_rmse", "ATE m"), ("ate_coverage", "cover"),
    ("n_losses", "losses"), ("runtime_s", "time s"),
)  # fmt: skip
WIDE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("init_frame", "init frame"), ("scale_drift_pct_per_100m", "drift %/100m"),
    ("ms_per_frame_median", "ms/frame"), ("peak_rss_mb", "rss MiB"),
)  # fmt: skip


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def parse_sets(items: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``key=value`` items -> (system params, input options); ``input.KEY=...`` goes to the input options. Values
    are parsed as YAML scalars (``3000`` int, ``1.2`` float, ``true`` bool, ``[320,240]`` list)."""
    import yaml

    from harness.errors import ConfigError

    params: dict[str, Any] = {}
    inputs: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"'{item}' is not key=value", field="--set", expected="e.g. --set n_features=3000")
        key, raw = item.split("=", 1)
        try:
            value = yaml.safe_load(raw) if raw.strip() else None
        except yaml.YAMLError:
            value = raw
        key = key.strip()
        if key.startswith("input."):
            inputs[key[len("input.") :]] = value
        else:
            params[key] = value
    return params, inputs


def _load_mapping(path: Path, what: str) -> dict[str, Any]:
    import yaml

    from harness.errors import ConfigError

    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{what} file not found", file=path) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"not valid YAML/JSON{where}: {getattr(exc, 'problem', None) or exc}", file=path) from None
    if not isinstance(data, dict):
        raise ConfigError("expected a mapping", file=path)
    return data


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""

    @app.command("run")
    def run(
        system: str = typer.Option(None, "--system", "-s", help="System name (see `harness systems`)."),
        dataset: str = typer.Option(None, "--dataset", "-d", help="Catalog name or dataset directory."),
        sets: list[str] = typer.Option([], "--set", help="System parameter key=value (input.KEY=... for the input)."),
        params_file: Path | None = typer.Option(None, "--params", help="YAML/JSON file of system parameters."),
        config: Path | None = typer.Option(None, "--config", help="Rerun a run's config.yaml (or a RunSpec YAML)."),
        backend: str = typer.Option(None, "--backend", "-b", help="local or docker (default: the system's first backend, docker for the four classic systems)."),
        timeout: float = typer.Option(None, "--timeout", help="Wall-clock limit of the system, seconds."),
        memory_mb: int = typer.Option(None, "--memory-mb", help="Memory limit of the system, MiB."),
        repeat: int = typer.Option(1, "--repeat", "-n", min=1, help="Run N times (repeat indices 0..N-1)."),
        out: Path | None = typer.Option(None, "--out", "-o", help="Output root (default $HARNESS_RUNS or ./runs)."),
        vocab: Path | None = typer.Option(None, "--vocab", help="ORB vocabulary (e.g. the official ORBvoc.txt)."),
        rerun: bool = typer.Option(False, "--rerun", help="Write recording.rrd (Rerun) into the run directory."),
        no_appearance: bool = typer.Option(False, "--no-appearance", help="Skip the appearance statistics join."),
        as_json: bool = typer.Option(False, "--json", help="Print metrics.json and the run directory as JSON."),
        wide: bool = typer.Option(False, "--wide", help="Every column: full run id, init frame, drift, ms/frame, RSS."),
    ) -> None:
        """Run a system on a dataset: run directory, metrics and a row in runs.sqlite."""
        import json

        from rich.console import Console

        from harness.errors import ConfigError
        from harness.run.api import RunSpec

        base: dict[str, Any] = {}
        if config is not None:
            base = _run_config_spec(config)
        if system:
            base["system"] = system
        if dataset:
            base["dataset"] = dataset
        missing = [k for k in ("system", "dataset") if not base.get(k)]
        if missing and config is not None:
            raise ConfigError(f"the run config names no {' and no '.join(missing)}", file=config, field=missing[0],
                              hint=f"add it to the file or pass --{missing[0]}")  # fmt: skip
        if missing:
            raise ConfigError("--system and --dataset are required (or --config)", field="--" + missing[0])
        from harness.run.names import canonical_system

        base["system"] = canonical_system(str(base["system"]), field="--system" if system else "system")
        params = dict(base.get("params", {}))
        if params_file is not None:
            params.update(_load_mapping(params_file, "params"))
        set_params, set_inputs = parse_sets(sets)
        params.update(set_params)
        base["params"] = params
        base["input"] = {**base.get("input", {}), **set_inputs}
        for key, value in (("backend", backend), ("timeout_s", timeout), ("memory_limit_mb", memory_mb),
                           ("out_root", out), ("vocab", vocab)):  # fmt: skip
            if value is not None:
                base[key] = value
        if rerun:
            base["rerun"] = True
        if no_appearance:
            base["appearance"] = False
        console = Console(stderr=True)
        from runners.registry import get_runner

        from harness.errors import RunnerError

        runner = get_runner(str(base["system"]))
        base.setdefault("backend", runner.backends[0])  # the system's own first choice (docker for the classics)
        specs = [RunSpec.from_dict({**base, "repeat": i}, source=config) for i in range(repeat)]
        runner.parse_params(specs[0].params)  # refuse bad parameters and backends before any slow work
        reason = runner.unavailable_reason(specs[0].backend)
        if reason:
            raise RunnerError(reason, field="backend")
        from harness.run.safety import preflight

        preflight(specs[0].out_root)  # a read-only or full output root, or a corrupt store: before any slow work
        _warm_up(specs[0], console)
        records = [_run_with_bar(spec, console) for spec in specs]
        if as_json:
            payload = [{"run_dir": str(r.run_dir), "metrics": r.metrics} for r in records]
            typer.echo(json.dumps(payload[0] if len(payload) == 1 else payload, indent=2))
        else:
            _summary(records, wide=wide, show_dir=True)

    @app.command("results")
    def results(
        system: str | None = typer.Option(None, "--system", "-s", help="Only this system."),
        dataset: str | None = typer.Option(None, "--dataset", "-d", help="Only this dataset."),
        status: str | None = typer.Option(None, "--status", help="Only this status."),
        out: Path | None = typer.Option(None, "--out", "-o", help="Output root holding runs.sqlite."),
        as_json: bool = typer.Option(False, "--json", help="JSON records."),
        as_csv: bool = typer.Option(False, "--csv", help="CSV with one column per metric."),
        wide: bool = typer.Option(False, "--wide", help="Every column: full run id, init frame, drift, ms/frame, RSS."),
        rebuild: bool = typer.Option(
            False, "--rebuild", help="Re-insert every run directory under --out missing from runs.sqlite (a corrupt "
            "store is moved aside and built again)."
        ),
    ) -> None:
        """Query the results store (runs.sqlite under the output root); a read-only store is opened read-only."""
        import json

        from harness.errors import ExperimentError
        from harness.run.store import STORE_NAME, ResultsStore
        from harness.settings import runs_root

        root = (out or runs_root()).expanduser()
        if rebuild:
            _rebuild(root)
            return
        if not (root / STORE_NAME).is_file():
            raise ExperimentError("no results store", file=root / STORE_NAME, hint="run `harness run` first or pass --out")
        with ResultsStore(root / STORE_NAME, readonly=None, check=True) as store:
            system = _check_filter(store, "system", system, "--system")
            status = _check_filter(store, "status", status, "--status")
            rows = store.query(system=system, dataset=dataset, status=status)
        if as_json:
            typer.echo(json.dumps([r.model_dump(mode="json") for r in rows], indent=2))
        elif as_csv:
            typer.echo(_csv(rows), nl=False)
        else:
            _summary(rows, title=f"{len(rows)} runs in {root / STORE_NAME}", wide=wide)

    @app.command("params")
    def params_cmd(system: str = typer.Option(..., "--system", "-s", help="System name.")) -> None:
        """List a system's parameters with their defaults and meaning (for --set / --params)."""
        from rich.console import Console
        from rich.table import Table

        from runners.registry import get_runner

        from harness.run.names import canonical_system

        system = canonical_system(system, field="--system")
        runner = get_runner(system)
        table = Table(title=f"{system} parameters")
        for col in ("name", "default", "description"):
            table.add_column(col, overflow="fold")
        for name, field in runner.Params.model_fields.items():
            table.add_row(name, _fmt(field.default), field.description or "")
        Console().print(table)

    vocab_app = typer.Typer(help="ORB vocabularies (DBoW2 text) for ORB-SLAM.", no_args_is_help=True)
    app.add_typer(vocab_app, name="vocab")

    @vocab_app.command("build")
    def vocab_build(
        images: list[str] = typer.Option(..., "--images", help="Image files, directories, datasets (repeatable)."),
        k: int = typer.Option(10, "--k", help="Branching factor."),
        levels: int = typer.Option(5, "--levels", help="Depth L (ORB-SLAM needs L >= 5)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output vocabulary file (.txt)."),
        max_images: int = typer.Option(300, "--max-images", help="Sub-sample to at most this many images."),
        features: int = typer.Option(1000, "--features", help="ORB features per training image."),
    ) -> None:
        """Train a DBoW2 text vocabulary on ORB descriptors (hierarchical k-means, Hamming distance)."""
        from rich.console import Console

        from harness.vocab import build_vocabulary

        console = Console(stderr=True)
        with _StageBar(console) as bar:
            result = build_vocabulary(images, k=k, levels=levels, out=out, max_images=max_images,
                                      n_features=features, progress=bar.update)  # fmt: skip
        typer.echo(
            f"wrote {result.path}: k={result.k} L={result.levels}, {result.n_words} words ({result.n_nodes} nodes) "
            f"from {result.n_descriptors} descriptors of {result.n_images} images; sha256 {result.sha256}"
        )

    @vocab_app.command("default")
    def vocab_default() -> None:
        """Print the default vocabulary's path and sha256, building it on first use."""
        from rich.console import Console

        from harness.vocab import default_vocabulary, vocabulary_info

        with _StageBar(Console(stderr=True)) as bar:
            path = default_vocabulary(progress=bar.update)
        info = vocabulary_info(path)
        typer.echo(f"{info['path']} k={info['k']} L={info['levels']} sha256 {info['sha256']}")


def _run_config_spec(path: Path) -> dict[str, Any]:
    """The RunSpec mapping of a ``--config`` file: a run directory's config.yaml (its ``spec``) or a RunSpec YAML.
    Any other mapping is refused naming what it is not."""
    from harness.errors import ConfigError
    from harness.run.api import RunSpec

    data = _load_mapping(path, "config")
    if "spec" in data:
        spec = data["spec"]
        if not isinstance(spec, dict):
            raise ConfigError("'spec' is not a mapping", file=path, field="spec", expected="a RunSpec mapping")
        base = dict(spec)
    else:
        known = set(RunSpec.model_fields)
        if not known & set(data):
            from harness.errors import closest

            keys = ", ".join(sorted(map(str, data))[:8])
            near = next((closest(str(k), known) for k in data if closest(str(k), known)), "")
            raise ConfigError(
                f"not a run config: it has none of the RunSpec keys (it has {keys})", file=path,
                expected="a run directory's config.yaml or a mapping with system, dataset, params, ...",
                hint=near or "see `harness run --help`",
            )  # fmt: skip
        base = dict(data)
    unknown = [str(k) for k in base if k not in RunSpec.model_fields]
    if unknown:
        from harness.errors import closest

        raise ConfigError("unknown key", file=path, field=("spec." if "spec" in data else "") + unknown[0],
                          hint=closest(unknown[0], RunSpec.model_fields) or "valid keys: " + ", ".join(RunSpec.model_fields))  # fmt: skip
    base.pop("repeat", None)
    return base


def _check_filter(store: Any, column: str, value: str | None, option: str) -> str | None:
    """``value`` as stored (systems case-insensitively); a value that is neither a known name nor stored raises
    ConfigError listing the valid values."""
    if value is None:
        return None
    from harness.errors import ConfigError, closest

    stored = store.distinct(column)
    if column == "status":
        from runners.base import RunStatus

        valid = [s.value for s in RunStatus]
    else:
        from harness.run.names import system_names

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
               f"{len(result.skipped)} unreadable run directory(ies)")  # fmt: skip
    for run_dir, reason in result.skipped:
        typer.echo(f"  skipped {run_dir}: {reason}")


class _StageBar:
    """A rich progress bar with one task per stage name (``update(stage, done, total)``)."""

    def __init__(self, console: Any):
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                  TimeElapsedColumn(), console=console, transient=True)  # fmt: skip
        self._tasks: dict[str, Any] = {}

    def update(self, stage: str, done: int, total: int) -> None:
        if stage not in self._tasks:
            self._tasks[stage] = self._progress.add_task(stage, total=total)
        self._progress.update(self._tasks[stage], completed=done, total=total)

    def __enter__(self) -> _StageBar:
        self._progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.__exit__(*exc)


def _warm_up(spec: Any, console: Any) -> None:
    """Generate a synthetic dataset and build the default vocabulary with progress bars before the run starts."""
    from harness.datasets import open_sequence
    from runners.registry import get_runner

    open_sequence(spec.dataset, progress=True) if "/" not in spec.dataset else None
    runner = get_runner(spec.system)
    if "vocab" in runner.Params.model_fields and spec.vocab is None and spec.params.get("vocab") is None:
        from harness.vocab import default_vocabulary, default_vocabulary_path

        if not default_vocabulary_path().is_file():
            console.print("building the default ORB vocabulary (once)")
            with _StageBar(console) as bar:
                default_vocabulary(progress=bar.update)


def _run_with_bar(spec: Any, console: Any) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    from harness.run.api import execute_run

    label = f"{spec.system} on {spec.dataset} (repeat {spec.repeat})"
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=True) as progress:  # fmt: skip
        task = progress.add_task(label, total=None)
        record = execute_run(spec, progress=lambda done, total: progress.update(task, completed=done, total=total))
    return record


def short_run_id(run_id: str) -> str:
    """``<key prefix>-r<repeat>-<random>``: the run id without its time stamp (unique enough for a table)."""
    parts = run_id.split("-", 1)
    return parts[1] if len(parts) == 2 and parts[0][:8].isdigit() else run_id


def _summary(records: list[Any], title: str | None = None, wide: bool = False, show_dir: bool = False) -> None:
    """The run/results table: fits a 100-column terminal (``wide`` adds the full id and more metrics)."""
    import os
    import sys

    from rich import box
    from rich.console import Console
    from rich.table import Table

    columns = SUMMARY_COLUMNS + (WIDE_COLUMNS if wide else ())
    table = Table(title=title, box=box.SIMPLE_HEAD, title_justify="left", pad_edge=False)
    table.add_column("run", no_wrap=True)
    table.add_column("system", no_wrap=True)
    table.add_column("dataset", no_wrap=not wide, overflow="ellipsis" if not wide else "fold", max_width=24)
    for col, header in columns:
        table.add_column(header, justify="left" if col == "status" else "right", no_wrap=True)
    for r in records:
        colour = "green" if r.status == "ok" else "yellow" if r.status in ("lost", "not_initialised") else "red"
        cells = [_fmt(r.metrics.get(c)) for c, _ in columns]
        cells[0] = f"[{colour}]{r.status}[/{colour}]"
        table.add_row(r.run_id if wide else short_run_id(r.run_id), r.system, r.dataset, *cells)
    width = None if sys.stdout.isatty() or os.environ.get("COLUMNS") else (220 if wide else 100)
    console = Console(width=width)
    console.print(table)
    if show_dir and len(records) == 1:
        console.print(f"run directory: {records[0].run_dir}", highlight=False, soft_wrap=True)


def _csv(records: list[Any]) -> str:
    import csv
    import io

    metric_names: list[str] = []
    for r in records:
        for k, v in r.metrics.items():
            if k not in metric_names and not isinstance(v, (dict, list)):
                metric_names.append(k)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    head = ["run_id", "system", "version", "dataset", "backend", "repeat", "params_hash", "params_json"]
    writer.writerow(head + [m for m in metric_names if m != "status"] + ["status", "run_dir"])
    import json

    for r in records:
        writer.writerow([r.run_id, r.system, r.version, r.dataset, r.backend, r.repeat, r.params_hash,
                         json.dumps(r.params, sort_keys=True)]
                        + [_csv_cell(r.metrics.get(m)) for m in metric_names if m != "status"]
                        + [r.status, str(r.run_dir)])  # fmt: skip
    return buf.getvalue()


def _csv_cell(v: Any) -> str:
    return "" if v is None else str(v)
