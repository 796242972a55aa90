"""``harness appearance run SOURCE...`` and ``harness appearance compare DIR... --out REPORT_DIR``: thin commands
over harness.appearance."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from typer.core import TyperGroup

from harness.appearance.crop import Crop
from harness.cli.options import out_option


class _NamesRun(TyperGroup):
    """A group that, given a source where a subcommand belongs, says to use ``run``."""

    def resolve_command(self, ctx: Any, args: list[str]) -> Any:  # typer's own click Context
        if args and args[0] not in self.commands and not args[0].startswith("-"):
            ctx.fail(f"no command '{args[0]}'; the statistics of a source are `harness appearance run {args[0]}`")
        return super().resolve_command(ctx, args)


appearance_app = typer.Typer(
    cls=_NamesRun,
    no_args_is_help=True,
    help="The paper's appearance statistics per frame (`harness appearance run SOURCE...`) and their comparison "
    "across datasets (`harness appearance compare DIR... --out REPORT_DIR`).",
)


def _safe_name(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "source"


@appearance_app.command("run")
def run(
    sources: list[str] = typer.Argument(..., help="Catalog names or paths in any supported layout."),
    fps: float = typer.Option(10.0, help="Resample to this rate (Hz) by timestamp; 0 keeps every frame."),
    skip: int = typer.Option(30, help="Source frames skipped at the start."),
    crop: Crop = typer.Option(Crop.none, help="Crop of the grey frames."),
    workers: int = typer.Option(1, min=1, help="Worker processes (output identical to one worker)."),
    out: Path | None = typer.Option(
        None, help="Output root, one sub-directory per source (default: $HARNESS_RUNS/appearance or ./runs/appearance)."
    ),
) -> None:
    """Compute appearance.csv and summary.json for each SOURCE."""
    from rich.console import Console
    from rich.table import Table

    from harness.appearance import STATISTICS, AppearanceSettings, run_appearance
    from harness.catalog.named import open_sequence
    from harness.cli.progress import ProgressDisplay
    from harness.settings import runs_root

    settings = AppearanceSettings.from_options(fps=fps or None, skip=skip, crop=crop.value)
    out_root = out if out is not None else runs_root() / "appearance"
    console = Console()
    summaries: dict[str, dict] = {}
    for source in sources:
        seq = open_sequence(source).verify()  # missing files, first frame against the calibration
        name = _safe_name(seq.name or Path(source).name)
        while name in summaries:
            name += "_"
        with ProgressDisplay(console) as display:
            result = run_appearance(seq, settings, out_root / name, workers=workers, progress=display)
        summaries[name] = result.summary["statistics"]
        console.print(f"{name}: {len(result.table)} frames -> {result.appearance_csv}, {result.summary_json}",
                      highlight=False, soft_wrap=True)
    table = Table(title="median \\[q1, q3]")
    table.add_column("statistic")
    for name in summaries:
        table.add_column(name, overflow="fold")
    for stat in STATISTICS:
        cells = []
        for s in summaries.values():
            d = s[stat]
            cells.append(f"{d['median']:.4g} [{d['q1']:.4g}, {d['q3']:.4g}]" if d["n"] else "-")
        table.add_row(stat, *cells)
    console.print(table)


@appearance_app.command("compare")
def compare(
    dirs: list[Path] = typer.Argument(..., help="Output directories of `harness appearance run` (or their parent)."),
    out: Path = out_option(..., "Report directory.", short=False),
) -> None:
    """Fig. 3 / Fig. 4 box plots, a median and quartile table and KS / Wasserstein distances between datasets."""
    from harness.appearance.compare import compare_datasets

    report = compare_datasets(dirs, out)
    typer.echo(f"{len(report.datasets)} datasets: {', '.join(report.datasets)}")
    for path in (*report.figures, report.markdown, report.distances_csv):
        typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    app.add_typer(appearance_app, name="appearance")
