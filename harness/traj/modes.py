"""The trajectory toolkit's choices (alignment, RPE delta unit), in a module light enough for the CLI to import."""

from __future__ import annotations

from enum import Enum


class AlignMode(str, Enum):
    """How the estimate is brought into the reference frame before the errors are computed."""

    none = "none"
    se3 = "se3"  # Umeyama, rotation + translation
    sim3 = "sim3"  # Umeyama with scale (monocular)
    posyaw = "posyaw"  # rotation about gravity (z) + translation, optional scale
    origin = "origin"  # first estimate pose onto the first reference pose
    scale = "scale"  # Umeyama scale only (evo's -s without -a)


class DeltaUnit(str, Enum):
    """Unit of the RPE pair distance: frames, or metres travelled."""

    frames = "frames"
    m = "m"
