"""The crop choice of the appearance statistics, in a module that imports no more than the standard library (the
CLI offers it as an option's choices)."""

from __future__ import annotations

from enum import Enum


class Crop(str, Enum):
    """Which part of each grey frame the statistics see (the paper cropped the top half to remove the sky)."""

    none = "none"
    top_half = "top-half"
    bottom_half = "bottom-half"
