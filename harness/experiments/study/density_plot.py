"""Figures of the paper's remaining findings (matplotlib, Agg, PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

#: Cells of the top-down density grid along the longer side of the extent.
DENSITY_BINS = 60


def density_figure(path_xyz: np.ndarray, panels: Sequence[tuple[str, np.ndarray, int]], title: str,
                   path: Path) -> None:
    """One panel per (title, aligned points (N,3) m, points in the map): a top-down histogram of map points per
    m² (one log colour scale for all panels; a sample of the map is weighted up to the map's size) over the
    reference path (M,3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    ref = np.asarray(path_xyz, dtype=np.float64)[:, :2]
    clouds = [p[:, :2] for _, p, _ in panels]
    box = np.vstack([np.percentile(c, [1, 99], axis=0) for c in clouds if len(c)] + [ref.min(0), ref.max(0)])
    lo, hi = box.min(0), box.max(0)
    side = max(float((hi - lo).max()), 1.0) / DENSITY_BINS
    lo, hi = lo - 2 * side, hi + 2 * side
    edges = [np.arange(lo[k], hi[k] + side, side) for k in range(2)]
    grids = []
    for _, pts, n in panels:
        grid, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=edges)
        grids.append(np.where(grid > 0, grid * n / max(len(pts), 1) / side**2, np.nan).T)
    finite = np.concatenate([g[np.isfinite(g)] for g in grids])
    norm = None
    if len(finite):
        norm = LogNorm(vmin=float(finite.min()), vmax=float(max(finite.max(), 1.01 * finite.min())))
    fig, axes = plt.subplots(1, len(panels), figsize=(max(5.0, 4.4 * len(panels)), 4.4), dpi=100, squeeze=False)
    for ax, (label, _, _), density in zip(axes[0], panels, grids):
        im = ax.pcolormesh(edges[0], edges[1], density, norm=norm, cmap="magma", shading="flat")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02).set_label("points per m²", fontsize=7)
        ax.plot(ref[:, 0], ref[:, 1], color="#1f77b4", lw=1.0)
        ax.set_title(label, fontsize=9)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (east) [m]", fontsize=8)
        ax.set_ylabel("y (north) [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
