"""The names of the appearance statistics: the one list every table, figure and model of them reads.

A statistic added here (and computed by :mod:`harness.appearance.measures`) reaches appearance.csv, frames.csv, the
comparison across datasets and the loss model's default features by itself.
"""

from __future__ import annotations

#: Columns of appearance.csv, in order.
COLUMNS: tuple[str, ...] = (
    "index",
    "timestamp",
    "luminance",
    "luminance_change",
    "contrast",
    "contrast_change",
    "kl_divergence",
    "laplacian_var",
    "sift_matches",
    "reprojected_mse",
)
#: The statistics (every column but index and timestamp).
STATISTICS: tuple[str, ...] = COLUMNS[2:]
#: The paper's Fig. 3 (primary statistics) and Fig. 4 (secondary statistics).
FIG3: tuple[str, ...] = ("luminance_change", "contrast_change", "kl_divergence", "laplacian_var")
FIG4: tuple[str, ...] = ("sift_matches", "reprojected_mse")
#: The statistics of the paper's figures, in its order: what frames are compared by (the levels, luminance and
#: contrast, are kept for the changes computed from them).
PAPER_STATISTICS: tuple[str, ...] = FIG3 + FIG4
#: Axis and table labels.
LABELS: dict[str, str] = {
    "luminance": "luminance",
    "luminance_change": "luminance change",
    "contrast": "RMS contrast",
    "contrast_change": "contrast change",
    "kl_divergence": "KL divergence (nats)",
    "laplacian_var": "variance of the Laplacian",
    "sift_matches": "SIFT matches (of 100)",
    "reprojected_mse": "reprojected MSE",
}
