"""The synthetic street (scene kind ``street``): it renders walls, kerbs and paving with exact ground truth, its
camera moves as the forest trail's, its texture is smoother than the forest's (the paper's Fig. 3d: structured
scenes below forests on the variance of the Laplacian), and adding it left the forest presets' frames and
parameter dumps as they were."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from harness.appearance.measures import laplacian_variance
from harness.catalog.named import open_sequence
from harness.datasets.canonical import is_canonical
from harness.synth import catalog_params, make_params, make_renderer
from harness.synth.embedded import ensure_generated
from harness.synth.realism import camera_motion_per_frame
from harness.synth.street import WALL

FRAMES = (0, 60, 120, 180, 240)


def _laplacian_median(name: str) -> float:
    renderer = make_renderer(catalog_params(name))
    return float(np.median([laplacian_variance(renderer.render(i).image) for i in FRAMES]))


def test_street_renders_walls_ground_and_sky() -> None:
    out = make_renderer(make_params("street", frames=30, camera={"width": 160, "height": 120})).render(
        15, with_depth=True)
    share = np.bincount(out.kind.ravel(), minlength=WALL + 1) / out.kind.size
    assert share[WALL] > 0.2 and share[1] > 0.2, share  # facades and kerbs; the paved ground
    assert share[3] == 0 and share[4] == 0  # no trunks, no foliage
    assert 60 < float(np.median(out.image)) < 200


def test_street_has_ground_truth_and_is_deterministic(tmp_path: Path) -> None:
    params = make_params("street", frames=4, camera={"width": 64, "height": 48}, gps={"enabled": False})
    out = ensure_generated(params, tmp_path / "street", workers=1)
    assert is_canonical(out)
    gt = open_sequence(out).ground_truth
    assert gt is not None and len(gt.timestamps_s) == 4
    assert 0.6 * 15.0 < np.linalg.norm(gt.positions[-1] - gt.positions[0]) <= 15.0  # along the 15 m street
    again = make_renderer(params).render(2).image
    assert np.array_equal(again, make_renderer(params).render(2).image)
    assert json.loads((out / "manifest.json").read_text())["params"]["scene"]["kind"] == "street"


def test_street_camera_moves_as_the_forest_trail() -> None:
    street = camera_motion_per_frame(catalog_params("synthetic_street"))
    trail = camera_motion_per_frame(catalog_params("synthetic_trail"))
    assert street == pytest.approx(trail, rel=0.05)
    assert street["translation_m_median"] == pytest.approx(0.05, rel=0.1)
    params = catalog_params("synthetic_street")
    assert (params.fps, params.camera.width, params.camera.height) == (15.0, 640, 480)


def test_street_variance_of_the_laplacian_below_the_forests() -> None:
    street = _laplacian_median("synthetic_street")
    for forest in ("synthetic_forest", "synthetic_trail"):
        assert street < 0.7 * _laplacian_median(forest), forest


#: sha256 (first 16 hex digits) of frames 0, 9 and 19 of each preset at 96x72, 20 frames, and of its parameter
#: dump, as the generator made them before the street existed (the forest as its preset is now, without blur and
#: with a sensor noise of 0.45: the same bytes with and without the street's code).
FOREST_HASHES = {
    "forest": ("982fb3b2be7bdc29", "a48d14126c9b429b"),
    "forest_calm": ("3d9edeb1442d29e8", "a599410ecc718b26"),
    "trail": ("c2b90e5a038e2ef9", "8ab560d7201bcd90"),
    "trail_long": ("0b33fa20caac222c", "1cd76127f41d294d"),
}


@pytest.mark.parametrize("preset", sorted(FOREST_HASHES))
def test_forest_presets_keep_their_bytes_and_parameters(preset: str) -> None:
    params = make_params(preset, frames=20, camera={"width": 96, "height": 72})
    renderer = make_renderer(params)
    frames = hashlib.sha256(b"".join(renderer.render(i).image.tobytes() for i in (0, 9, 19))).hexdigest()[:16]
    dump = hashlib.sha256(json.dumps(params.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()[:16]
    assert (frames, dump) == FOREST_HASHES[preset]
    assert "kind" not in params.model_dump()["scene"]
