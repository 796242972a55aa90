"""A file a run read beyond its dataset (a runner's resolved input), as config.yaml records it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class ResolvedInput(BaseModel):
    """One input file a runner resolved from its parameters (its own default when they name none)."""

    model_config = ConfigDict(extra="forbid")

    path: str = Field(description="Absolute path of the file the system read.")
    sha256: str = Field(description="sha256 of the file's bytes (hex).")
    details: dict[str, Any] = Field(default_factory=dict, description="Facts the runner read from the file.")

    @classmethod
    def of_file(cls, path: Path, sha256: str, **details: Any) -> ResolvedInput:
        """The record of ``path`` (made absolute) with its checksum and facts."""
        return cls(path=str(Path(path).resolve()), sha256=sha256, details=details)
