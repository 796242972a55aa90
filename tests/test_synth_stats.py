"""The controls move the paper's image statistics in the documented direction."""

from __future__ import annotations

import pytest

from tests._synth_fixtures import frames, median_stats, small_params


@pytest.fixture(scope="module")
def lighting_pair() -> tuple[dict, dict]:
    still = {"wind": 0.0, "noise": 0.0, "blur": 0.0}
    low = median_stats(frames(small_params("trail", lighting=0.0, **still)))
    high = median_stats(frames(small_params("trail", lighting=1.0, **still)))
    return low, high


def test_lighting_raises_luminance_change(lighting_pair: tuple[dict, dict]) -> None:
    low, high = lighting_pair
    assert high["lum_change"] > 1.5 * low["lum_change"], (low, high)


def test_lighting_raises_contrast_change(lighting_pair: tuple[dict, dict]) -> None:
    low, high = lighting_pair
    assert high["contrast_change"] > 1.2 * low["contrast_change"], (low, high)


def test_wind_raises_kl_divergence() -> None:
    # nearly still camera, constant light: histogram change comes from the swaying foliage
    common = {"lighting": 0.0, "noise": 0.0, "blur": 0.0, "motion": {"length_m": 0.6}}
    calm = median_stats(frames(small_params("trail", wind=0.0, **common)))
    windy = median_stats(frames(small_params("trail", wind=1.0, **common)))
    assert windy["kl"] > 1.3 * calm["kl"], (calm, windy)


def test_forest_differs_from_forest_calm_like_real_from_game_engine() -> None:
    real = median_stats(frames(small_params("forest")))
    game = median_stats(frames(small_params("forest_calm")))
    assert real["lum_change"] > game["lum_change"], (real, game)
    assert real["kl"] > game["kl"], (real, game)
    assert real["laplacian_var"] > game["laplacian_var"], (real, game)
