"""Figures of the paper study (matplotlib, Agg backend; the caller selects it before importing pyplot): the
out-and-back legs and the map points top-down (the paper's Fig. 2b and 2c), the cumulative curves over scenes and
the spread within a scene."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.experiments.palette import ARM_COLOURS, wrap_label
from harness.types.trajectory import Trajectory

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
    axes[0].set_yticks(range(len(groups)), [wrap_label(g[0]) for g in groups], fontsize=6)
    axes[0].invert_yaxis()
    fig.suptitle("spread within a scene: each system's reruns of one scene", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
