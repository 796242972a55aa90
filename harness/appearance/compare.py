"""Compare appearance tables across datasets: the paper's Fig. 3 / Fig. 4 box plots, a median/quartile table and
Kolmogorov-Smirnov / Wasserstein distances between every pair of datasets, per statistic."""

from __future__ import annotations

import csv
import itertools
import json
import logging
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import numpy as np

from harness.appearance.names import FIG3, FIG4, LABELS, STATISTICS
from harness.appearance.pipeline import APPEARANCE_CSV, SUMMARY_JSON
from harness.appearance.table import AppearanceTable, describe, read_appearance_csv
from harness.errors import DatasetError, HarnessError
from harness.numbers import number

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class Distance:
    statistic: str
    dataset_a: str
    dataset_b: str
    n_a: int
    n_b: int
    ks_statistic: float | None
    ks_pvalue: float | None
    wasserstein: float | None


@dataclass(frozen=True)
class CompareReport:
    out_dir: Path
    datasets: list[str]
    figures: list[Path]
    markdown: Path
    distances_csv: Path
    distances: list[Distance]


def find_tables(dirs: list[Path]) -> list[tuple[str, Path]]:
    """(name, appearance.csv) for each DIR holding an appearance.csv, or for each sub-directory of DIR holding one."""
    found: list[tuple[str, Path]] = []
    for d in map(Path, dirs):
        if d.is_file() and d.name == APPEARANCE_CSV:
            d = d.parent
        if (d / APPEARANCE_CSV).is_file():
            found.append((_name(d), d / APPEARANCE_CSV))
            continue
        subs = sorted(p for p in d.iterdir() if (p / APPEARANCE_CSV).is_file()) if d.is_dir() else []
        if not subs:
            raise DatasetError(
                "no appearance table here", file=d,
                expected=f"a directory with {APPEARANCE_CSV} (from `harness appearance run`)",
            )
        found.extend((_name(p), p / APPEARANCE_CSV) for p in subs)
    names = [n for n, _ in found]
    out = [(n if names.count(n) == 1 else f"{n} ({p.parent.parent.name})", p) for n, p in found]
    names = [n for n, _ in out]
    seen: dict[str, int] = {}
    unique = []
    for n, p in out:
        seen[n] = seen.get(n, 0) + 1
        unique.append((n if names.count(n) == 1 else f"{n} #{seen[n]}", p))
    return unique


def _name(d: Path) -> str:
    summary = d / SUMMARY_JSON
    if summary.is_file():
        try:
            name = json.loads(summary.read_text()).get("name")
            if name:
                return str(name)
        except (json.JSONDecodeError, AttributeError):
            log.warning("%s is not valid JSON; naming the dataset after its folder", summary)
    return d.name


def _finite(table: AppearanceTable, stat: str) -> np.ndarray:
    v = table.values[stat]
    return v[~np.isnan(v)]


def distances(tables: dict[str, AppearanceTable]) -> list[Distance]:
    """Two-sample KS statistic (and p-value) and the 1-D Wasserstein distance for every statistic and dataset pair."""
    from scipy import stats as sps

    out = []
    for stat in STATISTICS:
        for a, b in itertools.combinations(tables, 2):
            va, vb = _finite(tables[a], stat), _finite(tables[b], stat)
            if len(va) == 0 or len(vb) == 0:
                out.append(Distance(stat, a, b, len(va), len(vb), None, None, None))
                continue
            ks = sps.ks_2samp(va, vb)
            out.append(
                Distance(stat, a, b, len(va), len(vb), float(ks.statistic), float(ks.pvalue),
                         float(sps.wasserstein_distance(va, vb)))
            )
    return out


def box_figure(tables: dict[str, AppearanceTable], stats: tuple[str, ...], title: str, path: Path) -> Path:
    """One panel per statistic, datasets side by side; boxes at the quartiles, whiskers at 5 and 95 %."""
    try:
        import matplotlib
    except ImportError:
        raise HarnessError(
            "the comparison plots need matplotlib", hint="pip install 'forest-slam-harness[viz]'"
        ) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(tables)
    fig, axes = plt.subplots(1, len(stats), figsize=(max(3.2, 0.9 * len(names) + 1.5) * len(stats), 4.2), squeeze=False)
    for ax, stat in zip(axes[0], stats):
        data = [_finite(tables[n], stat) for n in names]
        positions = [i + 1 for i, d in enumerate(data) if len(d)]
        ax.boxplot([d for d in data if len(d)], positions=positions, whis=(5, 95), showfliers=True,
                   flierprops={"markersize": 2, "alpha": 0.5})
        ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
        ax.set_xlim(0.5, len(names) + 0.5)
        ax.set_title(LABELS[stat])
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


#: The report's numbers: four significant digits, an empty cell for a missing one (:func:`harness.numbers.number`).
_fmt = partial(number, digits=4, missing="", nonfinite=True)


def markdown_report(tables: dict[str, AppearanceTable], dists: list[Distance], figures: list[Path]) -> str:
    lines = ["# Appearance statistics compared", ""]
    lines += [f"![{f.stem}]({f.name})" for f in figures] + [""]
    lines += ["## Medians and quartiles", "",
              "median [q1, q3] (n) per dataset; whiskers of the box plots at 5 and 95 %.", ""]
    names = list(tables)
    lines.append("| statistic | " + " | ".join(names) + " |")
    lines.append("|---|" + "---|" * len(names))
    for stat in STATISTICS:
        cells = []
        for n in names:
            d = describe(tables[n].values[stat])
            cells.append(f"{_fmt(d['median'])} [{_fmt(d['q1'])}, {_fmt(d['q3'])}] ({d['n']})" if d["n"] else "(0)")
        lines.append(f"| {stat} | " + " | ".join(cells) + " |")
    lines += ["", "## Distribution distances", "", ("Two-sample Kolmogorov-Smirnov statistic (p-value) and "
              "Wasserstein-1 distance, in the statistic's own units."), ""]
    lines.append("| statistic | dataset A | dataset B | KS | KS p-value | Wasserstein |")
    lines.append("|---|---|---|---|---|---|")
    for dist in dists:
        lines.append(f"| {dist.statistic} | {dist.dataset_a} | {dist.dataset_b} | {_fmt(dist.ks_statistic)} | "
                     f"{_fmt(dist.ks_pvalue)} | {_fmt(dist.wasserstein)} |")
    return "\n".join(lines) + "\n"


def compare_datasets(dirs: list[Path], out_dir: Path) -> CompareReport:
    """Read each DIR's appearance.csv and write fig3_primary.png, fig4_secondary.png, report.md, distances.csv and
    report.json into ``out_dir``."""
    found = find_tables(dirs)
    tables = {name: read_appearance_csv(path) for name, path in found}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = [
        box_figure(tables, FIG3, "Primary statistics (Garforth & Webb Fig. 3)", out_dir / "fig3_primary.png"),
        box_figure(tables, FIG4, "Secondary statistics (Garforth & Webb Fig. 4)", out_dir / "fig4_secondary.png"),
    ]
    dists = distances(tables)
    md = out_dir / "report.md"
    md.write_text(markdown_report(tables, dists, figures))
    dcsv = out_dir / "distances.csv"
    with dcsv.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["statistic", "dataset_a", "dataset_b", "n_a", "n_b", "ks_statistic", "ks_pvalue", "wasserstein"])
        for d in dists:
            w.writerow(["" if v is None else v for v in asdict(d).values()])
    (out_dir / "report.json").write_text(json.dumps({
        "datasets": {name: str(path) for name, path in found},
        "summary": {name: {s: describe(t.values[s]) for s in STATISTICS} for name, t in tables.items()},
        "distances": [asdict(d) for d in dists],
    }, indent=2) + "\n")
    return CompareReport(out_dir, list(tables), figures, md, dcsv, dists)
