"""Figures of the sweep report (matplotlib, Agg backend; the caller selects it before importing pyplot).

Top-down trajectories follow the paper's Fig. 2: the reference (ground truth, or the GPS track in local ENU metres)
and every run's tracked segments, each segment Sim(3)-aligned on its own onto the reference with
:func:`harness.traj.tracking.segmented_ate` (a monocular reset starts a new scale), in the plane of the
reference's two widest axes (east/north for GPS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import HarnessError
from harness.experiments.palette import ARM_COLOURS, INCORRECT_COLOUR, STATE_COLOURS, STATE_ORDER, wrap_label
from harness.experiments.runframes import align_segments
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory


@dataclass
class Track:
    """One run's aligned segments ((M,3) positions each, in the reference frame) for the top-down plot."""

    arm_id: str
    repeat: int
    segments: list[np.ndarray] = field(default_factory=list)
    note: str = ""


def aligned_track(arm_id: str, repeat: int, frames: FrameTable, reference: Trajectory | None) -> Track:
    """The run's tracked segments aligned onto ``reference`` (unaligned raw positions when there is none)."""
    t = frames
    valid = t.valid
    track = Track(arm_id, repeat)
    if not valid.any():
        track.note = f"{arm_id} #{repeat}: no tracked frame"
        return track
    if reference is None:
        track.segments = [t.positions[valid]]
        return track
    try:
        track.segments = [seg.positions for seg in align_segments(frames, reference)]
    except HarnessError as exc:
        track.note = f"{arm_id} #{repeat}: {exc.message}"
        return track
    if not track.segments:
        track.note = f"{arm_id} #{repeat}: no segment could be aligned"
    return track


def plane_axes(points: np.ndarray, kind: str) -> tuple[int, int]:
    if kind.startswith("GPS") or len(points) < 2:
        return 0, 1
    extent = np.ptp(points, axis=0)
    a, b = sorted(np.argsort(extent)[-2:])
    return int(a), int(b)


def top_down(reference: Trajectory | None, kind: str, tracks: list[Track], title: str, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=100)
    all_pts = [s for t in tracks for s in t.segments]
    basis = reference.positions if reference is not None else (np.vstack(all_pts) if all_pts else np.zeros((0, 3)))
    i, j = plane_axes(basis, kind)
    if reference is not None:
        ax.plot(reference.positions[:, i], reference.positions[:, j], color="black", lw=2.2, label=kind, zorder=1)
        ax.plot(*reference.positions[0, [i, j]], marker="o", color="black", ms=6)
    arms = list(dict.fromkeys(t.arm_id for t in tracks))
    for t in tracks:
        colour = ARM_COLOURS[arms.index(t.arm_id) % len(ARM_COLOURS)]
        for k, seg in enumerate(t.segments):
            label = t.arm_id if (t is next(x for x in tracks if x.arm_id == t.arm_id) and k == 0) else None
            ax.plot(seg[:, i], seg[:, j], color=colour, lw=1.0, alpha=0.8, label=label, zorder=2)
    finish_top_down(fig, ax, kind, (i, j), f"{title}: top-down, each segment Sim(3)-aligned", path, fontsize=10)


def finish_top_down(fig: Any, ax: Any, kind: str, plane: tuple[int, int], title: str, path: Path,
                    fontsize: int = 9) -> None:
    """Label a top-down figure's axes (x, y, z in metres; E, N, U against GPS), keep metres equal on both, add the
    grid and legend, save it to ``path`` and close it."""
    import matplotlib.pyplot as plt

    names = "xyz" if not kind.startswith("GPS") else "ENU"
    ax.set_xlabel(f"{names[plane[0]]} [m]")
    ax.set_ylabel(f"{names[plane[1]]} [m]")
    ax.set_title(title, fontsize=fontsize)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def box_plot(data: dict[str, list[float]], metric: str, path: Path) -> None:
    import matplotlib.pyplot as plt

    labels = list(data)
    fig, ax = plt.subplots(figsize=(max(4.0, 1.3 * len(labels) + 1.5), 4.2), dpi=100)
    values = [data[k] if data[k] else [math.nan] for k in labels]
    ax.boxplot(values, tick_labels=[wrap_label(k) for k in labels], showfliers=False, widths=0.5,
               medianprops={"color": "black"})
    rng = np.random.default_rng(0)
    for x, vals in enumerate(values, start=1):
        v = np.asarray(vals, dtype=float)
        ax.scatter(x + rng.uniform(-0.12, 0.12, len(v)), v, s=14, color=ARM_COLOURS[0], alpha=0.8, zorder=3)
    ax.set_ylabel(metric)
    ax.set_title(f"{metric} per arm", fontsize=10)
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def loss_indices(frames: FrameTable) -> np.ndarray:
    """Positions of the frames where the run lost track: a frame without a valid pose right after one with."""
    v = np.asarray(frames.valid, dtype=bool)
    return np.flatnonzero(v[:-1] & ~v[1:]) + 1 if len(v) > 1 else np.zeros(0, dtype=np.int64)


def _strip(ax: Any, edges: np.ndarray, codes: np.ndarray, colours: list[str], label: str) -> None:
    """One row of coloured cells over time, ``codes`` (N,) indexing ``colours``."""
    from matplotlib.colors import ListedColormap

    ax.pcolormesh(edges, [0.0, 1.0], codes[None, :].astype(float), cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=len(colours) - 0.5, shading="flat")
    ax.set_yticks([])
    ax.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)


def timeline(frames: FrameTable, title: str, path: Path, max_stats: int = 6,
             correct: np.ndarray | None = None) -> None:
    """State per frame as a colour strip, with ``correct`` (N,) bool a correctness strip beneath it (correct,
    tracked but not correct, not tracked), tracked points and the appearance statistics beneath, against one time
    axis (s from the first frame fed); dashed lines at map resets, dotted vermillion lines at every loss of track
    through every panel."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    t = frames
    time_s = t.timestamps_s - (t.timestamps_s[0] if len(t) else 0.0)
    stats = [(k, v) for k, v in frames.extra.items() if np.isfinite(v).any()][:max_stats]
    strips = 1 if correct is None else 2
    heights = [0.6] * strips + [1.0] * (1 + len(stats))
    fig, axes = plt.subplots(len(heights), 1, figsize=(8.0, 1.1 + 0.85 * sum(heights)), dpi=100, sharex=True,
                             gridspec_kw={"height_ratios": heights})
    edges = _edges(time_s)
    codes = np.array([STATE_ORDER.index(x) if x in STATE_ORDER else len(STATE_ORDER) for x in t.state.astype(str)])
    _strip(axes[0], edges, codes, [STATE_COLOURS[s] for s in STATE_ORDER] + ["#F0E442"], "state")
    handles = [Patch(color=STATE_COLOURS[s], label=s) for s in STATE_ORDER]
    if correct is not None:
        kind = np.where(np.asarray(correct, dtype=bool), 0, np.where(t.valid, 1, 2))
        _strip(axes[1], edges, kind, [STATE_COLOURS["ok"], INCORRECT_COLOUR, "#FFFFFF"], "correct")
        handles.append(Patch(color=INCORRECT_COLOUR, label="tracked, not correct"))
    axes[0].set_title(title, fontsize=10, pad=16)
    axes[0].legend(handles=handles, ncol=6, fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0),
                   frameon=False, handlelength=1.2, columnspacing=1.0)
    resets = np.flatnonzero(np.diff(t.segment) > 0) + 1 if len(t) > 1 else np.zeros(0, dtype=np.int64)
    first = strips
    axes[first].plot(time_s, t.n_tracked_points, color="#333333", lw=0.9)
    axes[first].set_ylabel("tracked\npoints", rotation=0, ha="right", va="center", fontsize=8)
    for ax, (name, values) in zip(axes[first + 1:], stats):
        ax.plot(time_s, values, lw=0.9, color=ARM_COLOURS[0])
        ax.set_ylabel(name.replace("_", "\n", 1), rotation=0, ha="right", va="center", fontsize=8)
    for ax in axes:
        for k in resets:
            ax.axvline(time_s[k], color="black", lw=1.0, ls="--")
        for k in loss_indices(frames):
            ax.axvline(time_s[k], color=STATE_COLOURS["lost"], lw=1.2, ls=":")
    for ax in axes[first:]:
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("time from first frame fed [s]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _edges(time_s: np.ndarray) -> np.ndarray:
    if len(time_s) == 0:
        return np.zeros(1)
    if len(time_s) == 1:
        return np.array([time_s[0] - 0.5, time_s[0] + 0.5])
    mid = (time_s[1:] + time_s[:-1]) / 2
    return np.concatenate([[2 * time_s[0] - mid[0]], mid, [2 * time_s[-1] - mid[-1]]])
