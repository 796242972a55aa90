"""The paper's visual appearance statistics (Garforth & Webb, Methods III-D): per frame, incremental, cached."""

from harness.appearance.cache import cache_key, cached_statistics
from harness.appearance.pipeline import AppearanceResult, kept_frames, run_appearance, stream_statistics
from harness.appearance.settings import CONVENTIONS, AppearanceSettings, Crop
from harness.appearance.table import AppearanceTable, join_by_timestamp, read_frames_csv, write_frames_csv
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
    "read_frames_csv",
    "run_appearance",
    "stream_statistics",
    "write_frames_csv",
]
