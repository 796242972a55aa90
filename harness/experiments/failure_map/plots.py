"""Figures of the failure map (matplotlib, Agg backend; the caller selects it before importing pyplot).

- ``heatmap_controls.png``: median tracked fraction over repeats per (lighting, wind), one panel per arm (a system,
  or a system at one compared value), every cell annotated with the median and the number of usable runs;
- ``heatmap_compare.png`` (maps that compare a parameter): per system, the ok rate of B minus that of A per
  (lighting, wind), annotated with the ok counts and both p-values, framed where B beats A significantly on both;
- ``tracked_vs_appearance.png``: tracked fraction of every run (dots) and the median per sequence (diamonds)
  against the sequence's median luminance change, KL divergence and Laplacian variance, one row per system;
- ``appearance_plane.png``: the sequences placed by their measured median luminance change and KL divergence,
  coloured by median tracked fraction (a heat map over the measured statistics rather than the controls);
- ``loss_model_<system>.png``: forest plot of the per-frame loss model (standardised coefficient, 95 % interval).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from harness.appearance.names import LABELS
from harness.experiments.document import slug
from harness.experiments.failure_map.grid import (
    SEQUENCE_STATS,
    Cell,
    CellComparison,
    FailureMapConfig,
    RunSummary,
    SequenceSummary,
    usable,
)

CMAP = "viridis"
COMPARE_FIGURE = "heatmap_compare.png"
STAT_LABELS = {name: f"median {label}" for name, label in LABELS.items()}


def forest_plot_name(system: str) -> str:
    """File name of a system's forest plot under figures/."""
    return f"loss_model_{slug(system)}.png"


def draw_all(
    config: FailureMapConfig, sequences: list[SequenceSummary], runs: list[RunSummary], cells: list[Cell],
    comparisons: list[CellComparison], models: dict[str, dict[str, Any]], fig_dir: Path,
) -> list[Path]:
    """Every figure into ``fig_dir``; returns their paths in document order."""
    figures = [heatmap_controls(config, cells, fig_dir / "heatmap_controls.png")]
    if comparisons:
        figures.append(heatmap_compare(config, comparisons, fig_dir / COMPARE_FIGURE))
    figures += [
        tracked_vs_appearance(config, sequences, runs, cells, fig_dir / "tracked_vs_appearance.png"),
        appearance_plane(config, sequences, cells, fig_dir / "appearance_plane.png"),
    ]
    for system, model in models.items():
        if "effects" in model:
            figures.append(forest_plot(system, model, fig_dir / forest_plot_name(system)))
    return figures


def heatmap_controls(config: FailureMapConfig, cells: list[Cell], path: Path) -> Path:
    import matplotlib.pyplot as plt

    lights, winds = list(config.lighting), list(config.wind)
    labels = [arm.label for arm in config.arms()]
    n = len(labels)
    fig, axes = plt.subplots(1, n, figsize=(1.2 + (0.9 * len(lights) + 1.2) * n, 1.6 + 0.75 * len(winds)), dpi=100,
                             squeeze=False)  # fmt: skip
    image = None
    for ax, system in zip(axes[0], labels):
        grid = np.full((len(winds), len(lights)), np.nan)
        counts = np.zeros_like(grid, dtype=int)
        for c in cells:
            if c.arm == system:
                i, j = winds.index(c.wind), lights.index(c.lighting)
                grid[i, j] = np.nan if c.median is None else c.median
                counts[i, j] = len(c.tracked)
        image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", cmap=CMAP, vmin=0.0, vmax=1.0, aspect="auto")
        ax.set_facecolor("#d9d9d9")
        for i in range(len(winds)):
            for j in range(len(lights)):
                v = grid[i, j]
                text = "–" if math.isnan(v) else f"{v:.2f}"
                colour = "black" if (not math.isnan(v) and v > 0.6) else "white"
                ax.text(j, i, f"{text}\nn={counts[i, j]}", ha="center", va="center", fontsize=8, color=colour)
        ax.set_xticks(range(len(lights)), [f"{v:g}" for v in lights])
        ax.set_yticks(range(len(winds)), [f"{v:g}" for v in winds])
        ax.set_xlabel("lighting (change of light, 0..1)")
        ax.set_ylabel("wind (foliage motion, 0..1)")
        ax.set_title(f"{system}: median tracked fraction\npreset {config.preset}, {config.repeats} repeat(s) per cell",
                     fontsize=9)  # fmt: skip
    if image is not None:
        fig.colorbar(image, ax=list(axes[0]), shrink=0.85, label="tracked fraction")
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def heatmap_compare(config: FailureMapConfig, comparisons: list[CellComparison], path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    lights, winds = list(config.lighting), list(config.wind)
    param = config.compare_param
    value_a, value_b = config.compare_values
    n = len(config.systems)
    fig, axes = plt.subplots(1, n, figsize=(1.2 + (1.1 * len(lights) + 1.2) * n, 1.8 + 0.85 * len(winds)), dpi=100,
                             squeeze=False)  # fmt: skip
    image = None
    for ax, system in zip(axes[0], config.systems):
        grid = np.full((len(winds), len(lights)), np.nan)
        for c in comparisons:
            v = c.verdict
            if v.system != system:
                continue
            i, j = winds.index(c.wind), lights.index(c.lighting)
            if v.n_a and v.n_b:
                grid[i, j] = v.ok_b / v.n_b - v.ok_a / v.n_a
            text = (f"ok {v.ok_a}/{v.n_a} vs {v.ok_b}/{v.n_b}\nFisher p {v.fisher_p:.3g} (Holm {v.fisher_p_holm:.2g})"
                    f"\nMW p {v.mannwhitney_p:.3g} (Holm {v.mannwhitney_p_holm:.2g})")
            ax.text(j, i, text, ha="center", va="center", fontsize=7)
            if c.holds:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="black", lw=2.5))
        image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", cmap="RdBu", vmin=-1.0, vmax=1.0, aspect="auto")
        ax.set_facecolor("#d9d9d9")
        ax.set_xticks(range(len(lights)), [f"{v:g}" for v in lights])
        ax.set_yticks(range(len(winds)), [f"{v:g}" for v in winds])
        ax.set_xlabel("lighting (change of light, 0..1)")
        ax.set_ylabel("wind (foliage motion, 0..1)")
        ax.set_title(f"{system}: ok rate {param}={value_b} minus {param}={value_a}\nframed: both tests Holm p < "
                     f"{config.alpha:g} and B ahead", fontsize=9)  # fmt: skip
    if image is not None:
        fig.colorbar(image, ax=list(axes[0]), shrink=0.85, label="difference of ok rates (B - A)")
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def tracked_vs_appearance(
    config: FailureMapConfig, sequences: list[SequenceSummary], runs: list[RunSummary], cells: list[Cell],
    path: Path,
) -> Path:
    import matplotlib.pyplot as plt

    by_name = {s.name: s for s in sequences}
    labels = [arm.label for arm in config.arms()]
    n = len(labels)
    fig, axes = plt.subplots(n, len(SEQUENCE_STATS), figsize=(4.0 * len(SEQUENCE_STATS), 3.2 * n), dpi=100,
                             squeeze=False)  # fmt: skip
    rng = np.random.default_rng(0)
    for row, system in enumerate(labels):
        for col, stat in enumerate(SEQUENCE_STATS):
            ax = axes[row][col]
            mine = [r for r in runs if r.arm == system and usable(r) and r.tracked_fraction is not None]
            xs = np.array([by_name[r.sequence].median(stat) for r in mine])
            ys = np.array([r.tracked_fraction for r in mine], dtype=float)
            if len(xs):
                span = np.nanmax(xs) - np.nanmin(xs) if np.isfinite(xs).any() else 0.0
                jitter = rng.uniform(-0.01, 0.01, len(xs)) * (span or 1.0)
                ax.scatter(xs + jitter, ys, s=12, color="#7f7f7f", alpha=0.6, label="run")
            cx = [by_name[c.sequence].median(stat) for c in cells if c.arm == system and c.median is not None]
            cy = [c.median for c in cells if c.arm == system and c.median is not None]
            cc = [c.lighting for c in cells if c.arm == system and c.median is not None]
            if cx:
                sc = ax.scatter(cx, cy, s=48, marker="D", c=cc, cmap="plasma", vmin=0, vmax=1, edgecolors="black",
                                linewidths=0.6, label="median per sequence", zorder=3)  # fmt: skip
                if col == len(SEQUENCE_STATS) - 1:
                    fig.colorbar(sc, ax=ax, label="lighting of the sequence")
            finite = xs[np.isfinite(xs)] if len(xs) else xs
            if stat == "laplacian_var" and len(finite) and finite.min() > 0 and finite.max() / finite.min() >= 10:
                ax.set_xscale("log")  # a decade or more apart (e.g. blurred vs sharp presets)
            ax.set_ylim(-0.04, 1.04)
            ax.set_xlabel(STAT_LABELS.get(stat, stat))
            ax.set_ylabel("tracked fraction")
            ax.set_title(system, fontsize=10)
            ax.grid(True, alpha=0.3)
            if row == 0 and col == 0:
                ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def appearance_plane(
    config: FailureMapConfig, sequences: list[SequenceSummary], cells: list[Cell], path: Path
) -> Path:
    import matplotlib.pyplot as plt

    by_name = {s.name: s for s in sequences}
    labels = [arm.label for arm in config.arms()]
    n = len(labels)
    fig, axes = plt.subplots(1, n, figsize=(5.0 * n + 1.0, 4.2), dpi=100, squeeze=False)
    image = None
    for ax, system in zip(axes[0], labels):
        mine = [c for c in cells if c.arm == system]
        x = [by_name[c.sequence].median("luminance_change") for c in mine]
        y = [by_name[c.sequence].median("kl_divergence") for c in mine]
        v = [np.nan if c.median is None else c.median for c in mine]
        image = ax.scatter(x, y, c=v, cmap=CMAP, vmin=0, vmax=1, s=160, marker="s", edgecolors="black",
                           linewidths=0.6, plotnonfinite=True)  # fmt: skip
        for c, xi, yi in zip(mine, x, y):
            ax.annotate(f"L{c.lighting:g} W{c.wind:g}", (xi, yi), textcoords="offset points", xytext=(6, 5),
                        fontsize=7)  # fmt: skip
        ax.set_xlabel(STAT_LABELS["luminance_change"])
        ax.set_ylabel(STAT_LABELS["kl_divergence"])
        ax.set_title(f"{system}: tracked fraction over measured statistics", fontsize=10)
        ax.grid(True, alpha=0.3)
    if image is not None:
        fig.colorbar(image, ax=list(axes[0]), label="median tracked fraction")
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def forest_plot(system: str, model: dict[str, Any], path: Path) -> Path:
    """Standardised coefficients (log-odds of a loss within the horizon per SD), ranked, with 95 % intervals:
    thick = the model's interval (cluster bootstrap over runs), thin = Wald for reference."""
    import matplotlib.pyplot as plt

    effects = sorted(model["effects"], key=lambda e: e["rank"], reverse=True)  # rank 1 on top
    fig, ax = plt.subplots(figsize=(6.8, 0.9 + 0.45 * len(effects)), dpi=100)
    ys = np.arange(len(effects))
    for y, e in zip(ys, effects):
        colour = "#d62728" if e["excludes_zero"] else "#1f77b4"
        ax.plot([e["wald_low"], e["wald_high"]], [y + 0.18, y + 0.18], color="#9e9e9e", lw=1.0)
        ax.plot([e["ci_low"], e["ci_high"]], [y, y], color=colour, lw=2.6)
        ax.plot(e["coef"], y, "o", color=colour, ms=6)
    ax.axvline(0.0, color="black", lw=0.8)
    ax.set_yticks(ys, [f"{e['rank']}. {e['statistic']}" for e in effects])
    ax.set_xlabel(f"log-odds of losing track within {model['horizon']} frames per SD "
                  f"(mean over t-{model['window']}..t)")  # fmt: skip
    ax.set_title(f"{system}: {model['n_events']} losses in {model['n_rows']} at-risk frames of {model['n_runs']} runs",
                 fontsize=9)  # fmt: skip
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
