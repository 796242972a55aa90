"""The paper's visual appearance statistics (Garforth & Webb, Methods III-D): per frame, incremental, cached."""

from harness.appearance.cache import cache_key, cached_statistics
from harness.appearance.pipeline import AppearanceResult, run_appearance, stream_statistics
from harness.appearance.settings import CONVENTIONS, AppearanceSettings, Crop, kept_frames
from harness.appearance.table import AppearanceTable, join_by_timestamp, read_appearance_csv, write_appearance_csv
from harness.appearance.tracker import COLUMNS, STATISTICS, AppearanceTracker, FrameStats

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
