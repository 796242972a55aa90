"""A catalog entry's ``pointer.json``: where the user's own copy of a dataset is (``path``), its reader ``format``
(None = detected) and reader ``options``; a JSON object."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.errors import DatasetError

POINTER = "pointer.json"


def read_pointer(folder: Path) -> tuple[Path, str | None, dict[str, Any]]:
    """(path, format, options) of ``folder/pointer.json``; :class:`~harness.errors.DatasetError` naming the file
    when it is not such an object."""
    path = Path(folder) / POINTER
    try:
        rec = json.loads(path.read_text())
        return Path(rec["path"]), rec.get("format"), dict(rec.get("options", {}))
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError, ValueError) as exc:
        raise DatasetError(f"invalid pointer: {exc}", file=path, expected='{"path": ..., "format": ...}') from None


def write_pointer(folder: Path, record: dict[str, Any]) -> Path:
    """Write ``record`` (``path``, ``format``, ``options`` and any provenance) as ``folder/pointer.json``."""
    path = Path(folder) / POINTER
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path
