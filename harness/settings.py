"""Where the harness keeps data: the data root, the cache and the default output root."""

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
