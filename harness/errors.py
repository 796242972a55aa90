"""The one error hierarchy of the harness.

Every error the library raises on purpose is a :class:`HarnessError`. The CLI (``harness.cli.main``) is the only
place that turns them into a one-line message and an exit code; anything else is a bug and shows a traceback.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError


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

    def format(self) -> str:
        parts = []
        if self.file:
            parts.append(self.file)
        if self.field:
            parts.append(f"field '{self.field}'")
        head = ": ".join(parts)
        text = f"{head}: {self.message}" if head else self.message
        if self.expected:
            text += f" (expected {self.expected})"
        if self.hint:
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


class DockerError(RunnerError):
    """The Docker engine is unreachable or an image build failed."""


class ExperimentError(HarnessError):
    """An experiment file, sweep directory, results store or baseline is invalid."""


M = TypeVar("M", bound=BaseModel)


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
    (dotted location) and, when given, what was expected; ``prefix`` goes before pydantic's message."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"]) or None
        raise error(prefix + err["msg"], file=file, field=loc, expected=expected) from None
