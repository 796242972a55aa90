"""The one JSON reader of a user's file: ``json.loads`` that refuses a key given twice in an object (the standard
library keeps the last one silently; the YAML reader refuses the same file) and reports a document that is not
JSON, or holds an integer too long to convert, as one error naming the file, never a ``ValueError``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.errors import ConfigError, HarnessError


class _DuplicateKey(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(f"key '{key}' is given twice")
        self.key = key


def _unique_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def load_json_text(text: str, source: str | Path | None, error: type[HarnessError] = ConfigError) -> Any:
    """The JSON document ``text`` (of the file ``source``); ``error`` naming the file (and the key given twice, or
    the line and column of a syntax error)."""
    try:
        return json.loads(text, object_pairs_hook=_unique_object)
    except _DuplicateKey as exc:
        raise error(str(exc), file=source, field=exc.key, expected="each key once") from None
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", file=source) from None
    except ValueError as exc:  # an integer beyond sys.get_int_max_str_digits() digits
        raise error(f"not readable JSON: {str(exc).split(';')[0]}", file=source) from None
