"""The one error hierarchy of the harness.

Every error the library raises on purpose is a :class:`HarnessError`. The CLI (``harness.cli.main``) is the only
place that turns them into a one-line message and an exit code; anything else is a bug and shows a traceback.
"""

from __future__ import annotations

import difflib
import errno
import types
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, Union, get_args, get_origin

if TYPE_CHECKING:  # pydantic is imported where a model is checked, so that the CLI starts without it
    from pydantic import BaseModel


class HarnessError(Exception):
    """Root of every expected failure.

    ``file`` names the offending file, ``field`` the offending key, column or option, and ``expected`` what would
    have been accepted; ``hint`` suggests the fix. ``str(err)`` joins them into one line.
    """

    exit_code: int = 2

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        field: str | None = None,
        expected: str | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = message
        self.file = str(file) if file is not None else None
        self.field = field
        self.expected = expected
        self.hint = hint
        super().__init__(self.format())

    def format(self, hint: bool = True) -> str:
        """The one line: file, field, message, what was expected and (unless ``hint`` is False) the hint. A note
        kept in a result (``score_notes``) goes without its hint: the hint names options of the command that raised
        it, which the command reading the note may not have."""
        parts = []
        if self.file:
            parts.append(self.file)
        if self.field:
            parts.append(f"field '{self.field}'")
        head = ": ".join(parts)
        text = f"{head}: {self.message}" if head else self.message
        if self.expected:
            text += f" (expected {self.expected})"
        if self.hint and hint:
            text += f"; {self.hint}"
        return text


class ConfigError(HarnessError):
    """A configuration file or option is invalid (unknown key, wrong type, out of range)."""


class CalibrationError(HarnessError):
    """A calibration is missing, malformed or does not match the images."""


class DatasetError(HarnessError):
    """A dataset cannot be found, recognised or read (unknown name, bad layout, corrupt file, bad timestamps)."""


class FrameReadError(DatasetError):
    """One frame could not be decoded."""


class NetworkError(DatasetError):
    """A download failed: no network, refused, checksum mismatch."""


class TrajectoryError(HarnessError):
    """A trajectory file or the data for a metric is invalid (NaN poses, no overlap, too few matches)."""


class RunnerError(HarnessError):
    """A system cannot be prepared or run (unknown system, missing binary or image, bad parameters)."""


class SettingsError(RunnerError):
    """A value cannot be written into a system's settings, camera or argument file without changing what the file
    says (a control character, a quote, a number that is not finite or out of range); raised before the system
    starts."""


class BadOutputError(RunnerError):
    """A system's output files are missing or malformed (the run's status becomes ``bad_output``)."""


class DockerError(RunnerError):
    """The Docker engine is unreachable or an image build failed."""


class ExperimentError(HarnessError):
    """An experiment file, sweep directory, results store or baseline is invalid."""


def closest(name: str, choices: Iterable[str], n: int = 3) -> str:
    """``"did you mean a, b?"`` naming the up to ``n`` choices closest to ``name`` (difflib ratio >= 0.6, then
    case-insensitive prefix matches), or ``""`` when none is close. Use it as (part of) a ``hint``."""
    pool = sorted({str(c) for c in choices})
    matches = difflib.get_close_matches(name, pool, n=n, cutoff=0.6)
    if not matches:
        low = name.lower()
        lowered = {c.lower(): c for c in pool}
        matches = [lowered[c] for c in difflib.get_close_matches(low, list(lowered), n=n, cutoff=0.6)]
    if not matches and name:
        matches = [c for c in pool if c.lower().startswith(name.lower()) or name.lower().startswith(c.lower())][:n]
    return f"did you mean {', '.join(matches)}?" if matches else ""


def _model_at(model: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model class that holds the field at ``loc`` (the location minus its last part), or None."""
    from pydantic import BaseModel

    current: Any = model
    for part in loc:
        current = _unwrap_model(current, part)
        if current is None:
            return None
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def _unwrap_model(tp: Any, part: Any) -> Any:
    """The type one step down ``part`` (a field name, list index or dict key) from type ``tp``."""
    from pydantic import BaseModel

    if isinstance(tp, type) and issubclass(tp, BaseModel):
        field = tp.model_fields.get(str(part))
        if field is None:
            return None
        return _as_model(field.annotation)
    origin = get_origin(tp)
    if origin in (list, tuple, set, frozenset, dict):
        args = get_args(tp)
        return _as_model(args[-1]) if args else None
    return None


def _as_model(tp: Any) -> Any:
    """``tp`` with Optional/Union around a single pydantic model removed (the model or container is returned)."""
    from pydantic import BaseModel

    origin = get_origin(tp)
    if origin is Union or origin is types.UnionType:
        candidates = [a for a in get_args(tp) if a is not type(None)]
        models = [a for a in candidates if isinstance(a, type) and issubclass(a, BaseModel)]
        if len(models) == 1:
            return models[0]
        containers = [a for a in candidates if get_origin(a) in (list, tuple, dict)]
        return containers[0] if len(containers) == 1 else (candidates[0] if len(candidates) == 1 else None)
    return tp


def field_hint(model: type[BaseModel], loc: tuple[Any, ...], list_valid: bool = True) -> str | None:
    """For an unknown key at ``loc`` of ``model``: "valid keys: a, b, c; did you mean b?" (without the list when
    ``list_valid`` is False; None when there is nothing to say)."""
    holder = _model_at(model, loc[:-1])
    if holder is None:
        return None
    names = list(holder.model_fields)
    aliases = [f.alias for f in holder.model_fields.values() if f.alias]
    names = names + [a for a in aliases if a not in names]
    text = "valid keys: " + ", ".join(names) if list_valid else ""
    near = closest(str(loc[-1]), names) if loc else ""
    return "; ".join(p for p in (text, near) if p) or None


M = TypeVar("M", bound="BaseModel")


def os_error_line(exc: OSError) -> str:
    """``strerror`` of an OSError with its errno name, e.g. ``No space left on device (ENOSPC)``."""
    name = errno.errorcode.get(exc.errno or 0, "")
    text = exc.strerror or str(exc)
    return f"{text} ({name})" if name else text


class FieldValueError(ValueError):
    """A validator's refusal that names the field below the validated one (e.g. ``n_features`` of ``grid``), so
    that :func:`validated` reports ``grid.n_features``."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def validated(
    model: type[M],
    data: Any,
    error: type[HarnessError] = ConfigError,
    *,
    file: str | Path | None = None,
    prefix: str = "",
    expected: str | None = None,
) -> M:
    """``model.model_validate(data)``, with the first pydantic error raised as ``error`` naming the file, the field
    (dotted location) and, when given, what was expected; ``prefix`` goes before pydantic's message. An unknown
    key (``extra="forbid"``) gets a hint listing the valid keys at that level and the closest ones."""
    from pydantic import ValidationError

    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        parts = tuple(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")  # a validator's own message reads better without it
        cause = err.get("ctx", {}).get("error")
        cause_field = getattr(cause, "field", None)
        if isinstance(cause, ValueError) and isinstance(cause_field, str):
            parts, msg = (*parts, cause_field), str(cause)  # a model validator that names its field
        loc = ".".join(str(p) for p in parts) or None
        hint = field_hint(model, parts, list_valid=expected is None) if err.get("type") == "extra_forbidden" else None
        raise error(prefix + msg, file=file, field=loc, expected=expected, hint=hint) from None
