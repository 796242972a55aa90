"""A prepared or generated sequence's ``manifest.json``: one JSON object of provenance (source, generator
parameters, reader options under ``catalog_options``, flags such as ``ground_truth_positions_only``), written with
sorted keys. Optional: an absent file is an empty manifest."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.errors import DatasetError

MANIFEST = "manifest.json"


def read_manifest(folder: Path, *, strict: bool = False) -> dict[str, Any]:
    """The manifest of ``folder`` ({} when there is none). A file that cannot be read or is not a JSON object is {}
    too, or with ``strict`` a :class:`~harness.errors.DatasetError` naming it."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        if strict:
            raise DatasetError(f"invalid manifest: {exc}", file=path, expected="a JSON object") from None
        return {}
    if not isinstance(data, dict):
        if strict:
            raise DatasetError(f"invalid manifest: a JSON {type(data).__name__}", file=path,
                               expected="a JSON object")
        return {}
    return data


def write_manifest(folder: Path, manifest: dict[str, Any]) -> Path:
    """Write ``manifest`` as ``folder/manifest.json`` (indented, keys sorted)."""
    path = Path(folder) / MANIFEST
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return path
