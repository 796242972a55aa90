"""The paper's claims judged so that they can fail: each names its test and contradicting outcome, a claim the data
cannot contradict reads "not testable here", tracking claims are judged over scenes, "no difference" only by
equivalence, density and the ground paired by scene, and a row without a test reads "no test".

The sweep is fabricated with the harness's own writers (tests._study_findings_fixtures) on one generated clip
(90 frames at 5 Hz: 18 s) linked as the scenes of two families: ten scenes of synthetic_trail (the paper's SFU
Forest) and two of synthetic_forest (Hillwood)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pydantic import ValidationError

from harness.experiments.paper_claims import ClaimTest, PaperClaim, SystemsClaim
from harness.experiments.study.claims import SceneOutcome, clopper_pearson, min_scenes, rate_verdict
from harness.experiments.study.clouds import density_verdict, ground_verdict
from harness.experiments.study.common import AGREES, CANNOT_TELL, DIFFERS, NO_TEST, NOT_TESTABLE
from harness.experiments.study.no_difference import no_difference_verdict
from harness.experiments.study.testable import loop_reason, window_reason
from harness.stats.pairtest import PAIRED, PAIRED_RATE_DIFF, PairTest, paired_test
from tests._study_findings_fixtures import FakeRun, out_and_back_clip, paper_study, write_fake_sweep

TRAIL, FOREST = "synthetic_trail", "synthetic_forest"
N_TRAIL = 10


def _scenes(ok: int, n: int = N_TRAIL) -> list[SceneOutcome]:
    return [SceneOutcome(f"seed{k}", 1, int(k < ok), 1) for k in range(n)]


def test_claims_name_their_test_and_refuse_unknown_keys() -> None:
    study = paper_study()
    assert study is not None
    for claim in study.claims:
        assert claim.test == ClaimTest.OK_RATE and (claim.outcome is None or claim.contradicted_by)
    hillwood = [c for c in study.claims if "Hillwood UAV" in c.analogue]
    assert hillwood and all(c.window_s == 60 for c in hillwood)  # "less than 1 minute"
    assert study.loop_closure is not None and study.loop_closure.test == ClaimTest.OUTPUT
    assert study.density is not None and study.density.test == ClaimTest.PAIRED and study.density.contradicted_by
    assert study.families is not None and study.families.test == ClaimTest.EQUIVALENCE
    with pytest.raises(ValidationError, match="contradicted"):
        PaperClaim.model_validate({"system": "dso", "quote": "q", "contradicted": "x"})
    with pytest.raises(ValidationError, match="test"):
        PaperClaim.model_validate({"system": "dso", "quote": "q", "test": "paired"})  # a tracking claim is ok_rate
    with pytest.raises(ValidationError, match="test"):
        SystemsClaim.model_validate({"systems": ["dso"], "quote": "q", "test": "p_above_alpha"})


def test_tracks_is_decided_by_the_share_of_scenes() -> None:
    assert rate_verdict("tracks", _scenes(10)).verdict == AGREES
    assert rate_verdict("tracks", _scenes(0)).verdict == DIFFERS
    assert rate_verdict("tracks", _scenes(5)).verdict == CANNOT_TELL  # [0.19, 0.81] straddles one half
    assert rate_verdict("fails", _scenes(0)).verdict == AGREES
    assert rate_verdict("fails", _scenes(10)).verdict == DIFFERS
    partial = [SceneOutcome(f"seed{k}", 3, 0, 3) for k in range(10)]  # initialised, never ok
    assert rate_verdict("partial", partial).verdict == AGREES
    assert rate_verdict("partial", _scenes(10)).verdict == DIFFERS  # tracked to the end everywhere
    # too few scenes for either side: 5 of 5 leaves the interval reaching below one half
    assert min_scenes() == 6 and clopper_pearson(5, 5)[0] < 0.5 < clopper_pearson(6, 6)[0]
    few = rate_verdict("tracks", _scenes(5, n=5))
    assert few.verdict == "cannot tell (5 scenes)" and few.text().startswith("cannot tell (5 scenes): ok on 5 of 5")
    # reruns of one scene count once: three ok reruns of one scene are one scene
    assert rate_verdict("tracks", [SceneOutcome("seed0", 3, 3, 3)]).verdict == "cannot tell (1 scene)"
    assert rate_verdict(None, _scenes(10)).verdict == NO_TEST


def test_not_testable_rules() -> None:
    assert loop_reason("dso") is not None and "has no loop closure" in (loop_reason("dso") or "")
    assert loop_reason("orbslam2") is None  # it closes loops: its claim can be contradicted
    assert window_reason(60.0, [6.7, 6.7]) == "the claim is about 60 s and the clips last 6.7 s"
    assert window_reason(60.0, [6.7, 75.0]) is None
    assert window_reason(None, [6.7]) is None


def test_density_separation_on_ten_scenes_agrees() -> None:
    # DSO 1.9-11.6x denser on every scene: complete separation, which three reruns could never show
    ratios = [1.9, 2.5, 3.0, 4.2, 5.0, 6.1, 7.3, 8.0, 9.9, 11.6]
    orb = {f"seed{k}": 10.0 + k for k in range(10)}
    dso = {f"seed{k}": (10.0 + k) * r for k, r in enumerate(ratios)}
    v, n = density_verdict(dso, orb, 0.05, ("dso", "orbslam2"))
    assert (v.verdict, n) == (AGREES, 10) and "10 of 10 scene(s) denser" in v.why and "p = 0.002" in v.why
    assert density_verdict(orb, dso, 0.05)[0].verdict == DIFFERS
    three = {k: orb[k] for k in ("seed0", "seed1", "seed2")}
    v3, _ = density_verdict({k: dso[k] for k in three}, three, 0.05)
    assert v3.verdict == "cannot tell (3 scenes)" and "smallest p 3 scene(s) allow is 0.25" in v3.why
    mixed = {f"seed{k}": orb[f"seed{k}"] * (1.3 if k % 2 else 0.7) for k in range(10)}
    assert density_verdict(mixed, orb, 0.05)[0].verdict == CANNOT_TELL
    assert density_verdict({}, orb)[0].verdict == NO_TEST


def test_ground_over_scenes() -> None:
    assert ground_verdict({f"seed{k}": 0.7 + 0.01 * k for k in range(10)})[0].verdict == AGREES
    assert ground_verdict({f"seed{k}": 0.2 + 0.01 * k for k in range(10)})[0].verdict == DIFFERS
    assert ground_verdict({"seed0": 0.8, "seed1": 0.9})[0].verdict == "cannot tell (2 scenes)"
    v, n = ground_verdict({})
    assert (v.verdict, n) == (NO_TEST, 0) and v.text().startswith("no test: ")


def test_no_difference_needs_equivalence() -> None:
    same = [paired_test([1, 1, 0, 1, 0, 1, 1, 0, 1, 1], [1, 0, 1, 1, 0, 1, 0, 1, 1, 1], binary=True, metric="ok"),
            paired_test([0.5 + 0.01 * k for k in range(10)], [0.5 + 0.012 * k for k in range(10)], binary=False,
                        metric="tracked_fraction")]
    wide = no_difference_verdict(same, 0.2)  # p = 1 on the ok rate, but its interval is far wider than +-0.2
    assert same[0].p > 0.05 and wide.verdict == CANNOT_TELL and "too wide" in wide.why
    assert no_difference_verdict(same[1:], 0.2).verdict == AGREES  # the tracked fractions within 0.011 of each other
    apart = paired_test([0.1] * 10, [0.9 + 0.005 * k for k in range(10)], binary=False, metric="tracked_fraction")
    assert no_difference_verdict([apart], 0.2).verdict == DIFFERS
    empty = PairTest("none", "ok", 0, 0, math.nan, math.nan, math.nan, PAIRED_RATE_DIFF, math.nan, math.nan,
                     math.nan, design=PAIRED)
    assert no_difference_verdict([empty], 0.2).text().startswith("no test: no interval for ok")
    assert no_difference_verdict([], 0.2).verdict == NO_TEST


# -- on a fabricated sweep of scene families -----------------------------------------------------------------


def _family_runs() -> list[FakeRun]:
    whole, part = slice(0, 90), slice(0, 30)
    runs = []
    for k in range(N_TRAIL):
        runs.append(FakeRun("dso", {}, 0, "ok", whole, n_ground=600, n_trees=2400 + 150 * k, scene=k, family=TRAIL))
        runs.append(FakeRun("orbslam2", {"n_features": 3000}, 0, "lost", part, n_ground=300, n_trees=20, scene=k,
                            family=TRAIL))
    for k in range(2):  # Hillwood: both track part of the 18-s clip, then lose it
        runs.append(FakeRun("dso", {}, 0, "lost", part, scene=k, family=FOREST))
        runs.append(FakeRun("orbslam2", {"n_features": 3000}, 0, "lost", part, scene=k, family=FOREST))
    return runs


@pytest.fixture(scope="module")
def family_study(tmp_path_factory: pytest.TempPathFactory):
    from harness.experiments.study.build import findings
    from harness.experiments.study.clouds import cloud_rows, cloud_verdicts
    from harness.experiments.study.geometry import references
    from harness.experiments.study.loops import loop_rows
    from harness.experiments.sweep.sweepdir import finished_runs, load_sweep_runs

    root = tmp_path_factory.mktemp("families")
    sweep = write_fake_sweep(root, out_and_back_clip(), _family_runs())
    runs = load_sweep_runs(sweep)
    study = paper_study()
    refs = references(runs, [])
    rows, _ = cloud_rows(finished_runs(runs), refs)
    families = list(dict.fromkeys(r.plan.family for r in finished_runs(runs)))
    loops = loop_rows(finished_runs(runs), refs, ["orbslam2", "dso"], study)
    return findings(runs, refs, study), cloud_verdicts(rows, families, 0.05, study, refs), loops


def test_findings_aggregate_an_arm_over_its_scenes(family_study) -> None:
    found = {(f.system, f.dataset): f for f in family_study[0]}
    dso = found[("dso", TRAIL)]
    assert (dso.n_scenes, dso.n_ok_scenes, dso.analogue, dso.test) == (N_TRAIL, N_TRAIL, "SFU Forest", "ok_rate")
    assert dso.agreement == AGREES and dso.median_tracked_fraction == 1.0 and dso.contradicted_by
    orb = found[("orbslam2", TRAIL)]
    assert (orb.n_ok_scenes, orb.agreement) == (0, DIFFERS)  # "full sequences were obtained": 0 of 10 contradicts
    assert orb.median_tracked_fraction == pytest.approx(30 / 90)


def test_a_minute_claim_on_short_clips_is_not_testable(family_study) -> None:
    found = {(f.system, f.dataset): f for f in family_study[0]}
    for system in ("dso", "orbslam2"):
        f = found[(system, FOREST)]
        assert f.analogue == "Hillwood UAV" and f.agreement == NOT_TESTABLE
        assert f.why == "the claim is about 60 s and the clips last 18 s"


def test_density_claim_paired_over_the_families_scenes(family_study) -> None:
    verdicts = {(v.dataset, v.claim[:5]): v for v in family_study[1]}
    density = verdicts[(TRAIL, "DSO's")]
    assert (density.verdict, density.n_scenes, density.test) == (AGREES, N_TRAIL, "paired")
    ground = verdicts[(TRAIL, "ORB-S")]
    assert ground.verdict == AGREES and ground.n_scenes == N_TRAIL  # 300 of 320 points on the ground, every scene


def test_the_claims_file_the_docs_quote_is_the_experiments() -> None:
    from harness.experiments.study.claim_table import claims_markdown

    path = Path(__file__).resolve().parents[1] / "experiments" / "paper_claims.md"
    text = claims_markdown(paper_study())
    assert path.read_text() == text, ("experiments/paper_claims.md is not paper.yaml's claims: rewrite it with "
                                      "harness.experiments.study.claim_table.write_claims")
    assert "| loop closure |" in text and "dso: no loop closure" in text  # the rule, from dso's declaration
    assert "clips shorter than 60 s" in text


def test_a_row_without_a_test_reads_no_test() -> None:
    from harness.experiments.verdicts import verdict_rows
    from harness.stats.arms import feature_verdict
    from harness.stats.pairtest import untested

    rows = verdict_rows([], {}, [feature_verdict(0, 0, 0, 0)])  # no run in either arm
    assert rows and all(r["verdict"] == "no test: arm A has no value" for r in rows)
    identical = paired_test([0.4] * 10, [0.4] * 10, binary=False, metric="tracked_fraction")  # identical scenes
    assert identical.p == 1.0 and untested(identical) == "no test: no scene of 10 where the arms differ"
    three = paired_test([0.1, 0.2, 0.3], [0.9, 0.8, 0.7], binary=False, metric="tracked_fraction")
    assert untested(three) == "no test: the smallest p 3 scene(s) allow is 0.25, not below 0.05"
    ten = paired_test([0.1] * 10, [0.9] * 10, binary=False, metric="tracked_fraction")
    assert untested(ten) is None  # ten scenes one way: p = 0.002, a test that can reject


def test_a_loop_closure_claim_on_an_odometry_is_not_testable(family_study) -> None:
    rows = {(r.system, r.dataset): r for r in family_study[2]}
    dso = rows[("dso", TRAIL)]  # one row over the family's ten out-and-back scenes
    assert len(dso.runs) == N_TRAIL and dso.verdict == NOT_TESTABLE and "has no loop closure" in dso.why
    assert all(r.return_frames > 0 for r in dso.runs)  # it tracked the return leg: still it could not close a loop
    orb = rows[("orbslam2", TRAIL)]  # it can close loops, but no run tracked past the turn
    assert orb.verdict == CANNOT_TELL and "past the turn" in orb.why
