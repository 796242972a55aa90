"""The nightly per scene, on generated runs in real results databases (no system runs): each scene is compared
with its own baseline, an arm regresses when a strict majority of its scenes is worse (a change injected on most
scenes is flagged, one noisy scene is not), an older baseline and history written before scenes still read, and the
history page shows one row per scene under each arm and passes the browser check."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from harness.experiments.config import parse_experiment
from harness.experiments.nightly.baselines import MIGRATIONS, load_baseline
from harness.experiments.nightly.history import load_history, record_night
from harness.experiments.nightly.page import write_history
from harness.experiments.nightly.run import NightlyResult, check_arms, write_junit
from harness.experiments.nightly.scenes import arm_verdicts, majority, scene_verdict
from harness.experiments.sweep.sweepdir import open_store
from harness.run.model import RunRecord
from harness.stats.arms import Sample
from tests._browser import check_page
from tests._nightly_fixtures import SCENE_ARM, SCENE_LEVELS, scene_runs

METRICS = ["tracked_fraction", "ate_sim3_rmse"]
EXPERIMENT = parse_experiment({"name": "nightly_scenes", "systems": ["orbslam3"], "datasets": ["synthetic_forest"]})


def dropped(levels: dict[str, float], scenes: list[str], by: float = 0.25) -> dict[str, float]:
    return {s: v - by if s in scenes else v for s, v in levels.items()}


def judged(base: list, current: list) -> tuple[dict, dict]:
    """(verdict by (scene, metric), ArmVerdict by metric) of ``current`` against ``base``."""
    checks = check_arms(base, current, METRICS, EXPERIMENT)
    return {(c.scene, c.metric): c for c in checks}, {v.metric: v for v in arm_verdicts(checks)}


def test_the_majority_rule() -> None:
    assert [majority(n) for n in range(1, 7)] == [1, 2, 2, 3, 3, 4]
    cases = {  # (scenes, regressed, missing, improved) -> verdict
        (1, 1, 0, 0): "regressed", (1, 0, 0, 1): "improved", (2, 1, 0, 0): "pass", (3, 1, 0, 0): "pass",
        (3, 2, 0, 0): "regressed", (4, 2, 0, 0): "pass", (5, 2, 0, 0): "pass", (5, 3, 0, 0): "regressed",
        (5, 1, 2, 0): "regressed", (3, 0, 2, 0): "missing", (5, 0, 0, 3): "improved", (5, 2, 0, 2): "pass",
        (0, 0, 0, 0): "new",
    }  # fmt: skip
    assert {k: scene_verdict(*k) for k in cases} == cases


def test_a_change_on_most_scenes_regresses_and_one_noisy_scene_does_not() -> None:
    base = scene_runs("base", SCENE_LEVELS)
    # each scene against its own band: the band's centre is that scene's baseline median
    checks, _ = judged(base, scene_runs("rerun", SCENE_LEVELS))
    assert {s: checks[(s, "tracked_fraction")].baseline_median for s in SCENE_LEVELS} == pytest.approx(SCENE_LEVELS)
    assert all(c.verdict == "pass" for c in checks.values())

    checks, over = judged(base, scene_runs("most", dropped(SCENE_LEVELS, ["seed0", "seed1", "seed3", "seed4"])))
    assert [s for s in SCENE_LEVELS if checks[(s, "tracked_fraction")].verdict == "regressed"] == [
        "seed0", "seed1", "seed3", "seed4"]
    assert checks[("seed2", "tracked_fraction")].verdict == "pass"
    assert (over["tracked_fraction"].verdict, over["tracked_fraction"].n_regressed) == ("regressed", 4)
    assert over["ate_sim3_rmse"].n_scenes == 5

    checks, over = judged(base, scene_runs("noisy", dropped(SCENE_LEVELS, ["seed2"])))
    assert checks[("seed2", "tracked_fraction")].verdict == "regressed"  # shown...
    assert (over["tracked_fraction"].verdict, over["tracked_fraction"].n_bad) == ("pass", 1)  # ...no verdict
    result = NightlyResult("n", "main", Path("."), Path("."), checks=list(checks.values()),
                           verdicts=list(over.values()))  # fmt: skip
    assert not result.regressed and result.count("regressed") == 0


def _old_store(root: Path) -> None:
    """A results database as the nightly wrote it before scenes (version 2 of the experiments component): one
    baseline of 2 runs and one night of 2 runs with its checks, one arm on the trail clip."""
    arm = "orbslam3/trail_clip80/default"
    with open_store(root / "runs.sqlite") as store:
        store.apply_migrations("experiments", MIGRATIONS[:2])
        for i, tracked in enumerate((0.95, 0.96, 0.5, 0.52)):
            store.add(RunRecord(run_id=f"r{i}", key=f"r{i}", run_dir=root / f"r{i}", status="ok", system="orbslam3",
                                metrics={"tracked_fraction": tracked}, params={}, dataset="/data/trail_clip80",
                                repeat=i % 2, created_at=float(i)))  # fmt: skip
        with store.transaction() as conn:
            conn.execute("INSERT INTO baselines VALUES (1, 'main', 'nightly_test', 0, '0.1', '{}', '/x/n1')")
            conn.executemany("INSERT INTO baseline_runs VALUES (1, ?, ?, ?, 'ok', ?)",
                             [(arm, 0, "r0", '{"tracked_fraction": 0.95}'),
                              (arm, 1, "r1", '{"tracked_fraction": 0.96}')])  # fmt: skip
            conn.execute("INSERT INTO nights VALUES ('20261201T021700Z', 'nightly_test', 'main', 1, 1, NULL, NULL, 0)")
            conn.executemany("INSERT INTO night_runs VALUES ('20261201T021700Z', ?, ?, ?)",
                             [(arm, 0, "r2"), (arm, 1, "r3")])  # fmt: skip
            conn.execute("INSERT INTO night_checks VALUES ('20261201T021700Z', ?, 'tracked_fraction', 'higher', 2, 2, "
                         "0.955, 0.51, 0.925, 0.985, 'regressed')", (arm,))  # fmt: skip


def test_an_older_baseline_and_history_read_as_one_scene_per_arm(tmp_path: Path) -> None:
    _old_store(tmp_path)
    with open_store(tmp_path / "runs.sqlite") as store:
        assert store.schema_version("experiments") == 2
        baseline = load_baseline(store, "main")  # migrates to the current schema
        assert store.schema_version("experiments") == len(MIGRATIONS)
        history = load_history(store)
    assert baseline is not None and [r.scene for r in baseline.runs] == ["trail_clip80", "trail_clip80"]
    # tonight's runs on the same single dataset are compared with it, whether they carry the scene or not
    arm = baseline.runs[0].arm_id
    tonight = [Sample(arm, "ok", {"tracked_fraction": 0.5}, True)] * 2
    checks = check_arms(list(baseline.runs), tonight, ["tracked_fraction"], EXPERIMENT)
    assert [(c.scene, c.metric, c.verdict) for c in checks] == [
        ("trail_clip80", "success_rate", "pass"), ("trail_clip80", "tracked_fraction", "regressed")]
    assert [v.verdict for v in arm_verdicts(checks)] == ["pass", "regressed"]  # one scene: its own verdict
    (night,) = history.nights
    assert [r.scene for r in night.runs] == ["trail_clip80"] * 2 and night.checks[0].scene == "trail_clip80"
    assert [(v.metric, v.n_scenes, v.verdict) for v in night.arm_verdicts] == [("tracked_fraction", 1, "regressed")]
    assert night.regressed
    text = write_history(tmp_path).html.read_text()
    assert text.count('class="regressed"') == 1 and "<td>trail_clip80</td>" in text


def _scene_nights(root: Path) -> tuple[list[str], list[NightlyResult]]:
    """Three nights of one arm on the five scenes in a real results database, recorded as run_nightly records
    them: the baseline, a night with one noisy scene (seed2), a night with a change on four scenes."""
    names = ["20261201T021700Z", "20261202T021700Z", "20261203T021700Z"]
    nights = [SCENE_LEVELS, dropped(SCENE_LEVELS, ["seed2"]), dropped(SCENE_LEVELS, ["seed0", "seed1", "seed3",
                                                                                        "seed4"])]  # fmt: skip
    base = scene_runs(names[0], SCENE_LEVELS)
    results = []
    with open_store(root / "runs.sqlite") as store:
        for i, (name, levels) in enumerate(zip(names, nights)):
            runs = base if i == 0 else scene_runs(name, levels)
            for r in runs:
                store.add(RunRecord(run_id=r.run_id, key=r.run_id, run_dir=root / name / r.run_id, status=r.status,
                                    metrics=r.metrics, params={}, system="orbslam3", repeat=r.repeat,
                                    dataset=f"/data/scenes/synthetic_forest_{r.scene}_0123456789",
                                    created_at=float(i)))  # fmt: skip
            checks = check_arms(base, runs, METRICS, EXPERIMENT) if i else []
            result = NightlyResult("nightly_scenes", "main", root / name, root / "runs.sqlite", checks=checks,
                                   verdicts=arm_verdicts(checks), compared=bool(i))  # fmt: skip
            record_night(store, name, experiment="nightly_scenes", baseline="main", runs=runs, checks=checks,
                         verdicts=result.verdicts, compared_with=1 if i else None, saved_as=None if i else 1,
                         report=None, n_errors=0)  # fmt: skip
            results.append(result)
    return names, results


def test_the_page_shows_every_scene_under_its_arm_and_flags_only_the_change_on_most_scenes(
    tmp_path: Path, screenshots: Path
) -> None:
    names, (_, noisy, most) = _scene_nights(tmp_path)
    assert not noisy.regressed and most.regressed
    with open_store(tmp_path / "runs.sqlite") as store:
        history = load_history(store)
    stored = history.nights[2].arm_verdicts
    assert [(v.metric, v.n_bad, v.verdict) for v in stored] == [(v.metric, v.n_bad, v.verdict) for v in most.verdicts]
    assert [n.regressed for n in history.nights] == [False, False, True]

    result = write_history(tmp_path)
    assert result.regressions[(SCENE_ARM, "tracked_fraction")] == [names[2]]  # the noisy night is not marked
    text = result.html.read_text()
    assert text.count('class="regressed"') == 1
    row = re.search(rf'<tr id="night-{names[2]}" class="regressed">(.*?)</tr>', text)
    assert row and "tracked_fraction (4 of 5 scenes)" in row.group(1)
    noisy_row = re.search(rf'<tr id="night-{names[1]}">(.*?)</tr>', text)
    assert noisy_row and f"{SCENE_ARM} seed2: tracked_fraction" in noisy_row.group(1)
    # the latest night's table of scenes: one row per scene, then the verdict over scenes
    for scene in SCENE_LEVELS:
        assert f"<tr><td>{scene}</td><td>2</td>" in text
    assert re.search(r"<td>over scenes</td><td>10</td>.*?4 of 5 scenes worse: regressed", text)
    assert "Regressed on the latest night: tracked_fraction of orbslam3/synthetic_forest/default, worse on 4 of 5" in text
    check = check_page(result.html, widths=(1280, 390), screenshot_dir=screenshots)
    assert check.n_images == len(result.figures) == 3

    suite = ET.parse(write_junit(most, tmp_path / "junit.xml")).getroot()
    assert suite.get("tests") == str(len(most.verdicts)) and int(suite.get("failures") or 0) >= 1
    failure = next(c for c in suite.iter("testcase") if c.get("name") == "tracked_fraction").find("failure")
    assert failure is not None and failure.text and failure.text.count("scene seed") == 5
    assert math.isfinite(most.checks[0].low)
