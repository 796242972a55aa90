"""Synthetic forest generator: procedural world, camera motion, CPU ray-cast rendering, simulated GPS, writer.

Public API: :func:`make_params` / :class:`SynthParams` (presets ``forest``, ``forest_calm``, ``trail``, ``survey``,
``sideways``, ``trail_long``; ``street``, a structured scene of facades), :func:`generate` (canonical layout),
:func:`ensure_dataset` and :data:`CATALOG_NAMES` (the embedded datasets).

The names below are loaded on first use, so that importing a light submodule (``harness.synth.preset_table``, which
the CLI lists) does not import the renderer, OpenCV and the dataset readers.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from harness.synth.catalog import CATALOG_NAMES, catalog_params, ensure_dataset
    from harness.synth.generate import generate, ground_truth, make_renderer, render_frames
    from harness.synth.presets import PRESET_NAMES, PRESETS, SynthParams, make_params

_HOME = {
    "CATALOG_NAMES": "catalog",
    "catalog_params": "catalog",
    "ensure_dataset": "catalog",
    "generate": "generate",
    "ground_truth": "generate",
    "make_renderer": "generate",
    "render_frames": "generate",
    "PRESET_NAMES": "presets",
    "PRESETS": "presets",
    "SynthParams": "presets",
    "make_params": "presets",
}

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


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'harness.synth' has no attribute '{name}'")
    return getattr(importlib.import_module(f"harness.synth.{module}"), name)
