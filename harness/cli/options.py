"""The options that several commands take, each declared once.

An option that means the same to every command taking it is a typed ``Annotated`` alias (``Wide``, ``EstFormat``);
its default stays in the command's signature. An option whose default or help differs by command (``--out`` is an
output root to one command, a report directory to another) is a function of them, so that its names, its short form
and its checks are still written once. An option that sets a field of a config model is generated from that field
(:func:`field_option`: its default and help are the field's) and given to the command by :func:`with_options`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, get_args, get_origin

import typer

F = TypeVar("F", bound=Callable[..., None])


class TrajFormat(str, Enum):
    """Trajectory file formats ``harness eval`` reads."""

    tum = "tum"
    kitti = "kitti"
    euroc = "euroc"


@contextmanager
def options_named(options: dict[str, str]) -> Iterator[None]:
    """Inside it, a ConfigError about a library argument that came from the command line (no file; its field a key
    of ``options``, e.g. ``memory_limit_mb``) is raised again naming the option as the user typed it
    (``--memory-mb``)."""
    from harness.errors import ConfigError

    try:
        yield
    except ConfigError as exc:
        option = options.get(exc.field or "") if exc.file is None else None
        if option is None:
            raise
        raise ConfigError(exc.message, field=option, expected=exc.expected, hint=exc.hint) from None


def out_option(default: Any, help: str, short: bool = True) -> Any:
    """``--out`` (``-o`` unless ``short`` is False): where the command writes or reads its output."""
    return typer.Option(default, "--out", *(("-o",) if short else ()), help=help)


def system_option(default: Any, help: str) -> Any:
    """``--system`` / ``-s``: a system name (see `harness systems`)."""
    return typer.Option(default, "--system", "-s", help=help)


def dataset_option(default: Any, help: str) -> Any:
    """``--dataset`` / ``-d``: a catalog name or a dataset directory."""
    return typer.Option(default, "--dataset", "-d", help=help)


def backend_option(default: Any, help: str, short: bool = True) -> Any:
    """``--backend`` (``-b`` unless ``short`` is False): where a system runs."""
    return typer.Option(default, "--backend", *(("-b",) if short else ()), help=help)


def timeout_option(default: Any, help: str) -> Any:
    """``--timeout``: a wall-clock limit, seconds."""
    return typer.Option(default, "--timeout", help=help)


def set_option(help: str) -> Any:
    """``--set KEY=VALUE`` (repeatable, none by default): a system parameter."""
    return typer.Option([], "--set", help=help)


def json_option(help: str) -> Any:
    """``--json`` (off by default): print JSON instead of a table."""
    return typer.Option(False, "--json", help=help)


def quiet_option(help: str) -> Any:
    """``--quiet`` / ``-q`` (off by default): less output."""
    return typer.Option(False, "--quiet", "-q", help=help)


def workers_option(help: str) -> Any:
    """``--workers`` / ``-j`` (default 1): local worker processes (0: in this process)."""
    return typer.Option(1, "--workers", "-j", min=0, help=help)


Wide = Annotated[bool, typer.Option("--wide", help="Every column: full run id, init frame, drift, ms/frame, RSS.")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")]
Workers = Annotated[int, typer.Option("--workers", "-j", min=0, help="Local worker processes (0: in this process).")]
Size = Annotated[str | None, typer.Option("--size", help="Image size WIDTHxHEIGHT [640x480].")]
EstFormat = Annotated[TrajFormat | None, typer.Option("--est-format", help="Estimate format (default: detected).")]
EstTimes = Annotated[Path | None, typer.Option("--est-times", help="Times file for a KITTI estimate.")]
TOffset = Annotated[float, typer.Option("--t-offset", help="Seconds added to the estimate's timestamps.")]
JsonContract = Annotated[bool, typer.Option("--json", help="Print the JSON contract instead of a table.")]
RosbagTopic = Annotated[str | None, typer.Option(help="Image topic of a rosbag.")]


#: ``default`` of :func:`field_option` when the option's default is the field's own.
FIELD_DEFAULT: Any = object()


def model_field(model: Any, path: str) -> Any:
    """The pydantic ``FieldInfo`` at the dotted ``path`` of ``model`` (``motion.length_m``: the field ``length_m``
    of the model that is the type of the field ``motion``)."""
    *parents, name = path.split(".")
    for part in parents:
        model = model.model_fields[part].annotation
    return model.model_fields[name]


def field_option(model: Any, path: str, *names: str, default: Any = FIELD_DEFAULT, annotation: Any = None,
                 unset: str = "", **option: Any) -> tuple[Any, Any]:
    """``(annotation, typer.Option)`` of a command-line option generated from the field at ``path`` of the config
    model ``model``: its help is the field's description (with its choices, for a Literal field, which the option
    takes as text), then ``Unset: UNSET.`` when given; its default the field's, or ``default`` (None makes the
    type optional); its spelling ``--last-part`` unless ``names`` are given; ``option`` goes to typer.Option."""
    field = model_field(model, path)
    value = field.get_default(call_default_factory=True) if default is FIELD_DEFAULT else default
    kind = annotation if annotation is not None else field.annotation
    text = field.description or ""
    if get_origin(kind) is Literal:
        text, kind = f"{text} One of: {' | '.join(map(str, get_args(kind)))}.".strip(), str
    if value is None and annotation is None:
        kind = kind | None
    spelled = names or ("--" + path.rsplit(".", 1)[-1].replace("_", "-"),)
    return kind, typer.Option(value, *spelled, help=text + (f" Unset: {unset}." if unset else ""), **option)


def with_options(options: dict[str, tuple[Any, Any]]) -> Callable[[F], F]:
    """Give a command function that takes ``**values`` the typer options ``options`` (parameter name ->
    ``(annotation, typer.Option)``, e.g. from :func:`field_option`), in this order, as its signature."""

    def apply(func: F) -> F:
        params = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=opt, annotation=kind)
                  for name, (kind, opt) in options.items()]  # fmt: skip
        func.__signature__ = inspect.Signature(params, return_annotation=None)  # type: ignore[attr-defined]
        func.__annotations__ = {name: kind for name, (kind, _) in options.items()} | {"return": None}
        return func

    return apply


def nested_values(values: dict[str, Any], paths: dict[str, str]) -> dict[str, Any]:
    """The options ``values`` that were given (not None) as the nested mapping of their model fields: ``paths`` maps
    a parameter name to its dotted field path (``{"length_m": "motion.length_m"}`` -> ``{"motion": {"length_m":
    ...}}``)."""
    out: dict[str, Any] = {}
    for name, path in paths.items():
        if values.get(name) is None:
            continue
        *parents, last = path.split(".")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = values[name]
    return out
