"""`harness failure-map`: the per-frame loss model on generated data with a known effect, the per-cell comparison
of two parameter values on hand-made outcomes, and a small real grid (orbslam3 at 1000 and 3000 features, local
backend) through the sweep machinery: every run stored, heat maps drawn, grid JSON complete, rerun resumable."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.special import expit

from harness.errors import ConfigError, ExperimentError
from harness.experiments.failure_map import loss_model as lm

# -- per-frame loss model on generated data -------------------------------------------------------------------


def _ar1(rng: np.random.Generator, n: int, phi: float = 0.8) -> np.ndarray:
    """A standardised AR(1) series: strongly correlated from frame to frame, as the real statistics are."""
    x = np.zeros(n)
    e = rng.normal(size=n) * np.sqrt(1 - phi**2)
    x[0] = rng.normal()
    for t in range(1, n):
        x[t] = phi * x[t - 1] + e[t]
    return x


def _simulate(seed: int, slope: float, n_runs: int = 20, n: int = 250, intercept: float = -3.0) -> list[lm.RunTable]:
    """Runs whose tracking follows a logistic law of ``signal``: from a tracked frame t, frame t+1 is lost with
    probability expit(intercept + slope * signal[t]); a lost frame recovers with probability 0.3. ``signal`` has
    mean 5 and SD 2 (slope is per unit); ``null`` and ``noise`` have no effect."""
    rng = np.random.default_rng(seed)
    runs = []
    for r in range(n_runs):
        signal = 5.0 + 2.0 * _ar1(rng, n)
        tracked = np.ones(n, dtype=bool)
        for t in range(1, n):
            if tracked[t - 1]:
                tracked[t] = rng.random() >= expit(intercept + slope * (signal[t - 1] - 5.0))
            else:
                tracked[t] = rng.random() < 0.3
        runs.append(lm.RunTable(f"run{r}", tracked, {"signal": signal, "null": _ar1(rng, n),
                                                      "noise": rng.normal(size=n)}))
    return runs


def test_labels_and_windows_on_a_hand_made_run() -> None:
    tracked = np.array([0, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1], dtype=bool)
    at_risk, positive = lm.loss_labels(tracked, horizon=2)
    # frames 0..8 have 2 frames after them; at risk when tracked; positive when frame t+1 or t+2 is lost
    assert at_risk.tolist() == [False, True, True, True, False, False, True, True, True, False, False]
    assert positive.tolist() == [False, False, True, True, False, False, False, False, False, False, False]
    v = np.array([1.0, np.nan, 3.0, 5.0, np.nan, np.nan])
    np.testing.assert_allclose(lm.window_means(v, 1), [1.0, 1.0, 3.0, 4.0, 5.0, np.nan])
    np.testing.assert_allclose(lm.window_means(v, 0), v)
    with pytest.raises(ExperimentError):
        lm.loss_labels(tracked, horizon=0)


def test_newton_fit_matches_scipy_optimiser() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(800, 3))
    y = (rng.random(800) < expit(-0.5 + x @ np.array([1.0, -0.7, 0.0]))).astype(float)
    ridge = 2.0
    fit = lm.fit_logistic(x, y, ridge=ridge)
    x1 = np.column_stack([np.ones(len(x)), x])

    def loss(b: np.ndarray) -> float:
        eta = x1 @ b
        return float(-(y @ eta - np.logaddexp(0, eta).sum()) + 0.5 * ridge * b[1:] @ b[1:])

    ref = minimize(loss, np.zeros(4), method="BFGS", options={"gtol": 1e-9})
    assert fit.converged
    np.testing.assert_allclose(fit.beta, ref.x, atol=1e-4)
    # separable data: the ridge keeps the coefficient finite
    xs = np.linspace(-1, 1, 50)[:, None]
    sep = lm.fit_logistic(xs, (xs[:, 0] > 0).astype(float), ridge=1.0)
    assert sep.converged and np.isfinite(sep.beta).all() and sep.beta[1] > 3


def test_known_effect_is_recovered_and_ranked_first() -> None:
    """horizon 1, window 0: P(loss at t+1 | tracked at t) = expit(a + b signal[t]) exactly, so the per-SD
    coefficient's truth is b * SD(signal over the at-risk rows). Over 8 independent simulations the bootstrap
    interval must contain the truth and the null statistics' intervals 0 in at least 6 (95 % intervals: a
    correct method misses that in about 1 % of cases), and signal must rank first every time."""
    slope = 0.9
    cover_truth = cover_null = cover_noise = 0
    n_sim = 8
    for seed in range(n_sim):
        model = lm.loss_model_from_runs(_simulate(seed, slope), features=("null", "signal", "noise"), horizon=1,
                                        window=0, n_bootstrap=200, seed=seed)  # fmt: skip
        effects = {e.statistic: e for e in model.effects}
        assert model.ranking()[0] == "signal" and effects["signal"].rank == 1
        assert "cluster bootstrap over 20 runs" in model.interval and model.n_bootstrap_used >= 190
        sig = effects["signal"]
        truth = slope * sig.sd
        cover_truth += sig.ci_low <= truth <= sig.ci_high
        cover_null += effects["null"].ci_low <= 0 <= effects["null"].ci_high
        cover_noise += effects["noise"].ci_low <= 0 <= effects["noise"].ci_high
        assert abs(sig.per_unit - slope) < 0.25  # per-unit slope near the truth in every simulation
    assert cover_truth >= 6 and cover_null >= 6 and cover_noise >= 6, (cover_truth, cover_null, cover_noise)


def test_design_rows_and_no_events_is_an_error() -> None:
    runs = _simulate(11, 0.9, n_runs=3, n=120)
    design = lm.build_design(runs, features=("signal", "null"), horizon=3, window=4)
    expected_rows = sum(int(r.tracked[:-3].sum()) for r in runs)  # tracked frames with 3 frames after them
    assert design.n_rows == expected_rows and design.n_dropped_nan == 0
    first = runs[0]
    rows0 = np.flatnonzero(first.tracked[:-3])
    t = rows0[5]
    np.testing.assert_allclose(design.x[5, 0], first.stats["signal"][max(0, t - 4): t + 1].mean())
    assert design.y[5] == float((~first.tracked[t + 1: t + 4]).any())
    steady = [lm.RunTable("r", np.ones(50, dtype=bool), {"signal": np.arange(50.0)})]
    with pytest.raises(ExperimentError, match="no loss model"):
        lm.loss_model_from_runs(steady, features=("signal",))
    # one loss: 5 positive frames against 15 that stay tracked, fewer than 10 per statistic in the rarer class
    once = [lm.RunTable("r", np.r_[np.ones(20, dtype=bool), np.zeros(5, dtype=bool)], {"signal": np.arange(25.0)})]
    with pytest.raises(ExperimentError, match="the rarer outcome has 5 frames, fewer than the 10"):
        lm.loss_model_from_runs(once, features=("signal",))


# -- configuration errors -------------------------------------------------------------------------------------


def test_config_errors_name_the_field() -> None:
    from harness.experiments.failure_map.run import choose_backend, parse_config

    with pytest.raises(ConfigError) as err:
        parse_config({"systems": ["orbslam3"], "lighting": [0.0, 1.5]})
    assert err.value.field == "lighting" and "0..1" in err.value.message
    with pytest.raises(ConfigError) as err:
        parse_config({"systems": ["orbslam3"], "winds": [0.0]})
    assert err.value.field == "winds"
    with pytest.raises(ConfigError) as err:
        parse_config({"systems": ["orbslam3"], "wind": [0.5, 0.5]})
    assert err.value.field == "wind"
    with pytest.raises(ConfigError) as err:
        parse_config({"systems": ["orbslam3"], "compare": {"n_features": [1000, 2000, 3000]}})
    assert err.value.field == "compare" and "two different values" in err.value.message
    with pytest.raises(ConfigError) as err:
        parse_config({"systems": ["orbslam3"], "compare": {"n_features": [1000, 3000], "idle_ratio": [0, 1]}})
    assert err.value.field == "compare" and "one parameter" in err.value.message
    from harness.errors import HarnessError

    with pytest.raises(HarnessError, match="unknown system 'orbslam9'"):
        choose_backend(parse_config({"systems": ["orbslam9"]}))


# -- comparing two values of a parameter per grid point --------------------------------------------------------


def _outcomes(config, points, per_point: dict[str, tuple[list[float], list[float]]]):
    """RunSummary rows: per grid point name, the tracked fractions of arm A's and arm B's runs (ok at >= 0.5)."""
    from harness.experiments.failure_map.grid import Arm, RunSummary

    (param, (a, b)), = config.compare.items()
    rows = []
    for point in points:
        for value, fractions in zip((a, b), per_point[point.name]):
            for i, f in enumerate(fractions):
                rows.append(RunSummary("orbslam3", Arm("orbslam3", param, value).label, point.lighting, point.wind,
                                       point.name, i, f"k{point.name}{value}{i}", "ok" if f >= 0.5 else "lost", f,
                                       None))  # fmt: skip
    return rows


def test_cells_compare_b_against_a_and_the_clearest_point_is_saved_as_a_preset(tmp_path: Path) -> None:
    import yaml

    from harness.experiments.failure_map.plots import heatmap_compare
    from harness.experiments.failure_map.run import (
        FoundPreset,
        compare_cells,
        grid_points,
        parse_config,
        read_found_preset,
        write_found_preset,
    )

    config = parse_config({"systems": ["orbslam3"], "lighting": [0.0, 1.0], "wind": [0.5], "repeats": 5,
                           "compare": {"n_features": [1000, 3000]}})  # fmt: skip
    assert [a.label for a in config.arms()] == ["orbslam3 n_features=1000", "orbslam3 n_features=3000"]
    points = grid_points(config, tmp_path / "grid")  # names and parameters only: nothing is generated
    split = ([0.1, 0.2, 0.15, 0.05, 0.3], [0.9, 0.95, 0.97, 0.99, 0.92])  # A all lost, B all ok
    same = ([0.9, 0.2, 0.95, 0.1, 0.97], [0.92, 0.15, 0.9, 0.2, 0.96])
    runs = _outcomes(config, points, {points[0].name: same, points[1].name: split})
    comparisons = compare_cells(config, points, runs)
    by_light = {c.lighting: c for c in comparisons}
    strong = by_light[1.0].verdict
    assert (strong.ok_a, strong.n_a, strong.ok_b, strong.n_b) == (0, 5, 5, 5)
    assert strong.fisher_p == pytest.approx(2 / 252) and strong.mannwhitney_p == pytest.approx(2 / 252)
    # Holm over the map's four tests (two per cell): the two smallest become 4 x 2/252, then max(that, 3 x 2/252)
    assert strong.fisher_p_holm == pytest.approx(8 / 252) and strong.mannwhitney_p_holm == pytest.approx(8 / 252)
    assert strong.test("success_rate").effect == 1.0 and strong.test("tracked_fraction").cliffs_delta == 1.0
    assert by_light[1.0].holds and not by_light[0.0].holds and by_light[0.0].verdict.fisher_p == 1.0
    found = write_found_preset(config, points, comparisons, tmp_path / "found_preset.yaml")
    assert found is not None
    doc = yaml.safe_load(found.read_text())
    assert (doc["name"], doc["base_preset"], doc["lighting"], doc["wind"]) == ("forest_n_features_split", "forest",
                                                                                 1.0, 0.5)  # fmt: skip
    assert doc["found_by"]["ok_a"] == "0/5" and doc["generator_params"]["lighting"] == 1.0
    assert read_found_preset(found) == FoundPreset("forest_n_features_split", 1.0, 0.5, "orbslam3", found)
    _image_is_a_figure(heatmap_compare(config, comparisons, tmp_path / "heatmap_compare.png"))
    none = compare_cells(config, points, _outcomes(config, points, {p.name: same for p in points}))
    assert write_found_preset(config, points, none, found) is None and not found.exists()


def test_reading_a_directory_that_holds_no_failure_map_names_the_file(tmp_path: Path) -> None:
    from harness.experiments.failure_map.run import read_failure_map

    with pytest.raises(ExperimentError, match=r"failure_map\.json: no failure map here"):
        read_failure_map(tmp_path)
    (tmp_path / "failure_map.json").write_text('{"config": {"systems": ["orbslam3"]}}')
    with pytest.raises(ExperimentError, match=r"failure_map\.json: not a failure map's summary: 'comparisons'"):
        read_failure_map(tmp_path)


# -- a small real grid: orbslam3 at 1000 and 3000 features on 2 lighting x 2 wind sequences --------------------

GRID = {"systems": ["orbslam3"], "preset": "forest", "lighting": [0.0, 1.0], "wind": [0.0, 1.0], "repeats": 1,
        "frames": 70, "size": (320, 240), "timeout_s": 600, "memory_limit_mb": 2048, "bootstrap": 200,
        "compare": {"n_features": [1000, 3000]}}
ARMS = ("orbslam3 n_features=1000", "orbslam3 n_features=3000")


def _image_is_a_figure(path: Path) -> None:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert img is not None, path
    h, w = img.shape[:2]
    assert h >= 200 and w >= 300, (path, img.shape)
    assert float(img.std()) > 10.0  # not a blank canvas
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # colour map, text and axes, not a flat fill


@pytest.fixture(scope="module")
def real_map(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    from harness.experiments.failure_map.run import parse_config, run_failure_map

    out = tmp_path_factory.mktemp("failure-map") / "map"
    result = run_failure_map(parse_config(GRID), out, workers=2)
    return out, result


@pytest.mark.slow
def test_real_grid_stores_every_run_and_draws_the_maps(real_map: tuple[Path, object]) -> None:
    out, result = real_map
    assert result.sweep.planned == 8 and result.sweep.executed + result.sweep.skipped == 8
    assert not result.sweep.errors
    with sqlite3.connect(out / "runs.sqlite") as conn:
        rows = conn.execute("SELECT key, system, status FROM runs").fetchall()
    assert len(rows) == 8 and len({k for k, _, _ in rows}) == 8 and {s for _, s, _ in rows} == {"orbslam3"}
    data = json.loads((out / "failure_map.json").read_text())
    cells = {(c["arm"], c["lighting"], c["wind"]): c for c in data["cells"]}
    assert set(cells) == {(a, lt, w) for a in ARMS for lt in (0.0, 1.0) for w in (0.0, 1.0)}
    for c in cells.values():
        assert c["system"] == "orbslam3" and c["n_planned"] == 1 and c["n_finished"] == 1
        assert sum(c["statuses"].values()) == 1
        if c["tracked"]:
            assert 0.0 <= c["median"] <= 1.0 and c["median"] == c["tracked"][0]
    assert len(data["runs"]) == 8 and all(r["status"] for r in data["runs"])
    comparisons = {(c["lighting"], c["wind"]): c["verdict"] for c in data["comparisons"]}
    assert set(comparisons) == {(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)}
    for v in comparisons.values():  # one run per arm: never significant, and the report says so
        assert v["n_a"] == v["n_b"] == 1 and (v["value_a"], v["value_b"]) == (1000, 3000) and v["fisher_p"] == 1.0
    assert data["found_preset"] is None and not (out / "found_preset.yaml").exists()
    seqs = {(s["lighting"], s["wind"]): s for s in data["sequences"]}
    assert all(s["n_frames"] == GRID["frames"] for s in seqs.values())
    for wind in (0.0, 1.0):  # the lighting control changes the measured statistics, as the generator promises
        calm, bright = seqs[(0.0, wind)]["statistics"], seqs[(1.0, wind)]["statistics"]
        assert bright["luminance_change"]["median"] > calm["luminance_change"]["median"]
    for name in ("heatmap_controls.png", "heatmap_compare.png", "tracked_vs_appearance.png", "appearance_plane.png"):
        _image_is_a_figure(out / "figures" / name)
    models = json.loads((out / "loss_model.json").read_text())
    assert set(models) == set(ARMS)
    from harness.experiments.failure_map.plots import forest_plot_name

    for arm in ARMS:
        if "effects" in models[arm]:
            _image_is_a_figure(out / "figures" / forest_plot_name(arm))
            # six appearance statistics and the camera's rotation rate and speed from the grid's ground truth
            names = [e["statistic"] for e in models[arm]["effects"]]
            assert sorted(e["rank"] for e in models[arm]["effects"]) == list(range(1, 9))
            assert {"rotation_rate_deg_s", "speed_m_s"} <= set(names) and not models[arm].get("note")
            assert all(e["vif"] is None or e["vif"] >= 1.0 - 1e-9 for e in models[arm]["effects"])
            assert sum(e["first_share"] for e in models[arm]["effects"]) == pytest.approx(1.0)
    md = (out / "failure_map.md").read_text()
    assert "figures/heatmap_controls.png" in md and "| orbslam3 n_features=3000 | 1 | 1 |" in md
    assert "figures/heatmap_compare.png" in md and "No grid point shows it" in md
    assert "Holm's adjustment over all 8 tests of the map" in md and "Across arms" in md
    assert (out / "failure_map.html").read_text().count("<img") >= 4


@pytest.mark.slow
def test_rerun_through_the_cli_runs_nothing_new(real_map: tuple[Path, object]) -> None:
    import os
    import subprocess
    import sys

    out, result = real_map
    seq_dirs = [Path(s.path) for s in result.sequences]
    stamps = [(d / "manifest.json").stat().st_mtime_ns for d in seq_dirs]
    argv = [sys.executable, "-m", "harness", "failure-map", "--system", "orbslam3", "--preset", "forest",
            "--lighting", "0,1", "--wind", "0,1", "--repeats", "1", "--frames", str(GRID["frames"]), "--size", "320x240",
            "--timeout", "600", "--bootstrap", "200", "--compare", "n_features=1000,3000", "-j", "2", "-q",
            "--out", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    assert "8 planned, 8 already finished, 0 run" in proc.stdout
    assert "no grid point shows a significant difference" in proc.stdout
    with sqlite3.connect(out / "runs.sqlite") as conn:
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 8
    assert [(d / "manifest.json").stat().st_mtime_ns for d in seq_dirs] == stamps  # sequences reused
    assert json.loads((out / "failure_map.json").read_text())["sweep"]["executed"] == 0


@pytest.mark.slow
def test_the_study_report_shows_the_maps_search_and_says_when_no_cell_shows_it(
    real_map: tuple[Path, object], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from harness.experiments.config import StudyConfig
    from harness.experiments.document import markdown_page
    from harness.experiments.failure_map.run import read_failure_map
    from harness.experiments.study.maps import failure_map_dir, failure_map_section, map_searches

    out, result = real_map
    summary = read_failure_map(out)
    assert summary.comparisons == result.comparisons  # the JSON reads back to what was computed
    assert (summary.n_planned, summary.n_finished, summary.found) == (8, 8, None)
    figures: list[Path] = []
    notes: list[str] = []
    study = StudyConfig(failure_maps=[str(out), str(tmp_path / "absent")])
    (row,) = map_searches(study, tmp_path / "figures", figures, notes)
    assert (row.map, row.system, row.param, row.value_a, row.value_b) == ("map", "orbslam3", "n_features", 1000, 3000)
    assert (row.n_cells, row.n_shown, row.found) == (4, 0, None)
    assert row.closest is not None and row.closest.verdict.fisher_p == 1.0  # one run per arm: nothing is shown
    assert notes == [f"failure map absent skipped: no failure map here ({tmp_path / 'absent'})"]
    (figure,) = figures
    assert figure == row.compare_figure == tmp_path / "figures" / "failure_maps" / "map_heatmap_compare.png"
    _image_is_a_figure(figure)
    md = markdown_page("study", [], [failure_map_section([row], study.failure_maps, notes, tmp_path)])
    assert ("| map | forest | 0, 1 | 0, 1 | 1 | 8/8 | orbslam3 | n_features=1000 | n_features=3000 | 0/4 | lighting "
            in md)  # fmt: skip
    assert "| none: no lighting and wind of this grid gives it |" in md and notes[0] in md
    assert "(figures/failure_maps/map_heatmap_compare.png)" in md
    monkeypatch.setenv("HARNESS_RUNS", str(tmp_path))
    assert failure_map_dir("orbslam3_forest") == tmp_path / "failure_map" / "orbslam3_forest"
