"""The synthetic forest against real footage: its reprojected MSE within 3x of real video, the paper's orderings
kept (forest above calm on luminance, contrast and KL change; calm lowest), the effect switches the measurement
relies on, the sRGB camera, and docs/synthetic.md quoting the measurement file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.experiments.study.realism_scope import study_families
from harness.formats.entry_checksum import checksum_path
from harness.synth import catalog_params, make_params, make_renderer
from harness.synth.camera import make_camera
from harness.synth.embedded import ensure_generated
from harness.synth.realism import markdown_tables, pair_medians, real_laplacian_bounds, real_mse_bounds
from harness.synth.realism_families import JUDGED, REAL, STRUCTURED, UNREAL, family_table, judge
from harness.synth.render import Effects, Renderer
from harness.synth.scene import build_world

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "experiments" / "results" / "synthetic_realism.json"
SEQUENCES = ("synthetic_forest", "synthetic_forest_calm", "synthetic_trail")
STUDY_EXPERIMENTS = (ROOT / "experiments" / "paper.yaml", ROOT / "experiments" / "paper_return.yaml")
CHANGE = ("luminance_change", "contrast_change", "kl_divergence")


@pytest.fixture(scope="module")
def medians() -> dict[str, dict[str, float]]:
    # 30 frame pairs spread over each catalog sequence (640x480, native rate), as the measurement the docs quote:
    # with 10, the median contrast change of forest and calm, 1.6x apart over 30 pairs, can swap
    return {name: pair_medians(catalog_params(name), n_pairs=30) for name in SEQUENCES}


def test_forest_reprojected_mse_within_three_times_real_footage(medians: dict[str, dict[str, float]]) -> None:
    low, high = real_mse_bounds()
    mse = medians["synthetic_forest"]["reprojected_mse"]
    assert low <= mse <= high, f"synthetic_forest median reprojected MSE {mse:.5f} outside [{low:.5f}, {high:.5f}]"


def test_forest_above_calm_and_calm_lowest(medians: dict[str, dict[str, float]]) -> None:
    forest, calm, trail = (medians[name] for name in SEQUENCES)
    for key in CHANGE:
        assert forest[key] > calm[key], (key, forest, calm)
        assert calm[key] < trail[key], (key, calm, trail)


CHANGE_EFFECTS = ("exposure_swing", "clouds", "canopy_drift", "canopy_shimmer", "foliage_sway", "leaf_flicker")


@pytest.fixture(scope="module")
def tiny_forest() -> Renderer:
    params = make_params("forest", frames=40, noise=0.0, camera={"width": 96, "height": 72})
    return Renderer(build_world(params), make_camera(params.camera))


@pytest.mark.parametrize("effect", CHANGE_EFFECTS)
def test_an_effect_switched_off_is_frozen_at_time_zero(tiny_forest: Renderer, effect: str) -> None:
    frozen = Renderer(tiny_forest.world, tiny_forest.cam, Effects(**{effect: False}))
    assert np.array_equal(frozen.render(0).image, tiny_forest.render(0).image)
    assert not np.array_equal(frozen.render(30).image, tiny_forest.render(30).image), effect


def test_srgb_response_lifts_the_shade_and_keeps_the_exposure() -> None:
    common = {"frames": 4, "noise": 0.0, "lighting": 0.0, "wind": 0.0}
    linear = make_renderer(make_params("forest", **common, camera={"width": 160, "height": 120,
                                                                    "response": "linear"})).render(2).image
    srgb = make_renderer(make_params("forest", **common, camera={"width": 160, "height": 120,
                                                                  "response": "srgb"})).render(2).image
    assert abs(float(np.median(srgb)) - float(np.median(linear))) < 0.25 * float(np.median(linear))
    lo_l, hi_l = np.percentile(linear, [10, 90])
    lo_s, hi_s = np.percentile(srgb, [10, 90])
    assert lo_s > lo_l and hi_s / lo_s < hi_l / lo_l, ((lo_l, hi_l), (lo_s, hi_s))


def test_a_dataset_without_a_newer_default_field_stays_current(tmp_path: Path) -> None:
    params = make_params("trail", frames=3, camera={"width": 64, "height": 48}, gps={"enabled": False})
    out = ensure_generated(params, tmp_path / "seq", workers=1)
    manifest = out / "manifest.json"
    man = json.loads(manifest.read_text())
    del man["params"]["camera"]["response"]  # written before the field existed; its default renders the same
    manifest.write_text(json.dumps(man))
    checksum_path(out).unlink()  # and before checksums: an older dataset is adopted as it is found
    first = (out / "images" / "000000.png").stat().st_mtime_ns
    assert ensure_generated(params, out, workers=1) == out
    assert (out / "images" / "000000.png").stat().st_mtime_ns == first
    srgb = params.model_copy(update={"camera": params.camera.model_copy(update={"response": "srgb"})})
    ensure_generated(srgb, out, workers=1)
    assert json.loads(manifest.read_text())["params"]["camera"]["response"] == "srgb"


def test_docs_quote_the_measurement_of_the_current_presets() -> None:
    data = json.loads(RESULTS.read_text())
    for name in SEQUENCES:
        assert data["after"]["sequences"][name]["params"] == catalog_params(name).model_dump(mode="json"), name
    assert markdown_tables(data) in (ROOT / "docs" / "synthetic.md").read_text()


def _family(held_to: str, laplacian: float, mse: float) -> dict:
    return {"held_to": held_to, "laplacian_var": {"median": laplacian}, "reprojected_mse": {"median": mse}}


def test_each_family_is_judged_against_what_it_stands_for() -> None:
    assert real_laplacian_bounds() == (1816.0, 7264.0)  # within 2x of 3632, real footage under trees
    fams = {"trail": _family(REAL, 3000.0, 0.007), "flight": _family(REAL, 2000.0, 0.004),
            "dark": _family(REAL, 1500.0, 0.004), "calm": _family(UNREAL, 250.0, 0.0003),
            "street": _family(STRUCTURED, 300.0, 0.003), "loud": _family(STRUCTURED, 1600.0, 0.03)}
    v = judge(fams)
    assert v["trail"]["laplacian_var"]["within"] and v["flight"]["laplacian_var"]["within"]
    assert not v["dark"]["laplacian_var"]["within"] and v["dark"]["reprojected_mse"]["within"]
    # the calm forest and the street are held below the forests held to real footage, not to real footage
    assert v["calm"]["laplacian_var"] == {"low": None, "high": 1500.0, "within": True}
    assert v["calm"]["reprojected_mse"]["within"] and v["street"]["laplacian_var"]["within"]
    assert not v["loud"]["laplacian_var"]["within"] and not v["loud"]["reprojected_mse"]["within"]


#: (family, statistic) measured outside the range it is held to: each is a shortfall the docs state (the test
#: fails when one more falls outside, or when one of these comes back within its range); none today.
OUTSIDE: set[tuple[str, str]] = set()


def test_every_study_family_is_measured_over_seeds_and_within_its_range() -> None:
    doc = json.loads(RESULTS.read_text())["families"]
    families = study_families(STUDY_EXPERIMENTS)
    assert {"synthetic_trail", "synthetic_forest", "synthetic_forest_calm", "synthetic_trail_long",
            "synthetic_street"} <= set(families) <= set(doc["families"])
    verdicts = judge(doc["families"])
    for label, family in families.items():
        rec = doc["families"][label]
        assert rec["held_to"] == family.held_to, label
        assert rec["params_seed0"] == family.params(doc["seeds"][0]).model_dump(mode="json"), label
        assert len(rec["per_seed"]) == len(doc["seeds"]) >= 3
        for key in JUDGED:
            values = [row[key] for row in rec["per_seed"]]
            assert rec[key]["median"] == pytest.approx(float(np.median(values)))
            assert (rec[key]["min"], rec[key]["max"]) == (min(values), max(values))
            assert verdicts[label][key]["within"] == ((label, key) not in OUTSIDE), (label, key, rec[key],
                                                                                   verdicts[label][key])
            assert rec["judged"][key] == verdicts[label][key]
    assert family_table(doc) in (ROOT / "docs" / "synthetic.md").read_text()
