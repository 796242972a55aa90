"""The paper's remaining findings (harness.experiments.study.paper_findings): every verdict function on fixed inputs
(agrees, differs, cannot tell), and the whole report on a fabricated sweep (tests/_study_findings_fixtures.py)
checked against its store and run folders."""

from __future__ import annotations

import csv
import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from harness.experiments.config import load_experiment
from harness.experiments.study.appearance_order import (
    ORDERINGS,
    Ordering,
    PairCheck,
    ordering_verdict,
    pair_verdict,
)
from harness.experiments.study.clouds import (
    density_verdict,
    ground_fractions,
    ground_verdict,
    height_above_ground,
)
from harness.experiments.study.common import AGREES, CANNOT_TELL, DIFFERS, NO_CLAIM, NO_TEST, NOT_TESTABLE, majority
from harness.experiments.study.families import PAIR
from harness.experiments.study.legs import LegEntry, leg_claim, legs_verdict
from harness.experiments.study.loops import LoopRun, count_closures, loop_verdict
from harness.experiments.study.no_difference import no_difference_verdict
from harness.run.folder import RunFolder
from harness.stats.pairtest import holm_family, paired_test
from tests._study_findings_fixtures import (
    CLIP_NAME,
    MAP_SCALE,
    RETURN_YAML,
    FakeRun,
    out_and_back_clip,
    paper_study,
    write_fake_sweep,
)

RNG = np.random.default_rng(1)
PAPER = paper_study()
RETURN_CLAIMS = load_experiment(RETURN_YAML).study.return_leg


# -- verdict functions ---------------------------------------------------------------------------------------


def test_pair_verdict() -> None:
    low = RNG.normal(1.0, 0.1, 40)
    high = RNG.normal(2.0, 0.1, 40)
    assert pair_verdict(high, low)[0].verdict == AGREES
    assert pair_verdict(low, high)[0].verdict == DIFFERS
    same = pair_verdict(RNG.normal(1.0, 0.1, 40), RNG.normal(1.0, 0.1, 40))[0]
    assert same.verdict == CANNOT_TELL and "no clear difference" in same.why
    few = pair_verdict(high[:4], low)[0]
    assert few.verdict == NO_TEST and "fewer than 5" in few.why
    _, numbers = pair_verdict(high, low)
    assert numbers["median_higher"] == pytest.approx(np.median(high))
    assert numbers["median_lower"] == pytest.approx(np.median(low))


def test_ordering_verdict_needs_both_roles() -> None:
    o = Ordering("Fig. 3a", "luminance_change", "forest", "classic", "claim")

    def pair(verdict: str) -> PairCheck:
        return PairCheck("Fig. 3a", "luminance_change", "a", "b", 30, 30, 2.0, 1.0, 1e-6, 0.5, 1.5, verdict, "")

    roles = {"forest": ["a", "c"], "classic": ["b"]}
    assert ordering_verdict([pair(AGREES), pair(AGREES)], o, roles).verdict == AGREES
    assert ordering_verdict([pair(AGREES), pair(DIFFERS)], o, roles).verdict == DIFFERS
    assert ordering_verdict([pair(AGREES), pair(CANNOT_TELL)], o, roles).verdict == CANNOT_TELL
    v = ordering_verdict([], o, {"forest": ["a"]})
    assert v.verdict == NO_TEST and "no classic dataset" in v.why
    assert {x.statistic for x in ORDERINGS} == {"luminance_change", "contrast_change", "kl_divergence",
                                                 "laplacian_var", "sift_matches", "reprojected_mse"}


def _per_scene(values: list[float]) -> dict[str, float]:
    return {f"seed{k}": v for k, v in enumerate(values)}


def test_density_verdict() -> None:
    dso = _per_scene([30.0, 32.0, 35.0, 31.0, 29.0, 33.0, 34.0, 30.5])
    orb = _per_scene([8.0, 9.0, 7.5, 10.0, 8.5, 9.5, 7.0, 8.2])
    assert density_verdict(dso, orb)[0].verdict == AGREES
    assert density_verdict(orb, dso)[0].verdict == DIFFERS
    assert density_verdict(_per_scene([9.0, 8.0, 10.0, 7.0, 8.9, 9.1, 6.5, 8.4]), orb)[0].verdict == CANNOT_TELL
    v, n = density_verdict(_per_scene([30.0]), orb)
    assert n == 1 and v.verdict == "cannot tell (1 scene)" and "smallest p 1 scene(s) allow is 1" in v.why


def test_ground_verdict_and_height_above_ground() -> None:
    assert ground_verdict(_per_scene([0.8, 0.7, 0.9, 0.75, 0.85, 0.95]))[0].verdict == AGREES
    assert ground_verdict(_per_scene([0.2, 0.1, 0.3, 0.15, 0.25, 0.05]))[0].verdict == DIFFERS
    assert ground_verdict(_per_scene([0.8, 0.3, 0.7, 0.2, 0.6, 0.4]))[0].verdict == CANNOT_TELL
    assert ground_verdict({})[0].verdict == NO_TEST
    # the camera at 1.4 m above a ground that rises 1 m along x; points at 0.1 m above it, at 3 m, and 1 m below
    cams = np.column_stack([np.arange(11.0), np.zeros(11), 1.4 + 0.1 * np.arange(11.0)])
    pts = np.array([[2.0, 0.5, 0.3], [5.0, -1.0, 3.5], [8.0, 0.0, -0.2]])
    h = height_above_ground(pts, cams, 1.4)
    np.testing.assert_allclose(h, [0.1, 3.0, -1.0], atol=1e-12)
    on, below = ground_fractions(h, 1.4)
    assert (on, below) == pytest.approx((1 / 3, 1 / 3))
    assert all(math.isnan(v) for v in ground_fractions(np.zeros(0), 1.4))


def _leg(system: str, ratio: float, ci: tuple[float, float] | None, scene: str = "seed0") -> LegEntry:
    """A ratio entry of one run against ground truth (None: the run could not tell)."""
    status, reason = ("measured", "") if ci is not None else ("cannot tell", "tracked one leg only")
    return LegEntry(system, f"{system}/fam/default", "", "fam", scene, 0, "ok", "ground_truth", status, reason,
                    100.0, 100.0, ratio, *(ci or (math.nan, math.nan)), 500, 500, "ground_truth")


def test_leg_verdicts_need_every_interval_on_one_side() -> None:
    claims = RETURN_CLAIMS
    orb, dso = leg_claim("orbslam2", claims), leg_claim("dso", claims)
    assert orb is not None and dso is not None and (orb.ratio_below, dso.ratio_below) == (0.9, 0.5)
    assert legs_verdict([_leg("orbslam2", 0.8, (0.75, 0.85)), _leg("orbslam2", 0.82, (0.8, 0.84))], orb).verdict == AGREES
    straddles = legs_verdict([_leg("orbslam2", 0.8, (0.75, 0.85)), _leg("orbslam2", 0.95, (0.88, 1.0))], orb)
    assert straddles.verdict == CANNOT_TELL and "1 straddle it" in straddles.why
    assert legs_verdict([_leg("dso", 0.95, (0.93, 0.97)), _leg("dso", 0.96, (0.94, 0.98))], dso).verdict == DIFFERS
    both_sides = legs_verdict([_leg("dso", 0.95, (0.93, 0.97)), _leg("dso", 0.3, (0.2, 0.4))], dso)
    assert both_sides.verdict == CANNOT_TELL and "1 below 0.5, 1 above" in both_sides.why
    lost = legs_verdict([_leg("dso", 0.3, (0.2, 0.4)), _leg("dso", math.nan, None, "seed1")], dso)
    assert lost.verdict == CANNOT_TELL and "seed1: tracked one leg only" in lost.why
    assert legs_verdict([], dso).verdict == CANNOT_TELL
    assert legs_verdict([_leg("svo", 0.5, (0.4, 0.6))], leg_claim("svo", claims)).verdict == NO_CLAIM
    assert majority([AGREES, AGREES, DIFFERS], "runs").verdict == AGREES


def test_loop_closure_messages_and_verdicts() -> None:
    text = "New Map created with 143 points\nLoop detected!\nStarting Global Bundle Adjustment\n"
    assert count_closures("orbslam2", text) == (1, ["Loop detected!"])
    assert count_closures("orbslam3", "PR: Loop detected with Reffine Sim3\n")[0] == 0  # not yet a closure
    assert count_closures("orbslam3", "*Loop detected\n*Merge detected\nMerge finished!\n")[0] == 2
    back = LoopRun("a", 0, "ok", 40, True, 0, [])
    closed = LoopRun("a", 1, "ok", 40, True, 1, ["Loop detected!"])
    short = LoopRun("a", 2, "lost", 0, False, 0, [])
    closed_text, v = loop_verdict("orbslam2", [back, closed], PAPER.loop_closure)
    assert closed_text == "yes, in 1 of 2 run(s)" and v.verdict == DIFFERS and "Loop detected!" in v.why
    assert loop_verdict("orbslam2", [back, short], PAPER.loop_closure)[1].verdict == AGREES
    assert loop_verdict("orbslam2", [short], PAPER.loop_closure)[1].verdict == CANNOT_TELL  # never past the turn
    unread = LoopRun("a", 3, "ok", 40, True, None, [])
    assert loop_verdict("orbslam2", [unread], PAPER.loop_closure) == ("unknown", loop_verdict("orbslam2", [unread], PAPER.loop_closure)[1])
    assert loop_verdict("orbslam2", [unread], PAPER.loop_closure)[1].verdict == CANNOT_TELL  # no system output to read
    assert loop_verdict("lsd_slam", [back], PAPER.loop_closure)[0] == "unknown"  # its output cannot say
    # a visual odometry cannot close a loop: the claim cannot come out any other way, so it is not testable
    closed_text, v = loop_verdict("dso", [back], PAPER.loop_closure)
    assert closed_text == "no (cannot)" and v.verdict == NOT_TESTABLE and "has no loop closure" in v.why
    assert v.text().startswith("not testable here: dso has no loop closure")
    assert loop_verdict("orbslam3", [closed], PAPER.loop_closure)[1].verdict == NO_CLAIM  # not in the paper


def test_family_verdict() -> None:
    margins = {"success_rate": 0.1, "tracked_fraction": 0.05}

    def tests(a_ok, b_ok, a_tr, b_tr):
        return holm_family([paired_test(a_ok, b_ok, binary=True, metric="success_rate", n_boot=500),
                            paired_test(a_tr, b_tr, binary=False, metric="tracked_fraction", n_boot=500)])

    close = no_difference_verdict(tests([1.0] * 4 + [0.0], [1.0] * 4 + [0.0], [0.9, 0.95, 0.92, 0.97, 0.1],
                                     [0.91, 0.94, 0.93, 0.96, 0.12]), margins, 0.05)
    assert close.verdict == AGREES  # paired by scene: every difference within 0.02, the same scenes ok
    noisy = no_difference_verdict(tests([1.0] * 4 + [0.0], [1.0] * 4 + [0.0], [0.9, 0.95, 0.92, 0.97, 0.1],
                                     [0.98, 0.87, 1.0, 0.89, 0.18]), margins, 0.05)
    assert noisy.verdict == CANNOT_TELL and "beyond its margin" in noisy.why  # differences of +-0.08
    flat = no_difference_verdict(tests([0.0] * 10, [0.0] * 10, [0.0] * 10, [0.0] * 10), margins, 0.05)
    assert flat.verdict == AGREES
    split = no_difference_verdict(tests([0.0] * 10, [1.0] * 10, [0.1] * 10, [1.0] * 10), margins, 0.05)
    assert split.verdict == DIFFERS and "significant after Holm" in split.why
    few = no_difference_verdict(tests([0.0] * 3, [1.0] * 3, [0.1] * 3, [1.0] * 3), margins, 0.05)
    assert few.verdict == CANNOT_TELL and "smallest attainable p is 0.25" in few.why  # 2 / 2^3
    empty = no_difference_verdict(tests([], [], [], []), margins, 0.05)
    assert empty.text().startswith("no test")


# -- the report on a fabricated sweep ------------------------------------------------------------------------


def _runs() -> list[FakeRun]:
    whole, before_turn = slice(0, 90), slice(0, 30)
    runs = []
    for k in range(4):
        runs.append(FakeRun("orbslam2", {"n_features": 1000}, k, "lost", before_turn,
                            n_trees=(60 if k == 0 else 0), stdout=["New Map created with 90 points"]))
        runs.append(FakeRun("orbslam2", {"n_features": 3000}, k, "ok", whole, n_ground=320, n_trees=80,
                            ratio=(0.8 + 0.01 * k, 0.76 + 0.01 * k, 0.84 + 0.01 * k), return_scale=0.8,
                            stdout=["New Map created with 180 points", "Starting Global Bundle Adjustment"]))
        runs.append(FakeRun("dso", {}, k, "ok", whole, n_ground=600, n_trees=2400 + 100 * k,
                            ratio=(0.95, 0.93, 0.97), return_scale=0.95,
                            stdout=["INITIALIZE FROM INITIALIZER (2000 pts)!"]))
        runs.append(FakeRun("lsd_slam", {}, k, "not_initialised", None, stdout=["Started mapping thread!"]))
        runs.append(FakeRun("svo", {}, k, "lost", slice(0, 20), stdout=["Init: Selected first frame."]))
        lines = ["*Loop detected"] if k == 0 else (["PR: Loop detected with Reffine Sim3"] if k == 1 else [])
        runs.append(FakeRun("orbslam3", {}, k, "ok", whole, n_ground=100, n_trees=100, stdout=lines))
    return runs


@pytest.fixture(scope="module")
def fabricated(tmp_path_factory: pytest.TempPathFactory):
    from harness.experiments.report.build import write_report

    root = tmp_path_factory.mktemp("findings")
    sweep = write_fake_sweep(root, out_and_back_clip(), _runs())
    report = write_report(sweep, sweep / "report")
    return sweep, report


def _store(sweep: Path) -> list[tuple]:
    """The stored rows, run_dir resolved against the store's folder (the store keeps it relative)."""
    with sqlite3.connect(sweep / "runs.sqlite") as conn:
        rows = conn.execute("SELECT system, params_json, status, metrics_json, run_dir FROM runs").fetchall()
    return [(*r[:4], str(sweep / r[4])) for r in rows]


def test_report_has_every_finding(fabricated) -> None:
    sweep, report = fabricated
    md = report.markdown.read_text()
    for title in ("the paper's appearance orderings", "point-cloud density and the ground",
                  "the return leg against the outbound leg", "loop closure on the out-and-back",
                  "feature-based against direct"):
        assert f"## Study: {title}" in md, title
    figure = report.markdown.parent / "figures" / f"study_density_{CLIP_NAME}.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure in report.study.figures
    saved = json.loads((report.markdown.parent / "study.json").read_text())["paper_findings"]
    assert set(saved) >= {"appearance_orderings", "point_clouds", "point_cloud_verdicts", "loop_closure",
                          "families"}
    # a clip outside the catalog stands for none of the paper's datasets: its findings run no test, and say so
    findings = json.loads((report.markdown.parent / "study.json").read_text())["findings"]
    assert findings and all(f["agreement"] == "no test" and f["test"] == "none" for f in findings)
    claims = json.loads((report.markdown.parent / "study.json").read_text())["claims"]
    assert {c["kind"] for c in claims} >= {"tracking", "loop closure", "density", "families"}
    assert all(c["test"] and c["contradicted_by"] for c in claims)
    study_md = (report.markdown.parent / "findings.md").read_text()
    assert "## Study: the paper's claims and what would contradict them" in study_md
    assert "| no test: the paper says nothing of this arm here |" in study_md and "| n.s." not in study_md
    # no appearance dataset listed: every ordering cannot tell, saying which role is missing
    assert all(o["verdict"] == NO_TEST and "dataset among those computed" in o["why"]
               for o in saved["appearance_orderings"])


def test_point_clouds_match_the_run_folders(fabricated) -> None:
    from harness.formats.ply import read_ply

    sweep, report = fabricated
    rows = report.study.paper.rows["point_clouds"]
    with_points = [r for r in _store(sweep) if (Path(r[4]) / "points.ply").is_file()]
    assert len(rows) == len(with_points) == 4 + 4 + 4 + 1
    counts = sorted(len(read_ply(Path(r[4]) / "points.ply")[0]) for r in with_points)
    assert sorted(row["n_points"] for row in rows) == counts
    by_system = {}
    for row in rows:
        by_system.setdefault((row["system"], row["arm_id"].split("/")[-1]), []).append(row)
    # the fabricated maps: ORB-SLAM2 (3000) 320 of 400 points on the ground, DSO 600 of 3000-3300
    for row in by_system[("orbslam2", "n_features=3000")]:
        assert row["ground_fraction"] == pytest.approx(0.8, abs=0.01)
        assert row["below_ground_fraction"] == pytest.approx(0.0, abs=0.01)
    for row in by_system[("dso", "default")]:
        assert row["ground_fraction"] == pytest.approx(600 / row["n_points"], abs=0.01)
    (lone,) = by_system[("orbslam2", "n_features=1000")]
    assert lone["ground_fraction"] == pytest.approx(0.0, abs=0.01)
    verdicts = {(v["subject"], v["claim"][:5]): v for v in report.study.paper.rows["point_cloud_verdicts"]}
    # one scene with four reruns: reruns are not replicates, so no claim on the maps can be decided here
    for key in (("dso vs orbslam2 n_features=3000", "DSO's"), ("dso vs orbslam2 n_features=1000", "DSO's"),
                ("orbslam2 n_features=3000", "ORB-S"), ("orbslam2 n_features=1000", "ORB-S")):
        assert verdicts[key]["verdict"] == "cannot tell (1 scene)" and verdicts[key]["n_scenes"] == 1, key
    assert "on the ground on 1 of 1 scene(s)" in verdicts[("orbslam2 n_features=3000", "ORB-S")]["why"]
    assert MAP_SCALE != 1.0  # the maps were in their own frame and scale: the fractions above needed the Sim(3)


def test_return_leg_is_measured_again_from_the_run_folders(fabricated) -> None:
    """The fabricated estimates' return legs are scaled by a known factor (ORB-SLAM2 at 3000: 0.8, DSO: 0.95):
    the study recovers it against the exact ground truth and cannot tell against the 5 m canopy GPS on a 12 m
    leg; the stored (fabricated) metric is not what it reads."""
    sweep, report = fabricated
    saved = json.loads((report.markdown.parent / "study.json").read_text())
    entries = saved["return_leg"]
    gt = {}
    for e in entries:
        assert {"system", "scene", "reference", "outbound_m", "ratio", "ci_low", "ci_high"} <= set(e)
        if e["reference"] == "ground_truth" and e["status"] == "measured":
            gt.setdefault(e["arm_id"].split("/")[0] + e["params"], []).append(e)
    for e in gt["orbslam2n_features=3000"]:
        assert e["ratio"] == pytest.approx(0.8, abs=0.02) and e["ci_low"] <= 0.8 + 0.02 and e["ci_high"] < 0.9
    for e in gt["dso"]:
        assert e["ratio"] == pytest.approx(0.95, abs=0.02) and e["ci_low"] > 0.5
    gps = [e for e in entries if e["reference"] == "gps"]
    # 1 Hz canopy GPS on an 18 s walk: 9 fixes a leg
    assert gps and all(e["status"] == "cannot tell" and e["ratio"] is None for e in gps)
    assert any("fewer than the 20 each leg needs" in e["reason"] for e in gps)
    lost = [e for e in entries if e["params"] == "n_features=1000" and e["reference"] == "ground_truth"]
    assert len(lost) == 4 and all(e["status"] == "cannot tell" for e in lost)  # tracked before the turn only
    summary = {(s["arm_id"].split("/")[0] + s["params"], s["reference"]): s for s in saved["return_leg_summary"]}
    assert summary[("orbslam2n_features=3000", "ground_truth")]["verdict"] == AGREES
    assert summary[("dso", "ground_truth")]["verdict"] == DIFFERS  # shorter, but nothing like stacking
    assert summary[("orbslam2n_features=1000", "ground_truth")]["verdict"] == CANNOT_TELL
    assert summary[("dso", "gps")]["verdict"] == CANNOT_TELL
    md = report.markdown.read_text()
    section = md[md.index("## Study: the return leg"):]
    assert f"study_traj_{CLIP_NAME}.png" in section.split("\n## ")[0]  # the top-down figure beside the table
    drift = saved["scale_drift_by_reference"]
    assert {d["reference"] for d in drift} == {"ground_truth", "gps"}


def test_loop_closure_read_from_the_logs(fabricated) -> None:
    sweep, report = fabricated
    rows = {r["system"]: r for r in report.study.paper.rows["loop_closure"]}
    assert rows["orbslam3"]["closed"] == "yes, in 1 of 4 run(s)"  # "*Loop detected" once; "PR: ..." is no closure
    assert rows["orbslam2"]["closed"] == "no" and rows["orbslam2"]["verdict"] == AGREES
    assert all(r["return_frames"] == 0 for r in rows["svo"]["runs"])
    assert rows["dso"]["verdict"] == NOT_TESTABLE and "has no loop closure" in rows["dso"]["why"]
    assert rows["lsd_slam"]["closed"] == "unknown" and rows["lsd_slam"]["verdict"] == NO_CLAIM
    arm_3000 = [r for r in rows["orbslam2"]["runs"] if r["arm_id"].endswith("3000")]
    assert all(r["one_map_both_legs"] and r["return_frames"] > 0 for r in arm_3000)
    for run_dir in (sweep / "runs").iterdir():  # the system output is read back from log.txt
        assert RunFolder(run_dir).system_output() == (run_dir / "work" / "stdout.log").read_text() + "\n"
    md = report.markdown.read_text()
    assert "Closed a loop: orbslam3; cannot tell for lsd_slam." in md


def test_families_count_the_stored_outcomes(fabricated) -> None:
    sweep, report = fabricated
    family = {"orbslam2": "f", "orbslam3": "f", "dso": "d", "lsd_slam": "d", "svo": "s"}
    ok = {"f": 0, "d": 0, "s": 0}
    n = {"f": 0, "d": 0, "s": 0}
    for system, params, status, _, _ in _store(sweep):
        if json.loads(params).get("n_features") == 1000:
            continue  # each system once: ORB-SLAM2 by the paper's setting, 3000 features
        n[family[system]] += 1
        ok[family[system]] += status == "ok"
    rows = report.study.paper.rows["families"]
    main = [r for r in rows if r["comparison"] == "feature-based vs direct"]
    assert [(r["group_a"], r["group_b"]) for r in main] == [
        ("orbslam2 n_features=3000", "dso"), ("orbslam2 n_features=3000", "lsd_slam"), ("orbslam3", "dso"),
        ("orbslam3", "lsd_slam")]
    # one scene: the older design, the reruns of that scene as independent samples
    assert all(r["design"] == "independent" and r["reason"].startswith("reruns of one scene") for r in rows)
    assert (main[0]["ok_a"], main[0]["n_a"], main[1]["ok_b"], main[1]["n_b"]) == (4, 4, 0, 4)
    with_svo = [r for r in rows if r["comparison"] == "feature-based vs direct and semi-direct (SVO)"]
    assert len(with_svo) == 6 and with_svo[0]["verdict"] == CANNOT_TELL  # 4 against 4 runs: floor 2/70 before Holm
    (pair,) = [r for r in rows if r["comparison"] == PAIR]
    assert (pair["group_a"], pair["group_b"], pair["ok_a"], pair["n_a"], pair["ok_b"], pair["n_b"]) == (
        "orbslam2 n_features=3000", "dso", 4, 4, 4, 4)
    assert pair["verdict"] == AGREES  # both track every frame of every run: every interval is 0
    summaries = {(f["family"]): f for f in report.study.paper.rows["family_summaries"]}
    assert {k: (f["n_ok"], f["n_runs"]) for k, f in summaries.items()} == {
        "feature-based": (ok["f"], n["f"]), "direct": (ok["d"], n["d"]), "semi-direct": (ok["s"], n["s"])}
    with (report.markdown.parent / "verdicts.csv").open() as fh:
        csv_rows = [r for r in csv.DictReader(fh) if r["family"] == f"families: {PAIR}"]
    assert [(r["arm_a"], r["arm_b"], r["design"]) for r in csv_rows] == [
        ("orbslam2 n_features=3000", "dso", "independent")] * 2


@pytest.mark.slow
def test_a_real_orbslam3_run_leaves_its_own_output_to_read(tmp_path: Path) -> None:
    """The closure messages are looked for where a real run keeps ORB-SLAM3's C++ stdout: log.txt."""
    from harness.run.api import RunSpec, execute_run
    from harness.synth.presets import make_params
    from tests._study_findings_fixtures import generated_clip

    clip = generated_clip(make_params("trail", frames=60, fps=15.0, seed=0, camera={"width": 320, "height": 240},
                                      motion={"length_m": 2.0, "return_leg": True}), "study_trail_return60")
    rec = execute_run(RunSpec(system="orbslam3", dataset=clip, out_root=tmp_path, appearance=False, timeout_s=240))
    text = RunFolder(Path(rec.run_dir)).system_output()
    assert text is not None and "Creation of new map with id: 0" in text  # ORB-SLAM3's own line
    assert "===== harness =====" not in text  # the harness's lines are not the system's
    n, _ = count_closures("orbslam3", text)
    assert n == text.count("*Loop detected") + text.count("*Merge detected")
