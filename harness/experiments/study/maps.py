"""The study's failure maps: per map of ``study.failure_maps`` and system, where over lighting and wind the compared
values differ (:mod:`harness.experiments.failure_map`), and the section that shows it."""

from __future__ import annotations

import shutil
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from harness.errors import HarnessError
from harness.experiments.config import StudyConfig
from harness.experiments.document import Section, slug
from harness.experiments.failure_map.grid import CellComparison
from harness.experiments.failure_map.run import FoundPreset, default_out_dir, read_failure_map
from harness.numbers import p_value
from harness.settings import names_a_path


@dataclass(frozen=True)
class MapSearch:
    """One system of one failure map: how many lighting x wind cells show B beating A on both tests, the cell
    closest to it (smallest larger-of-the-two p), and the preset the map saved from this system's cells."""

    map: str
    out_dir: Path
    preset: str
    lighting: list[float]
    wind: list[float]
    repeats: int
    n_finished: int
    n_planned: int
    system: str
    param: str
    value_a: Any
    value_b: Any
    n_cells: int
    n_shown: int
    closest: CellComparison | None
    found: FoundPreset | None
    compare_figure: Path | None  # the copy under the report's figures

    def to_dict(self) -> dict[str, Any]:
        """As ``study.json`` holds it: the closest cell by :meth:`CellComparison.to_dict`."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["closest"] = self.closest.to_dict() if self.closest is not None else None
        out["found"] = asdict(self.found) if self.found is not None else None
        return out





def failure_map_dir(entry: str) -> Path:
    """Where a ``study.failure_maps`` entry lives: a path as given, a name where ``harness failure-map`` keeps it."""
    return Path(entry).expanduser() if names_a_path(entry) else default_out_dir(entry)


def map_searches(study: StudyConfig, fig_dir: Path, figures: list[Path], notes: list[str]) -> list[MapSearch]:
    """Per failure map of ``study.failure_maps`` and system, its search over lighting and wind; each map's
    comparison figure copied under ``fig_dir/failure_maps``. A map that is not there or compares nothing is a note."""
    rows = []
    for entry in study.failure_maps:
        where = failure_map_dir(entry)
        try:
            fm = read_failure_map(where)
        except HarnessError as exc:
            notes.append(f"failure map {where.name} skipped: {exc.message} ({where})")
            continue
        cfg = fm.config
        if cfg.compare_param is None:
            notes.append(f"failure map {where.name} skipped: it compares no parameter (made without --compare)")
            continue
        copied = None
        if fm.compare_figure is not None:
            copied = fig_dir / "failure_maps" / f"{slug(where.name)}_{fm.compare_figure.name}"
            copied.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fm.compare_figure, copied)
            figures.append(copied)
        value_a, value_b = cfg.compare_values
        for system in cfg.systems:
            cells = [c for c in fm.comparisons if c.verdict.system == system]
            closest = min(cells, key=lambda c: sorted((c.verdict.fisher_p, c.verdict.mannwhitney_p), reverse=True),
                          default=None)  # fmt: skip
            found = fm.found if fm.found is not None and fm.found.system == system else None
            rows.append(MapSearch(
                where.name, where, cfg.preset, list(cfg.lighting), list(cfg.wind), cfg.repeats, fm.n_finished,
                fm.n_planned, system, cfg.compare_param, value_a, value_b, len(cells), sum(c.holds for c in cells),
                closest, found, copied,
            ))  # fmt: skip
    return rows


def failure_map_section(rows: list[MapSearch], entries: list[str], notes: list[str], out_dir: Path) -> Section:
    """The table of :func:`map_searches` and each map's comparison figure; ``notes``: the maps skipped."""
    sec = Section("Study: where the compared values differ over lighting and wind (failure maps)")
    if not entries:
        sec.para("No failure map listed in study.failure_maps.")
        return sec
    sec.para("Each map runs every system at both values in every cell of a lighting x wind grid of one preset; a "
             "cell shows the effect when Fisher's exact test on the ok counts and the exact Mann-Whitney test on "
             "tracked fraction are both significant after Holm over the map's tests and B is ahead on both. Where a "
             "cell shows it, the clearest is saved as a preset (found_preset.yaml); where none does, the map says so.")
    for note in notes:
        sec.para(note)
    if not rows:
        return sec
    header = ["map", "preset", "lighting", "wind", "repeats", "runs", "system", "A", "B", "cells shown",
              "closest cell (ok A, ok B, Fisher p, Mann-Whitney p; Holm-adjusted)", "found preset"]
    sec.add_table(header, [[
        r.map, r.preset, ", ".join(f"{v:g}" for v in r.lighting), ", ".join(f"{v:g}" for v in r.wind),
        str(r.repeats), f"{r.n_finished}/{r.n_planned}", r.system, f"{r.param}={r.value_a}", f"{r.param}={r.value_b}",
        f"{r.n_shown}/{r.n_cells}", _closest(r.closest), _found(r),
    ] for r in rows])  # fmt: skip
    drawn: dict[Path, MapSearch] = {}
    for r in rows:
        if r.compare_figure is not None:
            drawn.setdefault(r.compare_figure, r)
    for figure, r in drawn.items():
        sec.figure(figure, f"{r.map}: ok rate of B minus A per lighting x wind cell; framed where both tests agree "
                           f"(the whole map: {r.out_dir / 'failure_map.html'})", out_dir)  # fmt: skip
    return sec


def _closest(cell: CellComparison | None) -> str:
    if cell is None:
        return "n/a"
    v = cell.verdict
    return (f"lighting {cell.lighting:g}, wind {cell.wind:g}: {v.ok_a}/{v.n_a}, {v.ok_b}/{v.n_b}, "
            f"{p_value(v.fisher_p)}, {p_value(v.mannwhitney_p)}; "
            f"{p_value(v.fisher_p_holm)}, {p_value(v.mannwhitney_p_holm)}")


def _found(row: MapSearch) -> str:
    if row.n_shown == 0:
        return "none: no lighting and wind of this grid gives it"
    if row.found is None:
        return f"shown in {row.n_shown} cell(s); the map's preset was found by another system"
    return f"{row.found.name} (lighting {row.found.lighting:g}, wind {row.found.wind:g}; {row.found.path})"


