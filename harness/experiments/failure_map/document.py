"""``failure_map.md`` and ``failure_map.html``: the grid table, the heat maps, the per-cell comparison of a
compared parameter, the ranked loss-model table with its collinearity and stability checks, and what holds across
arms (built with the sweep report's table, figure and page helpers)."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

from harness.experiments.document import Section, fmt, html_page, markdown_page
from harness.experiments.failure_map.grid import Cell, CellComparison, FailureMapConfig, RunSummary, SequenceSummary
from harness.experiments.failure_map.loss_model import CORRELATION_FLAG, VIF_FLAG
from harness.experiments.failure_map.loss_summary import across_arms
from harness.experiments.failure_map.plots import COMPARE_FIGURE, forest_plot_name
from harness.stats.pairtest import PairTest

MD_FILE = "failure_map.md"
HTML_FILE = "failure_map.html"


def write_documents(
    out: Path, config: FailureMapConfig, sequences: list[SequenceSummary], cells: list[Cell],
    runs: list[RunSummary], comparisons: list[CellComparison], found: Path | None, models: dict[str, dict[str, Any]],
    figures: list[Path],
) -> tuple[Path, Path]:
    """Write both documents into ``out`` (figures are under ``out/figures``); returns (markdown, html)."""
    sections = [
        _grid_section(sequences, cells, runs),
        _figure_section("Tracked fraction over the controls and over the measured statistics",
                        [f for f in figures if not f.name.startswith("loss_model_") and f.name != COMPARE_FIGURE]),
    ]  # fmt: skip
    if config.compare:
        sections.append(_compare_section(config, comparisons, found, out, figures))
    sections.append(_loss_section(config, models, figures))
    intro = (
        f"Arms {', '.join(a.label for a in config.arms())} on the synthetic preset `{config.preset}` at lighting "
        f"{', '.join(f'{v:g}' for v in config.lighting)} x wind {', '.join(f'{v:g}' for v in config.wind)}, "
        f"{config.repeats} repeat(s) each; sweep directory `{out}` (`harness report` draws the per-run "
        f"timelines and trajectories)."
    )
    md_path, html_path = out / MD_FILE, out / HTML_FILE
    md_path.write_text(markdown_page("Failure map", [intro], sections), encoding="utf-8")
    html_path.write_text(html_page("Failure map", [f"<p>{html.escape(intro)}</p>"], sections), encoding="utf-8")
    return md_path, html_path


def _grid_section(sequences: list[SequenceSummary], cells: list[Cell], runs: list[RunSummary]) -> Section:
    sec = Section("Grid: tracked fraction per system and sequence")
    n_done = sum(r.status is not None for r in runs)
    sec.para(f"{n_done} of {len(runs)} planned runs finished. Tracked fraction: median [q1, q3] over the usable "
               "repeats (crashed, timeout, oom and bad_output runs are counted in the statuses but not in the "
               "median). Sequence statistics: medians over the sequence's frames (every frame, no skip).")
    by_name = {s.name: s for s in sequences}
    header = ["arm", "lighting", "wind", "median lum. change", "median KL", "median Laplacian var",
              "runs", "statuses", "tracked fraction"]
    rows = []
    for c in cells:
        s = by_name[c.sequence]
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(c.statuses.items())) or "–"
        tracked = f"{fmt(c.median, 3)} [{fmt(c.q1, 3)}, {fmt(c.q3, 3)}] ({len(c.tracked)})" if c.tracked else "–"
        rows.append([c.arm, f"{c.lighting:g}", f"{c.wind:g}", fmt(s.median("luminance_change")),
                     fmt(s.median("kl_divergence")), fmt(s.median("laplacian_var")),
                     f"{c.n_finished}/{c.n_planned}", statuses, tracked])  # fmt: skip
    sec.add_table(header, rows)
    return sec


def _compare_section(
    config: FailureMapConfig, comparisons: list[CellComparison], found: Path | None, out: Path, figures: list[Path]
) -> Section:
    param = config.compare_param
    value_a, value_b = config.compare_values
    sec = Section(f"Where {param}={value_b} beats {param}={value_a}")
    sec.para(
        f"Per system and grid point, over the usable runs: Fisher's exact test (two-sided) on the status-ok counts "
        f"and the exact Mann-Whitney test (two-sided) on tracked fraction, A = {param}={value_a}, B = "
        f"{param}={value_b}. " + (
            f"Holm's adjustment over all {2 * len(comparisons)} tests of the map (one family); a grid point shows "
            f"the effect when both adjusted p < {config.alpha:g} and B is ahead on both. With {config.repeats} "
            f"repeat(s) per arm the smallest attainable p of either test is {_min_p(config.repeats):.3g}, so the "
            f"smallest adjusted p is {min(1.0, 2 * len(comparisons) * _min_p(config.repeats)):.3g}."
            if config.holm else
            f"No adjustment for the {2 * len(comparisons)} tests (holm: false): a grid point shows the effect when "
            f"both p < {config.alpha:g} and B is ahead on both, and some will by chance."
        )
    )
    held = [c for c in comparisons if c.holds]
    if found is not None:
        sec.para(f"Shown at {len(held)} of {len(comparisons)} system x grid points; the clearest is saved as a preset "
                 f"in `{found.relative_to(out).as_posix()}`.")  # fmt: skip
    else:
        sec.para(f"No grid point shows it ({len(comparisons)} system x grid points compared): no lighting and wind of "
                 f"this grid give a significant difference; the map below shows where each arm stands.")  # fmt: skip
    header = ["system", "lighting", "wind", "ok A", "ok B", "Fisher p (Holm)", "ok rate B - A [95 % CI]",
              "median tracked A", "median tracked B", "Mann-Whitney p (Holm)", "HL shift [95 % CI]", "shown"]
    rows = [
        [c.verdict.system, f"{c.lighting:g}", f"{c.wind:g}", f"{c.verdict.ok_a}/{c.verdict.n_a}",
         f"{c.verdict.ok_b}/{c.verdict.n_b}", f"{fmt(c.verdict.fisher_p, 3)} ({fmt(c.verdict.fisher_p_holm, 3)})",
         _effect(c.verdict.test("success_rate")), fmt(c.verdict.median_tracked_a, 3),
         fmt(c.verdict.median_tracked_b, 3),
         f"{fmt(c.verdict.mannwhitney_p, 3)} ({fmt(c.verdict.mannwhitney_p_holm, 3)})",
         _effect(c.verdict.test(c.verdict.metric)), "yes" if c.holds else "no"]
        for c in comparisons
    ]  # fmt: skip
    sec.add_table(header, rows)
    for path in figures:
        if path.name == COMPARE_FIGURE:
            sec.figure(path, f"ok rate of {param}={value_b} minus {param}={value_a}; framed where both tests agree")
    return sec


def _min_p(repeats: int) -> float:
    """The smallest two-sided p of Fisher's or the Mann-Whitney test with ``repeats`` runs per arm: 2 / C(2n, n)."""
    return min(1.0, 2.0 / math.comb(2 * repeats, repeats))


def _effect(test: PairTest | None) -> str:
    if test is None or not math.isfinite(test.effect):
        return "n/a"
    return f"{fmt(test.effect, 3)} [{fmt(test.ci_low, 3)}, {fmt(test.ci_high, 3)}]"


def _figure_section(title: str, figures: list[Path]) -> Section:
    sec = Section(title)
    captions = {
        "heatmap_controls.png": "median tracked fraction over lighting x wind (n = usable repeats)",
        "tracked_vs_appearance.png": "tracked fraction against the sequence's measured statistics",
        "appearance_plane.png": "sequences by median luminance change and KL divergence, coloured by tracked fraction",
    }
    for path in figures:
        sec.figure(path, captions.get(path.name, path.stem))
    return sec


def _loss_section(config: FailureMapConfig, models: dict[str, dict[str, Any]], figures: list[Path]) -> Section:
    sec = Section("Which statistics predict the next loss of track")
    sec.para(
        f"Per frame t that is tracked: positive when tracking is lost within the next {config.horizon} frames. "
        f"Features: the mean of each statistic over frames t-{config.window}..t, standardised over all rows; a "
        f"ridge-penalised (lambda {config.ridge:g}) logistic regression by Newton's method. Coefficient = change "
        "in log-odds of a loss per standard deviation, the other statistics held fixed; ranked by its magnitude. "
        "Frames within a run are correlated, so the 95 % interval is a cluster bootstrap over runs (the Wald "
        "interval, which treats frames as independent, is shown for reference and is narrower). The camera's "
        "rotation rate (deg/s) and speed (m/s), from the ground-truth poses at every frame, enter as covariates "
        "where the sequences have ground truth. Collinearity: variance inflation factor (VIF) per predictor and "
        f"the condition number of the standardised design; VIF above {VIF_FLAG:g} or |r| above "
        f"{CORRELATION_FLAG:g} flags a predictor. Stability: the share of bootstrap resamples in which each "
        "statistic ranks first."
    )
    sec.para("Across arms (a statement about the ranking is made only where it holds for every arm):")
    for statement in across_arms(models):
        sec.para(f"- {statement}")
    by_name = {p.name: p for p in figures}
    for system, model in models.items():
        if "effects" not in model:
            sec.para(f"{system}: no model ({model.get('error')}).")
            continue
        cond = model.get("condition_number")
        sec.para(
            f"{system}: {model['n_events']} losses in {model['n_rows']} at-risk frames of {model['n_runs']} runs "
            f"({model['n_dropped_nan']} frames dropped for empty statistics); interval: {model['interval']}; "
            f"condition number {'inf' if cond is None else fmt(cond, 3)}."
            + (f" Note: {model['note']}." if model.get("note") else "")
        )
        flagged = set(model.get("collinear") or [])
        header = ["rank", "statistic", "coef (per SD)", "95% CI", "Wald 95% CI", "odds ratio", "per unit",
                  "CI excludes 0", "VIF", "ranks first (bootstrap)"]
        rows = [
            [str(e["rank"]), e["statistic"], fmt(e["coef"], 3), f"[{fmt(e['ci_low'], 3)}, {fmt(e['ci_high'], 3)}]",
             f"[{fmt(e['wald_low'], 3)}, {fmt(e['wald_high'], 3)}]", fmt(e["odds_ratio"], 3),
             fmt(e["per_unit"], 3), "yes" if e["excludes_zero"] else "no",
             ("inf" if e.get("vif") is None else fmt(e["vif"], 3)) + (" (collinear)" if e["statistic"] in flagged
                                                                       else ""),
             "n/a" if e.get("first_share") is None else f"{100 * e['first_share']:.0f} %"]
            for e in model["effects"]
        ]  # fmt: skip
        sec.add_table(header, rows)
        fig = by_name.get(forest_plot_name(system))
        if fig is not None:
            sec.figure(fig, f"{system}: standardised coefficients with 95 % intervals (thick: bootstrap over runs)")
    return sec
