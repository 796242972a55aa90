"""The paper-study report (harness.experiments.study.build) on a small real sweep, the per-system grid, the verdicts.

The sweep: real orbslam3 (local backend), n_features 1000 against 3000, 2 repeats, on a 60-frame 320x240
synthetic trail that goes out 2 m and comes back (return leg, simulated GPS), generated once per session.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats as sps

from harness.errors import ConfigError
from harness.experiments.config import load_experiment, parse_experiment
from harness.experiments.study.claims import NO_CLAIM_STATED, SceneOutcome, paper_analogue, paper_claim, rate_verdict
from harness.experiments.study.geometry import aligned_length_m, farthest_interior_point
from harness.stats.arms import feature_verdict
from tests._study_findings_fixtures import paper_claim_fields, paper_study

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
EUROC = SHARED / "data" / "euroc_v101_micro"
CLIP_NAME = "study_trail_return60"


def _clip() -> str:
    """60 frames at 320x240, 15 Hz, of the trail preset going 2 m out and back, with ground truth and GPS."""
    from harness.settings import data_root
    from harness.synth.embedded import ensure_generated
    from harness.synth.presets import make_params

    params = make_params("trail", frames=60, fps=15.0, seed=0, camera={"width": 320, "height": 240},
                         motion={"length_m": 2.0, "return_leg": True})
    return str(ensure_generated(params, data_root() / CLIP_NAME, progress=False, workers=1))


@pytest.fixture(scope="module")
def study_report(tmp_path_factory: pytest.TempPathFactory):
    from harness.experiments.report.build import write_report
    from harness.experiments.sweep.run import run_sweep

    root = tmp_path_factory.mktemp("study")
    clip = _clip()
    appearance = [clip] + ([str(EUROC)] if EUROC.is_dir() else [str(root / "absent_clip")])
    exp = parse_experiment({
        "name": "study_small",
        "systems": ["orbslam3"],
        "datasets": [clip],
        "backend": "local",
        "system_grid": {"orbslam3": {"n_features": [1000, 3000]}},
        "repeats": 2,
        "timeout_s": 600,
        "memory_limit_mb": 2048,
        "study": {"compare": "n_features", "appearance_datasets": appearance, **paper_claim_fields()},
    }, source=root / "study_small.yaml")
    sweep_dir = root / "sweep"
    result = run_sweep(exp, sweep_dir, workers=2, progress=False)
    assert not result.errors, result.errors
    report = write_report(sweep_dir, sweep_dir / "report")
    return sweep_dir, report


def test_study_figures_are_real_pngs(study_report) -> None:
    sweep_dir, report = study_report
    study = report.study
    assert study is not None
    names = sorted(p.name for p in study.figures)
    clip = f"study_traj_{CLIP_NAME}.png"
    for expected in (clip, f"study_points_{CLIP_NAME}.png", "study_scale_drift.png", "fig3_primary.png",
                     "fig4_secondary.png"):
        assert expected in names, names
    for path in study.figures:
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", path
        assert len(data) > 10_000, (path, len(data))
        assert path in report.figures
    md = report.markdown.read_text()
    page = report.html.read_text()
    for path in study.figures:
        rel = path.relative_to(report.markdown.parent).as_posix()
        assert f"({rel})" in md and f'src="{rel}"' in page
    assert "Study: findings against the paper" in md and "Study: findings against the paper" in page
    if not EUROC.is_dir():
        assert any("absent_clip skipped" in n for n in study.notes)


def test_findings_match_the_store(study_report) -> None:
    sweep_dir, report = study_report
    with sqlite3.connect(sweep_dir / "runs.sqlite") as conn:
        rows = conn.execute("SELECT status, params_json, metrics_json FROM runs").fetchall()
    assert len(rows) == 4
    findings = report.study.findings
    assert [(f.system, f.params, f.dataset) for f in findings] == [
        ("orbslam3", "n_features=1000", CLIP_NAME), ("orbslam3", "n_features=3000", CLIP_NAME)]
    saved = json.loads((report.markdown.parent / "study.json").read_text())
    for k, f in enumerate(findings):
        n = int(f.params.split("=")[1])
        arm = [r for r in rows if json.loads(r[1])["n_features"] == n]
        statuses = [r[0] for r in arm]
        metrics = [json.loads(r[2]) for r in arm]
        assert f.n_runs == 2
        assert f.n_ok == statuses.count("ok")
        assert f.status_counts == {s: statuses.count(s) for s in set(statuses)}
        assert f.n_initialised == sum(1 for m in metrics if (m.get("n_tracked") or 0) > 0)
        tracked = [m["tracked_fraction"] for m in metrics if m.get("tracked_fraction") is not None]
        assert f.median_tracked_fraction == pytest.approx(float(np.median(tracked)))
        ate = [m["ate_sim3_rmse"] for m in metrics if m.get("ate_sim3_rmse") is not None]
        assert f.n_ate == (1 if ate else 0) and f.n_scenes == 1  # one scene: its median is the median
        if ate:
            assert f.median_ate_sim3_rmse == pytest.approx(float(np.median(ate)))
        # ATE over the aligned length: at least the ATE over the whole reference (2 m out and back, under 10 m)
        assert math.isfinite(f.median_ate_per_length) == bool(ate)
        if ate:
            assert f.median_ate_per_length > f.median_ate_sim3_rmse / 10.0
        # a generated clip outside the catalog stands for none of the paper's datasets
        assert f.analogue is None and f.claim == "no counterpart in the paper" and f.agreement == "no test"
        assert saved["findings"][k]["n_ok"] == f.n_ok


def test_the_sweep_records_its_wall_time_and_the_study_its_cost(study_report) -> None:
    from harness.experiments.sweep.sweepdir import read_sessions

    sweep_dir, report = study_report
    sessions = read_sessions(sweep_dir)
    assert len(sessions) == 1 and sessions[0].n_run == 4 and sessions[0].workers == 2
    runs = json.loads((report.markdown.parent / "study.json").read_text())
    cost = runs["cost"]
    assert cost["wall_s"] == pytest.approx(sessions[0].wall_s) and cost["wall_s"] > 0
    with sqlite3.connect(sweep_dir / "runs.sqlite") as conn:
        rows = conn.execute("SELECT status, params_json, metrics_json FROM runs").fetchall()
    cpu = [json.loads(m).get("cpu_s") for _, _, m in rows]
    (system,) = cost["systems"]
    assert system["n_runs"] == 4 and system["cpu_s_total"] == pytest.approx(sum(c for c in cpu if c is not None))
    # each arm's two repeats are identical exactly when their statuses, tracked and correct fractions agree
    assert len(runs["repeats"]) == 2
    for rep in runs["repeats"]:
        n = int(rep["arm_id"].split("n_features=")[1].split(",")[0]) if "n_features=" in rep["arm_id"] else None
        arm = [(st, json.loads(m)) for st, p, m in rows if n is None or json.loads(p)["n_features"] == n]
        same = (len({st for st, _ in arm}) == 1 and len({m.get("tracked_fraction") for _, m in arm}) == 1
                and len({m.get("correct_fraction") for _, m in arm}) == 1)
        assert rep["n_runs"] == 2 and rep["identical"] == same
    findings = (report.markdown.parent / "findings.md").read_text()
    assert findings.startswith("# The study: study_small") and "## Study: cost and repeatability" in findings
    assert "## Study: findings against the paper" in findings and "## Study: scale drift" in findings
    # what 2 repeats per arm allow, said from the runs: 2/C(4, 2)
    assert "2 against 2 runs: 2/6 = 0.33" in findings
    # a second sweep over the finished folder runs nothing and records no session
    from harness.experiments.sweep.run import run_sweep

    assert run_sweep(sweep_dir / "experiment.yaml", sweep_dir, workers=0, progress=False).executed == 0
    assert len(read_sessions(sweep_dir)) == 1


def test_a_malformed_session_line_names_the_file_and_line(tmp_path: Path) -> None:
    from harness.errors import ExperimentError
    from harness.experiments.sweep.sweepdir import SweepSession, read_sessions, record_session

    record_session(tmp_path, SweepSession(10.0, 70.5, 3, 1, 2, 2))
    assert read_sessions(tmp_path) == [SweepSession(10.0, 70.5, 3, 1, 2, 2)] and read_sessions(tmp_path)[0].wall_s == 60.5
    with open(tmp_path / "sessions.jsonl", "a") as fh:
        fh.write('{"started": 1}\n')
    with pytest.raises(ExperimentError) as err:
        read_sessions(tmp_path)
    assert "line 2" in err.value.message and str(err.value.file).endswith("sessions.jsonl")


def test_drift_from_a_short_path_cannot_tell(study_report) -> None:
    from harness.experiments.study.geometry import dataset_reference
    from harness.traj.scale_drift import path_distance

    sweep_dir, report = study_report
    reference = dataset_reference(_clip()).reference
    assert reference is not None
    total = float(path_distance(reference.positions)[-1])
    assert 4.0 <= total < 10.0  # 2 m out and 2 m back, with the walk's sway and the turn
    legs = report.study.legs
    assert legs is not None and not legs.out_and_back  # a 2 m leg is no out-and-back to measure a ratio on
    assert len(legs.drifts) == 4 * 2  # every run against ground truth and against GPS
    md = report.markdown.read_text()
    assert "no out-and-back scene: the return leg is measured by experiments/paper_return.yaml" in md
    for d in legs.drifts:
        assert d.status == "cannot tell" and d.path_m <= total + 1e-9
        assert "shorter than 20 m" in d.reason or d.reason == "nothing tracked", d.reason
    saved = json.loads((report.markdown.parent / "study.json").read_text())
    assert [d["reason"] for d in saved["scale_drift_by_reference"]] == [d.reason for d in legs.drifts]
    assert [d["tracked_path_m"] for d in saved["scale_drift"]] == pytest.approx(
        [r.tracked_path_m for r in report.study.drift])


def test_fisher_verdict_equals_scipy_on_the_stored_counts(study_report) -> None:
    sweep_dir, report = study_report
    with sqlite3.connect(sweep_dir / "runs.sqlite") as conn:
        rows = conn.execute("SELECT status, params_json FROM runs").fetchall()
    ok = {1000: 0, 3000: 0}
    n = {1000: 0, 3000: 0}
    for status, params in rows:
        value = json.loads(params)["n_features"]
        n[value] += 1
        ok[value] += status == "ok"
    (v,) = report.study.verdicts
    assert (v.value_a, v.value_b, v.ok_a, v.n_a, v.ok_b, v.n_b) == (1000, 3000, ok[1000], 2, ok[3000], 2)
    expected = sps.fisher_exact([[ok[3000], 2 - ok[3000]], [ok[1000], 2 - ok[1000]]]).pvalue
    assert v.fisher_p == pytest.approx(expected, rel=1e-12)
    assert v.fisher_verdict == "not significant"  # 2 repeats per arm can never reach p < 0.05
    # verdicts.csv beside the report: every test of the study's family and of the pairwise comparisons
    with (report.markdown.parent / "verdicts.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert report.verdicts == report.markdown.parent / "verdicts.csv"
    for column in ("test", "n_a", "n_b", "statistic", "p", "p_holm", "effect", "ci_low", "ci_high", "metric",
                   "arm_a", "arm_b", "dataset"):
        assert column in rows[0], column
    study = [r for r in rows if r["family"] == "study"]
    assert [r["metric"] for r in study][0] == "success_rate" and study[0]["test"] == "fisher_exact"
    assert float(study[0]["p"]) == pytest.approx(expected, rel=1e-12)
    assert (int(study[0]["n_a"]), int(study[0]["n_b"])) == (2, 2) and study[0]["adjusted"] == "holm"
    finite = [float(r["p"]) for r in study if r["p"]]
    from harness.stats.pairtest import holm_adjust

    assert [float(r["p_holm"]) for r in study if r["p"]] == pytest.approx(holm_adjust(finite))
    assert {r["family"] for r in rows} == {"study", "pairwise"}
    assert "significant" not in {r["verdict"] for r in study}  # 2 against 2: nothing can be


def test_trajectory_legs_split_at_the_return(study_report) -> None:
    from harness.experiments.study.geometry import dataset_reference

    ref = dataset_reference(_clip())
    assert ref.kind == "ground truth" and ref.gps_xyz is not None and len(ref.gps_xyz) > 3
    assert ref.turn_s is not None
    t, p = ref.reference.timestamps_s, ref.reference.positions
    # the turn is the farthest point from the start, with path on both sides
    k = int(np.argmin(np.abs(t - ref.turn_s)))
    assert 0.25 * len(t) < k < 0.75 * len(t)
    assert np.linalg.norm(p[k, :2] - p[0, :2]) == pytest.approx(np.linalg.norm(p[:, :2] - p[0, :2], axis=1).max())


def test_verdict_logic_on_fixed_counts() -> None:
    v = feature_verdict(0, 5, 5, 5)
    assert v.fisher_p == pytest.approx(0.0079365, abs=1e-6) and v.fisher_verdict == "significant"
    v = feature_verdict(2, 5, 3, 5)
    assert v.fisher_p == pytest.approx(1.0) and v.fisher_verdict == "not significant"
    v = feature_verdict(1, 5, 5, 5, {"tracked_fraction": ([0.1, 0.2, 0.15, 0.3, 0.25], [0.9, 0.95, 0.97, 0.99, 0.92])})
    assert v.fisher_p == pytest.approx(sps.fisher_exact([[5, 0], [1, 4]]).pvalue)
    assert v.fisher_p == pytest.approx(0.047619, abs=1e-6)
    assert v.mannwhitney_p == pytest.approx(2 / 252)  # no ties: scipy's exact p
    # Holm over the verdict's two tests: 2 x 0.0079 = 0.016, then max(0.016, 1 x 0.0476) = 0.0476
    assert v.mannwhitney_p_holm == pytest.approx(4 / 252) and v.fisher_p_holm == pytest.approx(0.047619, abs=1e-6)
    assert v.fisher_verdict == v.mannwhitney_verdict == "significant"
    ties = feature_verdict(0, 5, 5, 5, {"tracked_fraction": ([0.0] * 5, [1.0] * 5)})  # the trail's 0/5 against 5/5
    assert ties.fisher_p == pytest.approx(2 / 252) and ties.mannwhitney_p == pytest.approx(2 / 252)
    effect = ties.test("success_rate")
    assert effect is not None and (effect.effect, effect.ci_low, effect.ci_high) == (1.0, 1.0, 1.0)
    v = feature_verdict(0, 0, 0, 0)
    assert math.isnan(v.fisher_p) and v.fisher_verdict == "n/a"


def test_agreement_with_the_paper() -> None:
    # a scene counts as ok (initialised) when more than half of its runs with a system outcome are
    assert SceneOutcome("seed0", 3, 2, 3).ok and not SceneOutcome("seed0", 3, 1, 3).ok
    assert not SceneOutcome("seed0", 2, 1, 2).ok  # one of two reruns is no majority
    ten = [SceneOutcome(f"seed{k}", 1, int(k < 9), 1) for k in range(10)]
    assert rate_verdict("tracks", ten).verdict == "agrees"  # 9 of 10: [0.55, 1.00] above one half
    assert rate_verdict("fails", ten).verdict == "differs"
    never = [SceneOutcome(f"seed{k}", 1, 0, 0) for k in range(10)]
    assert rate_verdict("fails", never).verdict == "agrees"
    assert rate_verdict("partial", never).verdict == "differs"  # never started: not "a small portion"
    assert rate_verdict("tracks", [SceneOutcome("seed0", 0, 0, 0)]).text() == (
        "no test: no scene with a run with a system outcome")  # crashed, timed out: nothing of the system
    assert rate_verdict(None, ten).text() == "no test: the paper says nothing of this arm here"


@pytest.mark.parametrize(
    ("system", "dataset", "params", "outcome"),
    [
        ("orbslam2", "synthetic_trail", {"n_features": 3000}, "tracks"),
        ("orbslam2", "synthetic_trail_long", {"n_features": 1000}, "fails"),
        ("orbslam2", "synthetic_trail", {}, "fails"),  # the default 1000 features
        ("orbslam2", "synthetic_forest", {"n_features": 3000}, "partial"),
        ("orbslam2", "synthetic_forest_calm", {"n_features": 1000}, "tracks"),
        ("dso", "synthetic_trail_long", {}, "tracks"),
        ("dso", "synthetic_forest", {}, "partial"),
        ("lsd_slam", "synthetic_forest", {}, "fails"),
        ("svo", "synthetic_trail", {}, "fails"),
        ("svo", "synthetic_forest_calm", {}, None),
        ("orbslam3", "synthetic_trail", {"n_features": 3000}, None),
        ("orbslam2", "synthetic_survey", {"n_features": 3000}, None),  # no counterpart in the paper
        ("dso", str(EUROC), {}, None),
    ],
)
def test_the_paper_claim_follows_the_dataset_it_stands_for(system: str, dataset: str, params: dict,
                                                           outcome: str | None) -> None:
    study = paper_study()
    kind, words = paper_claim(study, system, paper_analogue(dataset, study), params)
    assert kind == outcome, words
    assert words


def test_an_experiment_without_claims_states_none() -> None:
    study = parse_experiment({"name": "old", "systems": ["orbslam2"], "datasets": ["synthetic_trail"],
                              "study": {"compare": "n_features"}}).study
    assert study is not None and paper_analogue("synthetic_trail", study) is None
    assert paper_claim(study, "orbslam2", None, {"n_features": 3000}) == (None, NO_CLAIM_STATED)


def test_a_claim_field_is_validated() -> None:
    with pytest.raises(ConfigError, match="outcome"):
        parse_experiment({"name": "bad", "systems": ["dso"], "datasets": ["synthetic_trail"],
                          "study": {"claims": [{"system": "dso", "outcome": "maybe", "quote": "x"}]}})
    with pytest.raises(ConfigError, match="unknown key"):
        parse_experiment({"name": "bad", "systems": ["dso"], "datasets": ["synthetic_trail"],
                          "study": {"claims": [{"system": "dso", "quote": "x", "words": "y"}]}})


def test_aligned_length_weights_each_segment_by_its_frames() -> None:
    from harness.types.frames import FrameTable
    from harness.types.trajectory import Trajectory

    # the reference walks along x at 1 m/s for 40 s; the run tracks frames 0-9 in map 0 (9 m), frames 20-24 in
    # map 1 (4 m) and frames 30-31 in map 2 (2 frames: too few to align, left out)
    t = np.arange(41, dtype=np.float64)
    flat = np.tile([0.0, 0.0, 0.0, 1.0], (41, 1))
    reference = Trajectory(t, np.column_stack([t, np.zeros(41), np.zeros(41)]), flat)
    positions = np.full((41, 3), np.nan)
    segment = np.full(41, -1)
    for first, last, sid in ((0, 9, 0), (20, 24, 1), (30, 31, 2)):
        positions[first:last + 1] = 0.0
        segment[first:last + 1] = sid
    frames = FrameTable(index=np.arange(41), timestamps_s=t, state=np.full(41, "ok"), segment=segment,
                        positions=positions, quat_xyzw=flat)
    assert aligned_length_m(frames, reference) == pytest.approx((10 * 9.0 + 5 * 4.0) / 15)
    positions[:] = np.nan  # nothing tracked: no length
    assert math.isnan(aligned_length_m(frames, reference))


def test_farthest_interior_point() -> None:
    t = np.arange(5.0)
    out_back = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 0.1, 0], [0, 0.1, 0]], float)
    assert farthest_interior_point(t, out_back) == 2.0
    one_way = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0]], float)
    assert farthest_interior_point(t, one_way) is None


def test_system_grid_arms_and_errors(tmp_path: Path) -> None:
    base = {"name": "g", "systems": ["orbslam2", "dso", "orbslam3"], "datasets": ["synthetic_trail"], "repeats": 1}
    exp = parse_experiment({**base, "system_grid": {"orbslam2": {"n_features": [1000, 3000]},
                                                    "orbslam3": {"n_features": [1000, 3000]}}})
    assert [a.arm_id for a in exp.arms()] == [
        "orbslam2/synthetic_trail/n_features=1000", "orbslam2/synthetic_trail/n_features=3000",
        "dso/synthetic_trail/default",
        "orbslam3/synthetic_trail/n_features=1000", "orbslam3/synthetic_trail/n_features=3000",
    ]
    assert exp.grid_points("dso") == [{}]
    with pytest.raises(ConfigError) as err:
        parse_experiment({**base, "system_grid": {"svo": {"max_features": [100]}}}, source="x.yaml")
    assert "system_grid names ['svo']" in err.value.message
    with pytest.raises(ConfigError) as err:
        parse_experiment({**base, "params": {"n_features": 1000},
                          "system_grid": {"orbslam3": {"n_features": [1000]}}}, source="x.yaml")
    assert "system_grid.orbslam3" in err.value.message
    with pytest.raises(ConfigError):
        parse_experiment({**base, "system_grid": {"orbslam3": {"n_features": []}}}, source="x.yaml")
    from harness.errors import ExperimentError
    from harness.experiments.sweep.run import check_grid_params

    bad = parse_experiment({**base, "system_grid": {"dso": {"n_features": [1000]}}}, source="x.yaml")
    with pytest.raises(ExperimentError) as err:
        check_grid_params(bad)
    assert err.value.field == "system_grid.dso.n_features"


def test_shipped_paper_experiment(tmp_path: Path) -> None:
    exp = load_experiment(REPO / "experiments" / "paper.yaml")
    assert exp.systems == ["orbslam2", "dso", "orbslam3", "lsd_slam", "svo"]
    families = {d.name: d for d in exp.datasets if not isinstance(d, str)}
    assert list(families) == ["synthetic_trail", "synthetic_forest", "synthetic_forest_calm"]
    # the replicates are scenes: ten of each family, enough for the paired tests and the ok-rate rule
    assert [families[n].scenes for n in families] == [10, 10, 10]
    assert exp.repeats == 3 and len(exp.arms()) == 6 * 3
    plan = exp.plan(tmp_path)
    per_arm = {a.arm_id: sum(1 for p in plan if p.arm.arm_id == a.arm_id) for a in exp.arms()}
    assert set(per_arm.values()) == {12, 10}  # the first scene of trail and flight three times, the others once
    assert len(plan) == 6 * (12 + 12 + 10) and not any("pacing" in p.spec.params for p in plan)  # lockstep
    assert exp.study is not None and exp.study.compare == "n_features"
    assert exp.study.appearance_datasets[-1] == "euroc"  # the catalog entry: skipped with a note until prepared
    data = yaml.safe_load((REPO / "experiments" / "paper.yaml").read_text())
    assert "backend" not in data  # every system on its default backend
    ret = load_experiment(REPO / "experiments" / "paper_return.yaml")
    (long,) = ret.datasets
    assert not isinstance(long, str) and long.scenes == 3
    assert long.scene_params(0).motion.length_m >= 100 and long.scene_params(0).motion.return_leg


def test_shipped_feature_count_finding(tmp_path: Path) -> None:
    exp = load_experiment(REPO / "experiments" / "paper_features.yaml")
    assert (exp.systems, exp.datasets, exp.repeats) == (["orbslam2"], ["synthetic_trail"], 5)
    assert exp.grid["n_features"] == [1000, 3000] and exp.study is not None and exp.study.compare == "n_features"
    plan = exp.plan(tmp_path)
    assert len(plan) == 10 and {p.spec.backend for p in plan} == {"docker"}  # ORB-SLAM2's default backend


def test_shipped_mapping_time_comparison(tmp_path: Path) -> None:
    exp = load_experiment(REPO / "experiments" / "paper_mapping_time.yaml")
    assert (exp.systems, exp.repeats, exp.grid["n_features"]) == (["orbslam3"], 5, [1000, 3000])
    assert exp.study is not None and exp.study.compare == "n_features"
    plan = exp.plan(tmp_path)
    assert len(plan) == 30
    # every run fed in real time, leaving mapping four times its tracking: the realtime control of the study
    assert {(p.spec.params["pacing"], p.spec.params["idle_ratio"]) for p in plan} == {("realtime", 4)}


def test_interval_figure_draws_the_measured_values_and_counts_the_rest(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from harness.experiments.study.legs import DriftEntry
    from harness.experiments.study.legs_report import interval_figure

    def entry(arm: str, reference: str, value: float, ci: tuple[float, float] | None) -> DriftEntry:
        status, reason = ("measured", "") if ci is not None else ("cannot tell", "too wide")
        lo, hi = ci or (math.nan, math.nan)
        return DriftEntry(arm.split("/")[0], arm, "", "fam", "seed0", 0, "ok", reference, status, reason, value, lo,
                          hi, 120.0)

    rows = [entry("a/f/default", "ground_truth", 4.0, (2.5, 6.0)), entry("a/f/default", "gps", 5.5, None),
            entry("b/f/default", "gps", -1.0, (-3.0, 0.5))]
    drawn = tmp_path / "drift.png"
    interval_figure(rows, [r.drift_pct_per_100m for r in rows], {}, "drift", 0.0, drawn)
    unsure = tmp_path / "unsure.png"
    interval_figure(rows[1:2], [5.5], {}, "drift", 0.0, unsure)
    assert drawn.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and drawn.stat().st_size > 10_000
    assert drawn.read_bytes() != unsure.read_bytes()
