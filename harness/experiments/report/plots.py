"""Figures of the sweep report (matplotlib, Agg backend; the caller selects it before importing pyplot).

Top-down trajectories follow the paper's Fig. 2: the reference (ground truth, or the GPS track in local ENU metres)
and every run's tracked segments, each segment Sim(3)-aligned on its own onto the reference with
:func:`harness.traj.tracking.segmented_ate` (a monocular reset starts a new scale), in the plane of the
reference's two widest axes (east/north for GPS).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import HarnessError
from harness.experiments.report.runframes import align_segments
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

#: Okabe & Ito's colour-blind-safe palette (Color Universal Design), in their order.
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#000000")
#: Per-frame tracking states, one colour each from :data:`OKABE_ITO` (grey for "not yet"), the same on every
#: figure and page: ok bluish green, recently_lost orange, lost vermillion.
STATE_COLOURS = {"ok": "#009E73", "recently_lost": "#E69F00", "lost": "#D55E00", "not_initialised": "#999999",
                 "not_processed": "#000000"}
#: A tracked frame whose aligned position is off the path (not correct): reddish purple.
INCORRECT_COLOUR = "#CC79A7"
#: Arm colours of the multi-run figures: Okabe-Ito from blue on.
ARM_COLOURS = ("#0072B2", "#E69F00", "#56B4E9", "#009E73", "#D55E00", "#CC79A7", "#F0E442", "#000000")
STATE_ORDER = ("not_initialised", "ok", "recently_lost", "lost", "not_processed")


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
    ax.boxplot(values, tick_labels=[_wrap(k) for k in labels], showfliers=False, widths=0.5,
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


def _wrap(label: str) -> str:
    return label.replace("/", "/\n")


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


# -- study figures (harness.experiments.study.build) ----------------------------------------------------------------

LEG_COLOURS = {"outbound": "#0072B2", "return": "#E69F00"}


@dataclass
class LegPanel:
    """One system's runs for :func:`legs_top_down`: (outbound (M,3), return (K,3)) positions per aligned segment,
    in the reference frame (metres)."""

    title: str
    legs: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


@dataclass
class CloudPanel:
    """One system's aligned map points ((N,3) metres, reference frame) for :func:`clouds_top_down`; None: no map."""

    title: str
    points: np.ndarray | None = None


def _panel_grid(n: int) -> tuple[int, int]:
    cols = min(3, max(1, n))
    return int(math.ceil(n / cols)), cols


def _ground(ax, reference: Trajectory | None, kind: str, gps_xyz: np.ndarray | None) -> None:
    if gps_xyz is not None and len(gps_xyz):
        ax.scatter(gps_xyz[:, 0], gps_xyz[:, 1], s=5, color="#7f7f7f", alpha=0.6, label="GPS", zorder=1)
    if reference is not None:
        ax.plot(reference.positions[:, 0], reference.positions[:, 1], color="black", lw=1.8, label=kind, zorder=2)
        ax.plot(*reference.positions[0, :2], marker="o", color="black", ms=5, zorder=2)


def legs_top_down(reference: Trajectory | None, kind: str, gps_xyz: np.ndarray | None, panels: list[LegPanel],
                  title: str, path: Path) -> None:
    """The paper's Fig. 2b: one panel per system on the ground plane (x east, y north): the reference, the GPS
    fixes and every run's aligned segments, outbound and return legs in two colours."""
    import matplotlib.pyplot as plt

    rows, cols = _panel_grid(len(panels))
    fig, axes = plt.subplots(rows, cols, figsize=(max(6.4, 4.6 * cols), 4.4 * rows), dpi=100, squeeze=False)
    for ax, panel in zip(axes.flat, panels):
        _ground(ax, reference, kind, gps_xyz)
        labelled: set[str] = set()
        for out, back in panel.legs:
            for leg, xyz in (("outbound", out), ("return", back)):
                if len(xyz) < 2:
                    continue
                ax.plot(xyz[:, 0], xyz[:, 1], color=LEG_COLOURS[leg], lw=0.9, alpha=0.75, zorder=3,
                        label=None if leg in labelled else leg)
                labelled.add(leg)
        if not panel.legs:
            ax.text(0.5, 0.5, "nothing tracked", transform=ax.transAxes, ha="center", va="center", color="#D55E00")
        ax.set_title(panel.title, fontsize=9)
        ax.set_xlabel("x (east) [m]", fontsize=8)
        ax.set_ylabel("y (north) [m]", fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="best")
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(textwrap.fill(title, 90), fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def clouds_top_down(reference: Trajectory | None, panels: list[CloudPanel], title: str, path: Path) -> None:
    """The paper's Fig. 2c seen from above: one panel per system, its aligned map points coloured by height (z)
    over the reference path; axis limits at the 1st-99th percentiles of the points and the path."""
    import matplotlib.pyplot as plt

    rows, cols = _panel_grid(len(panels))
    fig, axes = plt.subplots(rows, cols, figsize=(max(6.4, 4.6 * cols), 4.4 * rows), dpi=100, squeeze=False)
    for ax, panel in zip(axes.flat, panels):
        extent = [reference.positions[:, :2]] if reference is not None else []
        if panel.points is not None and len(panel.points):
            p = panel.points
            lo, hi = np.percentile(p[:, 2], [2, 98])
            sc = ax.scatter(p[:, 0], p[:, 1], c=np.clip(p[:, 2], lo, hi), s=1.0, cmap="viridis", alpha=0.7, zorder=1)
            fig.colorbar(sc, ax=ax, fraction=0.046, pad=0.02).set_label("z [m]", fontsize=7)
            extent.append(np.percentile(p[:, :2], [1, 99], axis=0))
            ax.set_title(f"{panel.title} ({len(p)} points)", fontsize=9)
        else:
            ax.text(0.5, 0.5, "no aligned map", transform=ax.transAxes, ha="center", va="center", color="#D55E00")
            ax.set_title(panel.title, fontsize=9)
        if reference is not None:
            ax.plot(reference.positions[:, 0], reference.positions[:, 1], color="black", lw=1.2, zorder=2)
        if extent:
            box = np.vstack(extent)
            pad = 0.05 * max(float(np.ptp(box[:, 0])), float(np.ptp(box[:, 1])), 1.0)
            ax.set_xlim(box[:, 0].min() - pad, box[:, 0].max() + pad)
            ax.set_ylim(box[:, 1].min() - pad, box[:, 1].max() + pad)
        ax.set_xlabel("x (east) [m]", fontsize=8)
        ax.set_ylabel("y (north) [m]", fontsize=8)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(textwrap.fill(f"{title}: map points, top-down, Sim(3)-aligned", 90), fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def cumulative_figure(title: str, arms: list[tuple[str, int, Sequence[float], Sequence[float]]], path: Path) -> None:
    """Two panels of cumulative curves over scenes (the TUM monoVO benchmark's way): per arm (label, number of
    scenes, per-scene correct fractions, per-scene ATEs in m), the fraction of its scenes with correct fraction
    >= x (NaN counts as 0) and with ATE <= x (a scene without an ATE never counts); steps at the values."""
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.2), dpi=100)
    finite_ate = [v for _, _, _, ate in arms for v in ate if math.isfinite(v)]
    top = max(finite_ate) * 1.05 if finite_ate else 1.0
    for k, (label, n, correct, ate) in enumerate(arms):
        colour = ARM_COLOURS[k % len(ARM_COLOURS)]
        c = np.sort(np.nan_to_num(np.asarray(correct, dtype=float), nan=0.0))[::-1]
        left.step(np.concatenate([[1.0], c, [0.0]]), np.concatenate([[0.0], np.arange(1, c.size + 1) / n,
                  [c.size / n]]), where="post", color=colour, label=f"{label} ({n})")  # fmt: skip
        a = np.sort(np.asarray([v for v in ate if math.isfinite(v)], dtype=float))
        right.step(np.concatenate([[0.0], a, [top]]), np.concatenate([[0.0], np.arange(1, a.size + 1) / n,
                   [a.size / n]]), where="post", color=colour, label=f"{label} ({n})")  # fmt: skip
    left.set_xlim(1.0, 0.0)
    left.set_xlabel("correct fraction x (decreasing)")
    left.set_ylabel("fraction of scenes with correct fraction >= x")
    right.set_xlim(0.0, top)
    right.set_xlabel("ATE Sim(3) x [m]")
    right.set_ylabel("fraction of scenes with ATE <= x")
    for ax in (left, right):
        ax.set_ylim(0.0, 1.02)
        ax.grid(True, alpha=0.3)
    left.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"{title}: cumulative over scenes (one value a scene: the median of its reruns)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def spread_figure(groups: list[tuple[str, Sequence[float], Sequence[float]]], path: Path) -> None:
    """Spread within a scene: per (arm, scene) label, each rerun's tracked fraction (left) and ATE in m (right) as
    dots on one row, joined by their range; NaN values left out."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.0, max(2.5, 0.35 * len(groups) + 1.2)), dpi=100, sharey=True)
    for ax, k, label in ((axes[0], 1, "tracked fraction"), (axes[1], 2, "ATE Sim(3) [m]")):
        for row, (_, tracked, ate) in enumerate(groups):
            values = [v for v in (tracked if k == 1 else ate) if math.isfinite(v)]
            if values:
                ax.plot([min(values), max(values)], [row, row], color="#999999", lw=1.0)
                ax.plot(values, [row] * len(values), "o", ms=4, color="#0072B2")
        ax.set_xlabel(label)
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_xlim(-0.02, 1.02)  # a fraction of frames
    axes[0].set_yticks(range(len(groups)), [_wrap(g[0]) for g in groups], fontsize=6)
    axes[0].invert_yaxis()
    fig.suptitle("spread within a scene: each system's reruns of one scene", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
