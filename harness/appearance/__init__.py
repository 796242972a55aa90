"""The paper's visual appearance statistics (Garforth & Webb, Methods III-D): per frame, incremental, cached.

The names below are loaded on first use, so that importing a light submodule (``harness.appearance.crop``,
which the CLI needs for its choices) does not import OpenCV and the dataset readers.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from harness.appearance.cache import cache_key, cached_statistics
    from harness.appearance.crop import Crop
    from harness.appearance.names import COLUMNS, STATISTICS
    from harness.appearance.pipeline import AppearanceResult, run_appearance, stream_statistics
    from harness.appearance.settings import CONVENTIONS, AppearanceSettings, kept_frames
    from harness.appearance.table import (
        AppearanceTable,
        join_by_timestamp,
        read_appearance_csv,
        write_appearance_csv,
    )
    from harness.appearance.tracker import AppearanceTracker, FrameStats

_HOME = {
    "cache_key": "cache",
    "cached_statistics": "cache",
    "AppearanceResult": "pipeline",
    "run_appearance": "pipeline",
    "stream_statistics": "pipeline",
    "CONVENTIONS": "settings",
    "AppearanceSettings": "settings",
    "Crop": "crop",
    "kept_frames": "settings",
    "AppearanceTable": "table",
    "join_by_timestamp": "table",
    "read_appearance_csv": "table",
    "write_appearance_csv": "table",
    "COLUMNS": "names",
    "STATISTICS": "names",
    "AppearanceTracker": "tracker",
    "FrameStats": "tracker",
}

__all__ = [
    "COLUMNS",
    "CONVENTIONS",
    "STATISTICS",
    "AppearanceResult",
    "AppearanceSettings",
    "AppearanceTable",
    "AppearanceTracker",
    "Crop",
    "FrameStats",
    "cache_key",
    "cached_statistics",
    "join_by_timestamp",
    "kept_frames",
    "read_appearance_csv",
    "run_appearance",
    "stream_statistics",
    "write_appearance_csv",
]


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'harness.appearance' has no attribute '{name}'")
    return getattr(importlib.import_module(f"harness.appearance.{module}"), name)
