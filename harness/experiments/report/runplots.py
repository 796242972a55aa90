"""The run page's top-down figure: one run against the reference (ground truth, or GPS in local ENU metres),
each tracked segment Sim(3)-aligned on its own (:func:`harness.experiments.runframes.align_segments`),
correct and incorrect frames in two colours and the frames without a pose marked on the reference at their time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from harness.experiments.palette import ARM_COLOURS, INCORRECT_COLOUR, STATE_COLOURS
from harness.experiments.report.plots import finish_top_down, plane_axes
from harness.experiments.runframes import align_segments
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory


def _reference_at(reference: Trajectory, times_s: np.ndarray) -> np.ndarray:
    """(K,3) reference positions linearly interpolated at ``times_s`` (clamped to its span), metres."""
    t = reference.timestamps_s
    return np.stack([np.interp(times_s, t, reference.positions[:, a]) for a in range(3)], axis=1)


def run_top_down(frames: FrameTable, reference: Trajectory | None, kind: str, correct: np.ndarray | None,
                 title: str, path: Path) -> str:
    """Draw the figure to ``path``; returns a note ("" or why nothing is aligned)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 5.2), dpi=100)
    valid = np.asarray(frames.valid, dtype=bool)
    note = ""
    segments: list[tuple[np.ndarray, np.ndarray]] = []  # (mask over frames, aligned (M,3) positions)
    if reference is not None and valid.any():
        try:
            segments = [(s.mask, s.positions) for s in align_segments(frames, reference)]
        except HarnessError as exc:
            note = exc.message
    elif valid.any():
        segments = [(valid, frames.positions[valid])]
    basis = reference.positions if reference is not None else frames.positions[valid]
    i, j = plane_axes(basis if len(basis) else np.zeros((0, 3)), kind)
    if reference is not None:
        ax.plot(reference.positions[:, i], reference.positions[:, j], color="black", lw=1.8, label=kind, zorder=1)
        ax.plot(*reference.positions[0, [i, j]], marker="o", color="black", ms=6)
    ok = np.zeros(len(frames), dtype=bool) if correct is None else np.asarray(correct, dtype=bool)
    labelled: set[str] = set()
    for mask, pos in segments:
        ax.plot(pos[:, i], pos[:, j], color=ARM_COLOURS[0], lw=0.9, alpha=0.8, zorder=2,
                label=None if "est" in labelled else "estimate (aligned)")
        labelled.add("est")
        if correct is not None:
            good = ok[mask]
            for sel, colour, label in ((good, STATE_COLOURS["ok"], "correct"), (~good, INCORRECT_COLOUR,
                                                                               "tracked, not correct")):
                if sel.any():
                    ax.scatter(pos[sel, i], pos[sel, j], s=9, color=colour, zorder=3,
                               label=None if label in labelled else label)
                    labelled.add(label)
    lost = ~valid
    if reference is not None and lost.any():
        at = _reference_at(reference, frames.timestamps_s[lost])
        ax.scatter(at[:, i], at[:, j], marker="x", s=16, color=STATE_COLOURS["lost"], zorder=4,
                   label="no pose (where the camera was)")
    if not segments:
        note = note or "no tracked segment to draw"
        ax.text(0.5, 0.92, note, transform=ax.transAxes, ha="center", color=STATE_COLOURS["lost"], fontsize=8)
    finish_top_down(fig, ax, kind, (i, j), title, path)
    return note
