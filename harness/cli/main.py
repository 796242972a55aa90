"""Entry point: builds the typer app from each area's commands and maps HarnessError to one line and an exit code."""

from __future__ import annotations

import importlib
import logging
import math
import signal
import sys
from typing import Any

import typer
from typer.core import TyperGroup

from harness import __version__
from harness.cli import appearance, build, datasets, evaluate, experiments, run, vocab
from harness.errors import HarnessError

#: Commands built when named, because their options are generated from config models whose modules import the
#: generator: name -> (the module whose ``command()`` builds it, its place in the list, its one-line help).
LAZY_COMMANDS: dict[str, tuple[str, int, str]] = {
    "synth": ("harness.cli.synth", 1, "Render a synthetic forest sequence (canonical layout, ground truth, GPS)."),
    "failure-map": ("harness.cli.failure_map", 10, "Map tracked fraction over the synthetic forest's lighting and "
                    "wind; rank the appearance statistics as predictors of a loss of track."),
}


class _RootGroup(TyperGroup):
    """The root command: the commands of :data:`LAZY_COMMANDS` are built when named, and its ``--help`` uses click's
    plain layout, since typer's rich one imports rich.markdown and pygments (0.1 s, half the start-up budget);
    every command's own ``--help`` keeps the rich layout."""

    def list_commands(self, ctx: Any) -> list[str]:
        names = [n for n in super().list_commands(ctx) if n not in LAZY_COMMANDS]
        for name, (_, place, _) in sorted(LAZY_COMMANDS.items(), key=lambda item: item[1][1]):
            names.insert(min(place, len(names)), name)
        return names

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in LAZY_COMMANDS and cmd_name not in self.commands:
            module_name, _, short_help = LAZY_COMMANDS[cmd_name]
            one = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
            one.command(cmd_name, short_help=short_help)(importlib.import_module(module_name).command())
            one.callback()(lambda: None)  # a group of one, so that the command keeps its name
            self.commands[cmd_name] = _finite_floats(typer.main.get_command(one).commands[cmd_name])  # type: ignore[attr-defined]
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        """Every command with its one-line help, the lazy ones without building them."""
        names = self.list_commands(ctx)
        limit = formatter.width - 6 - max(map(len, names))
        rows = []
        for name in names:
            if name in LAZY_COMMANDS and name not in self.commands:
                rows.append((name, LAZY_COMMANDS[name][2]))
            elif not (cmd := self.get_command(ctx, name)).hidden:
                rows.append((name, cmd.get_short_help_str(limit=limit)))
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        super(TyperGroup, self).format_help(ctx, formatter)


app = typer.Typer(
    name="harness",
    cls=_RootGroup,
    help="Benchmark monocular SLAM in forests: datasets, runs, scores, appearance statistics, sweeps.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _say(markup: str) -> None:
    """Print one line of rich markup on stderr (rich is imported here: not every command needs it)."""
    from rich.console import Console

    Console(stderr=True).print(markup, highlight=False, soft_wrap=True)


def _error_line(text: str) -> None:
    """``error: TEXT`` in red on stderr, ``text`` shown as is."""
    from rich.markup import escape

    _say(f"[red]error:[/red] {escape(text)}")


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


for module in (datasets, evaluate, appearance, run, vocab, build, experiments):
    module.register(app)


#: The signals that stopped this command (SIGINT, SIGTERM), as their handler saw them.
_STOPPED_BY: list[int] = []

INTERRUPTED_LINE = ("interrupted by {name}: the system was stopped and its unfinished run folder removed; finished "
                    "runs are stored (rerun the same command to continue)")  # fmt: skip


def _stop(signum: int, frame: object) -> None:
    """SIGINT and SIGTERM (what `timeout` and schedulers send) unwind the command as KeyboardInterrupt, so that
    every ``finally`` runs (the system is killed, temporary folders removed); later signals are ignored while it
    cleans up."""
    _STOPPED_BY.append(signum)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _interrupted(signum: int | None) -> None:
    """One line for an interrupted command; exit 128 + the signal."""
    signum = signum or signal.SIGINT
    _say(INTERRUPTED_LINE.format(name=signal.Signals(signum).name))
    sys.exit(128 + signum)


def main() -> None:
    """Run the CLI; a HarnessError becomes one line on stderr and its exit code, never a traceback; SIGINT and
    SIGTERM stop it cleanly with one line (the handlers before it are restored afterwards)."""
    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    _STOPPED_BY.clear()
    try:
        _main()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _finite_floats(command: Any) -> Any:
    """``command`` with every float option of it and its sub-commands refusing nan and inf (they parse as floats):
    ``--t-offset nan`` is a usage error naming the option, not a failure further on."""
    for param in getattr(command, "params", []):
        descriptor = getattr(param, "type_descriptor", None)
        annotation = getattr(descriptor, "annotation", None)
        if annotation is not float and annotation != (float | None):
            continue

        def check(ctx: Any, prm: Any, value: Any, _then: Any = param.callback) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                from harness.errors import ConfigError

                option = (prm.opts or [prm.name])[0]
                raise ConfigError(f"{option} {value} is not allowed", field=option, expected="a finite number")
            return _then(ctx, prm, value) if _then is not None else value

        param.callback = check
    for sub in getattr(command, "commands", {}).values():
        _finite_floats(sub)
    return command


def _is_usage_error(exc: Exception) -> bool:
    """A click exception (usage error, bad parameter) of click or of the click copy typer carries."""
    return callable(getattr(exc, "show", None)) and isinstance(getattr(exc, "exit_code", None), int)


def _is_bad_value(exc: Exception) -> bool:
    """A click ``BadParameter`` (a value typer could not convert or that is outside the option's min..max)."""
    return _is_usage_error(exc) and callable(getattr(exc, "format_message", None)) and getattr(exc, "param", None) \
        is not None and type(exc).__name__ == "BadParameter"


def _bad_value_line(exc: Any) -> str:
    """``field '--memory-mb': Input should be less than or equal to 1073741824`` for a BadParameter."""
    opts = getattr(exc.param, "opts", None) or [getattr(exc.param, "name", "?")]
    text = " ".join(str(exc.message).split())
    return f"field '{opts[0]}': {text}"


def _main() -> None:
    try:
        # a typer.Exit(n) inside a command comes back as n here
        code = _finite_floats(typer.main.get_command(app))(standalone_mode=False)
        if _STOPPED_BY:  # typer turns KeyboardInterrupt into a silent exit code 130
            _interrupted(_STOPPED_BY[0])
    except HarnessError as exc:
        text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())  # always one line
        _error_line(text)
        sys.exit(exc.exit_code)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except OSError as exc:  # the machine (read-only, full, permissions), not the harness: one line, exit 2
        from harness.errors import os_error_line

        where = f"{exc.filename}: " if exc.filename else ""
        _error_line(where + os_error_line(exc))
        sys.exit(2)
    except typer.Abort:
        _say("aborted")
        sys.exit(130)
    except KeyboardInterrupt:
        _interrupted(_STOPPED_BY[0] if _STOPPED_BY else None)
    except Exception as exc:  # click usage errors arrive here in non-standalone mode
        if _is_bad_value(exc):  # an option's value out of its range or not of its type: one line naming it
            _error_line(_bad_value_line(exc))
            sys.exit(2)
        if _is_usage_error(exc):
            usage: Any = exc
            usage.show()
            sys.exit(usage.exit_code)
        raise
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
