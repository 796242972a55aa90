"""Where the harness keeps data: the data root, the cache and the default output root, and the rule that tells a
path from a name that resolves under them."""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    """Cache for generated data and vocabularies: ``$HARNESS_CACHE`` or ``~/.cache/harness``."""
    env = os.environ.get("HARNESS_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "harness"


def data_root() -> Path:
    """Root of prepared datasets: ``$HARNESS_DATA`` or ``<cache_root>/datasets``."""
    env = os.environ.get("HARNESS_DATA")
    return Path(env).expanduser() if env else cache_root() / "datasets"


def runs_root() -> Path:
    """Default output root for runs and sweeps: ``$HARNESS_RUNS`` or ``./runs``."""
    env = os.environ.get("HARNESS_RUNS")
    return Path(env).expanduser() if env else Path.cwd() / "runs"


def names_a_path(value: str | Path) -> bool:
    """Whether a user's entry (a dataset, a failure map) is a path rather than a name: a ``Path``, or text with a
    separator or a leading '.' or '~'. A bare file name is a name; write ``./clip.mp4`` for a file here."""
    if isinstance(value, Path):
        return True
    return "/" in value or "\\" in value or value.startswith((".", "~"))
