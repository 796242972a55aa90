"""The paper's appearance orderings (harness.experiments.study.appearance_order) on real generated clips
of the forest, calm-forest, trail and street presets (75 frames, 320x240, 15 Hz; generated once per session), the
roles read from the catalog's environments, and the rule that a clip that does not move is no classic reference
(the real EuRoC frames beside the project, when they are there, are refused by it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.experiments.study.appearance_order import (
    CLASSIC,
    FOREST,
    SIMULATED,
    analogue_role,
    appearance_role,
    appearance_tables,
    check_orderings,
    ordering_section,
)
from harness.experiments.study.common import AGREES, DIFFERS, NO_TEST
from harness.experiments.study.reference_motion import MIN_STEP_FRACTION, camera_step_m, check_reference
from tests._study_findings_fixtures import paper_study

REPO = Path(__file__).resolve().parent.parent
EUROC = REPO.parent / "shared" / "data" / "euroc_v101_micro"
PAPER = paper_study()


def _clip(preset: str) -> str:
    from harness.settings import data_root
    from harness.synth.embedded import ensure_generated
    from harness.synth.presets import make_params

    params = make_params(preset, frames=75, fps=15.0, seed=0, camera={"width": 320, "height": 240})
    return str(ensure_generated(params, data_root() / f"findings_app_{preset}75", progress=False, workers=1))


@pytest.fixture(scope="module")
def clips() -> dict[str, str]:
    return {preset: _clip(preset) for preset in ("forest", "forest_calm", "trail")}


@pytest.fixture(scope="module")
def street() -> str:
    return _clip("street")


def test_roles_follow_the_paper(clips: dict[str, str], tmp_path: Path) -> None:
    assert appearance_role(clips["forest"], PAPER) == FOREST  # a generated clip: by its preset
    assert appearance_role(clips["trail"], PAPER) == FOREST
    assert appearance_role(clips["forest_calm"], PAPER) == SIMULATED
    assert appearance_role("synthetic_forest_calm", PAPER) == SIMULATED and appearance_role("euroc", PAPER) == CLASSIC
    assert appearance_role("synthetic_survey", PAPER) is None  # no counterpart in the paper
    if EUROC.is_dir():
        assert appearance_role(str(EUROC), PAPER) == CLASSIC  # by its layout (EuRoC ASL)
    # by the catalog entry's environment, not by its name
    for name, role in (("synthetic_street", CLASSIC), ("kitti", CLASSIC), ("tum_mono_outdoor", CLASSIC),
                       ("sfu_road", CLASSIC), ("fomo", FOREST), ("sfu_forest", FOREST), ("unreal", SIMULATED),
                       ("tartanair_gascola", SIMULATED), ("rover", None)):
        assert appearance_role(name, PAPER) == role, name
    notes: list[str] = []
    assert appearance_tables([str(tmp_path / "absent")], notes, PAPER) == {}
    assert notes and "is not there" in notes[0]


def test_an_analogue_takes_the_role_its_catalog_entries_state() -> None:
    """The paper's dataset a preset stands for is looked up in the catalog (``paper_name``), never by its name."""
    assert analogue_role("Unreal") == SIMULATED and analogue_role("Hillwood UAV") == FOREST
    assert analogue_role("SFU Forest") == FOREST and analogue_role("a dataset the paper never used") is None
    elsewhere = PAPER.model_copy(update={"analogues": {**PAPER.analogues, "forest_calm": "Hillwood UAV"}})
    assert appearance_role("synthetic_forest_calm", elsewhere) == FOREST
    unknown = PAPER.model_copy(update={"analogues": {**PAPER.analogues, "forest_calm": "Calm Woods"}})
    assert appearance_role("synthetic_forest_calm", unknown) is None


def _check_pairs(checks, tables) -> None:
    """Every pair's medians are those of the cached tables, and its verdict follows them."""
    for c in checks:
        for p in c.pairs:
            hi = tables[p.higher][1].values[c.ordering.statistic]
            lo = tables[p.lower][1].values[c.ordering.statistic]
            assert p.median_higher == pytest.approx(float(np.nanmedian(hi)))
            assert p.median_lower == pytest.approx(float(np.nanmedian(lo)))
            if p.verdict == AGREES:
                assert p.median_higher > p.median_lower and p.p < 0.05 and p.ci_low > 0
            if p.verdict == DIFFERS:
                assert p.median_higher < p.median_lower and p.p < 0.05 and p.ci_high < 0
        if c.pairs and all(p.verdict == AGREES for p in c.pairs):
            assert c.verdict == AGREES
        if any(p.verdict == DIFFERS for p in c.pairs):
            assert c.verdict == DIFFERS


def test_orderings_on_the_presets(clips: dict[str, str]) -> None:
    notes: list[str] = []
    tables = appearance_tables(list(clips.values()), notes, PAPER)
    assert not notes and len(tables) == 3
    checks = check_orderings(tables)
    _check_pairs(checks, tables)
    by = {(c.ordering.statistic, c.ordering.higher, c.ordering.lower): c for c in checks}
    # the calm preset is blurred and still: both forest clips above it, as the paper found for Unreal
    assert by[("laplacian_var", FOREST, SIMULATED)].verdict == AGREES
    assert by[("reprojected_mse", FOREST, SIMULATED)].verdict == AGREES
    # no classic dataset here: every ordering against one runs no test, and says so
    for key, c in by.items():
        if CLASSIC in key:
            assert c.verdict == NO_TEST and "no classic dataset" in c.why
    md = "\n".join(ordering_section(checks, tables).md)
    assert "| Fig. 3d | laplacian_var |" in md and "findings_app_forest_calm75 (simulated)" in md


def test_the_street_is_a_moving_classic_reference(clips: dict[str, str], street: str) -> None:
    assert appearance_role(street, PAPER) == CLASSIC  # a generated clip of a street: by its scene kind
    notes: list[str] = []
    tables = appearance_tables([*clips.values(), street], notes, PAPER)
    assert not notes and tables[Path(street).name][0] == CLASSIC
    from harness.catalog.named import open_sequence

    steps = {k: camera_step_m(open_sequence(v)) for k, v in {**clips, "street": street}.items()}
    assert steps["street"] == pytest.approx(steps["trail"], rel=0.05)  # the trail's walk and speed
    checks = check_orderings(tables)
    _check_pairs(checks, tables)
    by = {(c.ordering.statistic, c.ordering.higher, c.ordering.lower): c for c in checks}
    # facades and paving: smoother than either forest clip (Fig. 3d), as the paper's structured scenes are
    assert by[("laplacian_var", FOREST, CLASSIC)].verdict == AGREES


def test_a_reference_that_does_not_move_is_refused() -> None:
    forest = [0.05, 0.06, 0.04]
    assert check_reference("street", 0.05, forest).moving
    still = check_reference("still", 0.2 * 0.05, forest)
    assert not still.moving and still.note.startswith("appearance orderings: still left out as a classic reference")
    assert f"under {MIN_STEP_FRACTION:g} of the forests' 5 cm" in still.note
    blind = check_reference("blind", None, forest)
    assert not blind.moving and "no ground truth" in blind.note
    assert check_reference("alone", 0.01, []).moving and not check_reference("frozen", 0.0, []).moving


def test_the_still_euroc_clip_is_no_reference(clips: dict[str, str], street: str) -> None:
    if not EUROC.is_dir():
        pytest.skip(f"the real EuRoC frames are not there ({EUROC}); a fresh clone has no ../shared/data")
    from harness.catalog.named import open_sequence

    step = camera_step_m(open_sequence(str(EUROC)))
    assert step is not None and step < 0.002  # the 95-frame clip: the camera moves under 2 mm between pairs
    notes: list[str] = []
    tables = appearance_tables([*clips.values(), street, str(EUROC)], notes, PAPER)
    assert EUROC.name not in tables and Path(street).name in tables
    assert len(notes) == 1 and notes[0].startswith(f"appearance orderings: {EUROC.name} left out as a classic "
                                                   "reference: its camera moves")
