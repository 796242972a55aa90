"""The study's comparisons paired by scene: one value per arm and scene, the feature-count verdicts, verdicts.csv's
design / n_pairs / floor, the families with each system once and the paper's pair, on records of generated sweeps
with several scenes (and one scene, the older design)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from harness.experiments.by_scene import NO_COMMON_SCENE, arm_tests, scene_values
from harness.experiments.config import DEFAULT_MARGINS, StudyConfig
from harness.experiments.study.families import MAIN, PAIR, family_rows, family_verdict_rows, system_arms
from harness.experiments.verdicts import CSV_COLUMNS, study_verdicts, verdict_rows, write_verdicts_csv
from harness.stats.pairtest import FISHER, INDEPENDENT, MCNEMAR, NO_TEST, PAIRED, WILCOXON, holm_adjust
from tests._paired_fixtures import as_sweep, scene_run
from tests._study_findings_fixtures import paper_study

METRICS = ["tracked_fraction", "correct_fraction"]


def _feature_count_sweep(n_scenes: int = 10, reruns_of_first: int = 1, skip_b: tuple[int, ...] = ()) -> list:
    """ORB-SLAM2 at 1000 features loses every scene (tracked 0.2-0.3), at 3000 tracks it (0.9-0.95)."""
    runs = []
    for k in range(n_scenes):
        for rep in range(reruns_of_first if k == 0 else 1):
            runs.append(scene_run("orbslam2", k, status="lost", tracked=0.2 + 0.01 * k + 0.001 * rep,
                                  correct_fraction=0.1 + 0.01 * k, params={"n_features": 1000}, repeat=rep))
            if k not in skip_b:
                runs.append(scene_run("orbslam2", k, tracked=0.9 + 0.005 * k - 0.001 * rep,
                                      correct_fraction=0.8 + 0.01 * k, params={"n_features": 3000}, repeat=rep))
    return as_sweep(runs)


def test_one_value_per_scene_is_the_median_of_its_reruns_and_ok_by_majority() -> None:
    runs = [scene_run("dso", 0, tracked=0.5, repeat=0), scene_run("dso", 0, status="lost", tracked=0.1, repeat=1),
            scene_run("dso", 0, tracked=0.9, repeat=2), scene_run("dso", 1, tracked=0.4, repeat=0),
            scene_run("dso", 1, status="lost", tracked=0.2, repeat=1)]
    values = scene_values(runs, ["tracked_fraction"])
    assert values["seed0"].values["tracked_fraction"] == 0.5 and values["seed0"].ok  # 2 of 3 ok
    assert values["seed1"].values["tracked_fraction"] == pytest.approx(0.3)
    assert not values["seed1"].ok  # 1 of 2 is not most


def test_a_difference_on_ten_of_ten_scenes_is_significant_after_holm_with_its_floor() -> None:
    (v,) = study_verdicts(_feature_count_sweep(reruns_of_first=3), "n_features", METRICS, alpha=0.05,
                          margins=DEFAULT_MARGINS)
    assert (v.design, v.n_pairs, v.dataset) == (PAIRED, 10, "synthetic_trail")
    assert [t.test for t in v.tests] == [MCNEMAR, WILCOXON, WILCOXON]
    assert (v.ok_a, v.n_a, v.ok_b, v.n_b) == (0, 10, 10, 10)  # scenes, not runs: the reruns are one value
    for t in v.tests:
        assert t.n_pairs == 10 and t.floor == pytest.approx(2 / 1024) and t.p == pytest.approx(2 / 1024)
    assert [t.p_holm for t in v.tests] == pytest.approx(holm_adjust([2 / 1024] * 3))
    assert v.words == ("significant",) * 3
    assert v.tests[1].effect == pytest.approx(0.7, abs=0.03)  # the median paired difference of tracked fraction
    assert v.tests[1].ci_low > 0.6


def test_a_scene_one_arm_lacks_is_left_out_of_the_pair() -> None:
    (v,) = study_verdicts(_feature_count_sweep(skip_b=(9,)), "n_features", METRICS, alpha=0.05)
    assert v.n_pairs == 9 and all(t.n_pairs == 9 for t in v.tests)
    assert v.tests[1].floor == pytest.approx(2 / 512)


def test_a_one_scene_sweep_is_independent_reruns_of_that_scene() -> None:
    runs = as_sweep([scene_run("orbslam2", 0, status="lost", tracked=0.2 + 0.01 * r, params={"n_features": 1000},
                               repeat=r) for r in range(3)]
                    + [scene_run("orbslam2", 0, tracked=0.9 + 0.01 * r, params={"n_features": 3000}, repeat=r)
                       for r in range(3)])  # fmt: skip
    (v,) = study_verdicts(runs, "n_features", ["tracked_fraction"], alpha=0.05, margins=DEFAULT_MARGINS)
    assert v.design == INDEPENDENT and v.n_pairs == 0 and v.reason == "reruns of one scene (seed0)"
    assert [t.test for t in v.tests] == [FISHER, "mann_whitney_exact"] and (v.n_a, v.n_b) == (3, 3)
    assert all(t.floor == pytest.approx(0.1) for t in v.tests)  # 2 / C(6, 3): nothing can reach 0.05
    assert v.words[1].startswith("no test: the smallest attainable p is 0.1")


def test_no_common_scene_is_no_test_with_its_reason(tmp_path: Path) -> None:
    runs = as_sweep([scene_run("orbslam2", 0, params={"n_features": 1000}),
                     scene_run("orbslam2", 1, params={"n_features": 3000})])
    (v,) = study_verdicts(runs, "n_features", ["tracked_fraction"], alpha=0.05)
    assert all(t.test == NO_TEST for t in v.tests)
    path = write_verdicts_csv(tmp_path / "verdicts.csv", verdict_rows([], {}, [v]))
    rows = list(csv.DictReader(path.open()))
    assert {r["verdict"] for r in rows} == {f"no test: {NO_COMMON_SCENE}"} and {r["design"] for r in rows} == {"none"}


def test_equal_arms_are_called_no_difference_only_inside_the_margin() -> None:
    runs = [scene_run("orbslam2", k, tracked=0.9 + 0.01 * (k % 3) + (0.002 * (-1) ** k if n == 3000 else 0.0),
                      params={"n_features": n}) for k in range(10) for n in (1000, 3000)]  # fmt: skip
    (v,) = study_verdicts(as_sweep(runs), "n_features", ["tracked_fraction"], alpha=0.05,
                          margins={"tracked_fraction": 0.05})
    assert v.words[1] == "no difference within +-0.05"
    (tight,) = study_verdicts(as_sweep(runs), "n_features", ["tracked_fraction"], alpha=0.05, margins={})
    assert tight.words[1] == "not shown (inconclusive; no margin stated)"  # never "n.s."


def test_verdicts_csv_has_design_n_pairs_and_floor(tmp_path: Path) -> None:
    v = study_verdicts(_feature_count_sweep(), "n_features", METRICS, alpha=0.05)
    path = write_verdicts_csv(tmp_path / "verdicts.csv", verdict_rows([], {}, v))
    rows = list(csv.DictReader(path.open()))
    assert tuple(rows[0]) == CSV_COLUMNS and {"design", "n_pairs", "floor"} <= set(CSV_COLUMNS)
    assert [(r["design"], r["n_pairs"]) for r in rows] == [("paired", "10")] * 3
    assert float(rows[0]["floor"]) == pytest.approx(2 / 1024)


def _families_sweep() -> list:
    """Ten trail scenes: ORB-SLAM2 at 1000 (lost) and 3000, ORB-SLAM3 and DSO tracking, SVO not starting."""
    runs = []
    for k in range(10):
        runs.append(scene_run("orbslam2", k, status="lost", tracked=0.1, params={"n_features": 1000}))
        runs.append(scene_run("orbslam2", k, tracked=0.95, params={"n_features": 3000}))
        runs.append(scene_run("orbslam3", k, tracked=0.9 + 0.001 * k))
        runs.append(scene_run("dso", k, tracked=0.95 + 0.004 * (-1) ** k))
        runs.append(scene_run("svo", k, status="not_initialised", tracked=0.0))
    return runs


def test_a_family_counts_each_system_once_and_the_papers_pair_is_a_row(tmp_path: Path) -> None:
    study = paper_study()
    runs = _families_sweep()
    arms = system_arms(runs, study)
    assert arms["orbslam2"].label == "orbslam2 n_features=3000" and len(arms["orbslam2"].runs) == 10
    assert {r.plan.params["n_features"] for r in arms["orbslam2"].runs} == {3000}
    rows = family_rows(runs, study, 0.05, n_boot=500)
    main = [r for r in rows if r.comparison == MAIN]
    assert [(r.group_a, r.group_b) for r in main] == [("orbslam2 n_features=3000", "dso"), ("orbslam3", "dso")]
    assert all(r.design == PAIRED and r.n_pairs == 10 and r.n_a == 10 for r in main)
    flat = [t for r in main for t in r.tests]
    assert [t.p_holm for t in flat] == pytest.approx(holm_adjust([t.p for t in flat]))  # one family: 4 tests
    with_svo = [r for r in rows if r.comparison.startswith("feature-based vs direct and semi-direct")]
    assert len(with_svo) == 4 and with_svo[0].verdict == "differs"  # SVO never starts: 10 of 10 scenes
    (pair,) = [r for r in rows if r.comparison == PAIR]
    assert (pair.group_a, pair.group_b, pair.n_pairs) == ("orbslam2 n_features=3000", "dso", 10)
    assert pair.verdict == "agrees"  # within 0.05 on every scene, all ok
    csv_rows = list(csv.DictReader(write_verdicts_csv(tmp_path / "v.csv", family_verdict_rows(rows, 0.05)).open()))
    pair_rows = [r for r in csv_rows if r["family"] == f"families: {PAIR}"]
    assert [(r["arm_a"], r["arm_b"], r["design"], r["n_pairs"]) for r in pair_rows] == [
        ("orbslam2 n_features=3000", "dso", "paired", "10")] * 2
    assert math.isfinite(float(pair_rows[1]["floor"]))


def test_the_margins_are_config_with_defaults() -> None:
    assert StudyConfig().margins == DEFAULT_MARGINS
    assert StudyConfig(margins={"tracked_fraction": 0.1}).margins == {"tracked_fraction": 0.1}


def test_arm_tests_need_two_common_scenes_for_a_paired_design() -> None:
    a = [scene_run("dso", 0), scene_run("dso", 1)]
    b = [scene_run("svo", 0, status="lost", tracked=0.0), scene_run("svo", 2, status="lost", tracked=0.0)]
    at = arm_tests(a, b, ["tracked_fraction"])
    assert at.design == INDEPENDENT and at.scenes == ("seed0",)


def test_cumulative_curves_count_scenes_not_runs(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from harness.experiments.study.scene_curves import curves_section, scene_curves

    runs = [scene_run("dso", k, tracked=0.9, correct_fraction=0.1 * k, ate_sim3_rmse=0.05 * (k + 1), repeat=r)
            for k in range(10) for r in range(3 if k == 0 else 1)]  # fmt: skip
    runs += [scene_run("svo", k, status="lost", tracked=0.1, correct_fraction=0.0) for k in range(4)]
    dso, svo = scene_curves(runs)
    assert (dso.family, dso.n_scenes, svo.n_scenes) == ("synthetic_trail", 10, 4)  # the reruns are one scene
    assert dso.share_correct_at_least(0.5) == pytest.approx(0.5)  # scenes 5..9
    assert dso.share_ate_at_most(0.25) == pytest.approx(0.5)  # 0.05 .. 0.25
    assert svo.share_ate_at_most(1e9) == 0.0  # no ATE on any scene: never below an error
    figures: list[Path] = []
    sec = curves_section([dso, svo], tmp_path, tmp_path, figures)
    assert [p.name for p in figures] == ["study_curves_synthetic_trail.png"]
    assert figures[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and sec.title == "Study: cumulative curves over scenes"


def test_spread_within_a_scene_comes_from_its_reruns_only(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from harness.experiments.study.scene_curves import scene_spreads, spread_section

    runs = [scene_run("orbslam3", 0, tracked=t, ate_sim3_rmse=a, repeat=r)
            for r, (t, a) in enumerate([(0.9, 0.1), (0.6, 0.3), (0.8, float("nan"))])]  # fmt: skip
    runs += [scene_run("orbslam3", k, tracked=0.5) for k in range(1, 5)]
    (spread,) = scene_spreads(runs)
    assert (spread.scene, spread.n_runs) == ("seed0", 3)
    assert spread.tracked_range == pytest.approx(0.3) and spread.ate_range == pytest.approx(0.2)
    figures: list[Path] = []
    spread_section([spread], tmp_path, tmp_path, figures)
    assert figures[0].name == "study_spread_within_scene.png" and figures[0].stat().st_size > 1000


def test_pairwise_comparisons_pair_arms_that_share_scenes() -> None:
    from harness.experiments.sweep.sweepdir import sweep_samples
    from harness.stats.arms import ArmKey, compare_arms, comparison_verdict

    runs = _feature_count_sweep(reruns_of_first=3)
    arms = [ArmKey(f"orbslam2/synthetic_trail/n_features={n}", "orbslam2", "synthetic_trail", {"n_features": n})
            for n in (1000, 3000)]  # fmt: skip
    directions = {"tracked_fraction": True}
    out = compare_arms(sweep_samples(runs), arms, ["tracked_fraction"])
    assert [(c.metric, c.design, c.n_pairs) for c in out] == [("success_rate", PAIRED, 10),
                                                              ("tracked_fraction", PAIRED, 10)]
    assert all(comparison_verdict(c, directions, holm=True) == "B better" and c.p == pytest.approx(2 / 1024)
               for c in out)  # fmt: skip
    assert (out[0].median_a, out[0].median_b) == (0.0, 1.0)  # the shares of scenes ok
    assert out[1].median_a == pytest.approx(0.245) and out[1].arm_b == arms[1].arm_id  # over scenes
    one_scene = [r for r in runs if r.plan.scene == "seed0"]  # three reruns of one scene: independent samples
    (ok, tracked) = compare_arms(sweep_samples(one_scene), arms, ["tracked_fraction"])
    assert tracked.design == INDEPENDENT and tracked.n_a == 3
    assert comparison_verdict(tracked, {}, holm=True) == "not shown"


def test_an_arm_without_a_finished_run_gets_a_no_test_row(tmp_path: Path) -> None:
    from harness.experiments.sweep.sweepdir import SweepRun

    done = [scene_run("orbslam2", k, params={"n_features": 1000}) for k in range(3)]
    planned = [SweepRun(scene_run("orbslam2", k, params={"n_features": 3000}).plan, None) for k in range(3)]
    (v,) = study_verdicts(as_sweep(done) + planned, "n_features", ["tracked_fraction"], alpha=0.05)
    assert v.design == NO_TEST and v.words == (f"no test: {NO_COMMON_SCENE}",) * 2 and (v.n_a, v.n_b) == (0, 0)


def test_the_verdict_table_states_what_reruns_of_one_scene_allow() -> None:
    from harness.experiments.verdicts import verdict_section

    runs = as_sweep([scene_run("orbslam2", 0, params={"n_features": n}, repeat=r) for n in (1000, 3000)
                     for r in range(2)])  # fmt: skip
    text = "\n".join(verdict_section(study_verdicts(runs, "n_features", ["tracked_fraction"], alpha=0.05),
                                     "n_features", 0.05).md)  # fmt: skip
    assert "2 against 2 runs: 2/6 = 0.33" in text and "independent: reruns of one scene (seed0)" in text
    paired = "\n".join(verdict_section(study_verdicts(_feature_count_sweep(), "n_features", METRICS, alpha=0.05),
                                       "n_features", 0.05).md)  # fmt: skip
    assert "runs: 2/" not in paired and "paired (10 scenes)" in paired


@pytest.mark.parametrize("experiment", ["paper", "paper_return"])
def test_the_shipped_study_json_reads_and_writes_back_the_same(experiment: str) -> None:
    """Each verdict (and each family row) of a shipped study.json read with from_dict and written with to_dict
    gives the file's entry: the keys in their order and every value, the flat copies of the tests included."""
    import json

    from harness.experiments.document import json_safe
    from harness.experiments.study.families import FamilyRow
    from harness.stats.arms import FeatureVerdict

    path = Path(__file__).resolve().parent.parent / "experiments" / "results" / experiment / "study.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    if experiment == "paper":  # the out-and-back compares no parameter: its file has no verdict to read
        assert len(data["verdicts"]) == 3 and len(data["paper_findings"]["families"]) == 33
    for entry in data["verdicts"]:
        back = json_safe(FeatureVerdict.from_dict(entry).to_dict())
        assert json.dumps(back) == json.dumps(entry)
    for entry in data["paper_findings"].get("families", []):
        assert json.dumps(json_safe(FamilyRow.from_dict(entry).to_dict())) == json.dumps(entry)
    verdicts = [FeatureVerdict.from_dict(e) for e in data["verdicts"]]
    for v in verdicts:  # what the files do not hold is restored from what they do
        assert (v.tests[1].median_a, v.tests[0].median_a) == (v.median_tracked_a, v.ok_a / v.n_a)
        assert v.tests[0].arm_b == f"{v.param}={v.value_b}"
