"""Synthetic forest generator: procedural world, camera motion, CPU ray-cast rendering, simulated GPS, writer.

Public API: :func:`make_params` / :class:`SynthParams` (presets ``forest``, ``forest_calm``, ``trail``, ``survey``,
``sideways``, ``trail_long``; ``street``, a structured scene of facades), :func:`generate` (canonical layout),
:func:`ensure_dataset` and :data:`CATALOG_NAMES` (the embedded datasets).
"""

from harness.synth.embedded import CATALOG_NAMES, catalog_params, ensure_dataset
from harness.synth.generate import generate, ground_truth, make_renderer, render_frames
from harness.synth.presets import PRESET_NAMES, PRESETS, SynthParams, make_params

__all__ = [
    "CATALOG_NAMES",
    "PRESETS",
    "PRESET_NAMES",
    "SynthParams",
    "catalog_params",
    "ensure_dataset",
    "generate",
    "ground_truth",
    "make_params",
    "make_renderer",
    "render_frames",
]
