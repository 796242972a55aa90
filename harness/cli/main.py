"""Entry point: builds the typer app from each area's commands and maps HarnessError to one line and an exit code."""

from __future__ import annotations

import logging
import sys

import typer
from rich.console import Console
from rich.markup import escape

from harness import __version__
from harness.cli import appearance, build, datasets, evaluate, experiments, failure_map, run, synth
from harness.errors import HarnessError

app = typer.Typer(
    name="harness",
    help="Benchmark monocular SLAM in forests: datasets, runs, scores, appearance statistics, sweeps.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

err_console = Console(stderr=True)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"harness {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Log library progress to stderr."),
) -> None:
    level = logging.INFO if verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


for module in (datasets, synth, evaluate, appearance, run, build, experiments, failure_map):
    module.register(app)


def main() -> None:
    """Run the CLI; a HarnessError becomes one line on stderr and its exit code, never a traceback."""
    try:
        code = app(standalone_mode=False)  # a typer.Exit(n) inside a command comes back as n here
    except HarnessError as exc:
        text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())  # always one line
        err_console.print(f"[red]error:[/red] {escape(text)}", highlight=False, soft_wrap=True)
        sys.exit(exc.exit_code)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except OSError as exc:  # the machine (read-only, full, permissions), not the harness: one line, exit 2
        from harness.run.safety import os_error_line

        where = f"{exc.filename}: " if exc.filename else ""
        err_console.print(f"[red]error:[/red] {escape(where + os_error_line(exc))}", highlight=False, soft_wrap=True)
        sys.exit(2)
    except typer.Abort:
        err_console.print("aborted")
        sys.exit(130)
    except KeyboardInterrupt:
        err_console.print("interrupted")
        sys.exit(130)
    except Exception as exc:  # usage errors arrive here in non-standalone mode (from typer's own click, or click's)
        import click

        if isinstance(exc, click.ClickException | typer.TyperException) and hasattr(exc, "show"):
            exc.show()
            sys.exit(exc.exit_code)
        raise
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
