"""CLI: `harness build` (system images through the docker SDK) and `harness systems` (what can run here)."""

from __future__ import annotations

from pathlib import Path

import typer

from harness.cli.options import quiet_option, system_option


def build(
    system: str = system_option(..., "System whose docker/<system>/ image to build."),
    source: Path | None = typer.Option(
        None, "--source", help="Local upstream checkout(s): builds offline (only Debian packages are fetched)."
    ),
    tag: str | None = typer.Option(None, "--tag", "-t", help="Image tag (default: the tag the runner uses)."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Rebuild every layer."),
    quiet: bool = quiet_option("Show only the build steps, not every log line."),
) -> None:
    """Build a system's container image, streaming the build log."""
    import re

    from rich.console import Console
    from rich.markup import escape

    from harness.cli.progress import ProgressDisplay
    from harness.images.build import build_image, default_tag
    from harness.progress import ProgressEvent

    console = Console()
    task = f"building {tag or default_tag(system)}"
    with ProgressDisplay(console) as display:
        display(ProgressEvent(task, 0))

        def on_log(line: str) -> None:
            step = re.match(r"Step (\d+)/(\d+)", line)
            if step:
                display(ProgressEvent(task, int(step[1]) - 1, int(step[2]), detail=escape(line[:60])))
                display.print(f"[cyan]{escape(line)}[/cyan]", highlight=False)
            elif not quiet and line.strip():
                display.print(line, highlight=False, markup=False, style="dim")

        result = build_image(system, source=source, tag=tag, on_log=on_log, nocache=no_cache)
    console.print(
        f"built [bold]{result.tag}[/bold] ({result.image_id[:19]}) in {result.seconds:.0f} s; "
        f"upstream {result.labels.get('org.forest-slam-harness.upstream-ref', '?')}",
        highlight=False,
    )


def _print_declared(images: bool, markdown: bool) -> None:
    """``harness systems --images`` / ``--markdown``: plain lines derived from the systems' declarations."""
    if images:
        from harness.images.plan import build_plan

        for b in build_plan():
            typer.echo(f"{b.system} {b.source_archive or '-'}")
    if markdown:
        from harness.run.system_table import systems_markdown

        typer.echo(systems_markdown(), nl=False)


def register(app: typer.Typer) -> None:
    """Add `build` and `systems` to the root app."""

    app.command("build")(build)

    @app.command("systems")
    def systems(
        images: bool = typer.Option(False, "--images", help="Print the images CI builds, one line each: the "
                                    "system and its pinned source archive's file name (- for none), then stop."),
        markdown: bool = typer.Option(False, "--markdown", help="Print the docs' systems table (the systems this "
                                      "repository ships, from their declarations), then stop."),
    ) -> None:
        """List every system, whether it can run now on its default backend (the first listed; otherwise the
        other backend that can, or no), and whether its binary/wheel or image is present."""
        if images or markdown:
            _print_declared(images, markdown)
            return
        from rich.markup import escape

        from harness.images.build import system_statuses

        def short(reason: str | None, ok: str) -> str:
            if reason is None:
                return f"[green]{ok}[/green]"
            for key, text in (("no local", "-"), ("no docker", "-"), ("not built", "not built"),
                              ("unreachable", "no engine"), ("not on PATH", "no driver"),
                              ("not installed", "not installed")):  # fmt: skip
                if key in reason:
                    return f"[yellow]{text}[/yellow]" if text != "-" else "-"
            return f"[yellow]{reason[:40]}[/yellow]"

        from harness.cli.tables import Col, print_table, table_console

        rows = system_statuses()
        # one line per system: the name, whether it runs here and its backends are never cut; the image tag and the
        # upstream ref end in an ellipsis first, then the other columns are hidden from the right to fit
        cols = [Col("system", key=True), Col("ready", key=True), Col("backends", key=True), Col("local"), Col("docker"),
                Col("image", shrink=True, max_width=18), Col("upstream", shrink=True, max_width=24)]  # fmt: skip

        def ref(text: str | None) -> str:  # the first component's pinned ref, "+N" for the others
            parts = (text or "-").split(",")
            return parts[0] + (f" +{len(parts) - 1}" if len(parts) > 1 else "")

        cells = []
        for row in rows:
            image = (row.image or "-").split("/")[-1]
            if row.ready:
                ready = "[green]yes[/green]"
            else:
                ready = f"[yellow]{row.usable_backends[0]}[/yellow]" if row.usable_backends else "[red]no[/red]"
            cells.append([row.system, ready, ",".join(row.backends), short(row.local, "ready"),
                          short(row.docker, "image present"), escape(image), escape(ref(row.image_ref))])  # fmt: skip
        console = table_console()
        print_table(console, cols, cells, title="systems")
        for row in rows:
            for backend, reason in (("local", row.local), ("docker", row.docker)):
                if reason and not reason.startswith("no ") and backend in row.backends:
                    console.print(f"[dim]{row.system} ({backend}): {reason}[/dim]", highlight=False)
