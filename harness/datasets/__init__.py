"""Image sequences: the Sequence model, one reader per source format, and the catalog of named datasets.

``open_sequence(name_or_path, **options)`` is the one entry point: a catalog name or a path in any supported
layout (see :data:`harness.datasets.formats.FORMATS`).
"""

from __future__ import annotations

from harness.datasets.catalog import CATALOG, open_sequence
from harness.datasets.fetch import fetch_dataset
from harness.datasets.formats import FORMATS, detect_format
from harness.datasets.info import dataset_info
from harness.datasets.prepare import prepare_dataset
from harness.datasets.sequence import Frame, FrameSource, Sequence

__all__ = [
    "CATALOG",
    "FORMATS",
    "Frame",
    "FrameSource",
    "Sequence",
    "dataset_info",
    "detect_format",
    "fetch_dataset",
    "open_sequence",
    "prepare_dataset",
]
