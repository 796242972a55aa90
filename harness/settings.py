"""Where the harness keeps data: the data root, the cache and the default output root, and the rule that tells a
path from a name that resolves under them."""

from __future__ import annotations

import os
from pathlib import Path


def _env_dir(variable: str) -> Path | None:
    """The folder environment variable ``variable`` names (None when unset or empty); ConfigError naming the
    variable when it names something that is not a folder."""
    env = os.environ.get(variable)
    if not env:
        return None
    path = Path(env).expanduser()
    if path.exists() and not path.is_dir():
        from harness.errors import ConfigError

        raise ConfigError(f"the environment variable {variable} names {path}, which is not a folder",
                          field=variable, expected="a folder",
                          hint=f"unset {variable} or point it at a folder")  # fmt: skip
    return path


def cache_root() -> Path:
    """Cache for generated data and vocabularies: ``$HARNESS_CACHE`` or ``~/.cache/harness``."""
    return _env_dir("HARNESS_CACHE") or Path.home() / ".cache" / "harness"


def data_root() -> Path:
    """Root of prepared datasets: ``$HARNESS_DATA`` or ``<cache_root>/datasets``."""
    return _env_dir("HARNESS_DATA") or cache_root() / "datasets"


def runs_root() -> Path:
    """Default output root for runs and sweeps: ``$HARNESS_RUNS`` or ``./runs``."""
    return _env_dir("HARNESS_RUNS") or Path.cwd() / "runs"


def names_a_path(value: str | Path) -> bool:
    """Whether a user's entry (a dataset, a failure map) is a path rather than a name: a ``Path``, or text with a
    separator or a leading '.' or '~'. A bare file name is a name; write ``./clip.mp4`` for a file here."""
    if isinstance(value, Path):
        return True
    return "/" in value or "\\" in value or value.startswith((".", "~"))
