"""pycolmap (and the colmap CLI where its binary exists) on a tiny sequence: registered fraction, models, points."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.formats.ply import read_ply
from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.folder import validate_run_dir
from runners.colmap import colmap_binary
from tests._run_seq import clean_sequence

pytestmark = pytest.mark.slow

TINY = InputOptions(fps=7.5, head=14, resize=(320, 240))  # 14 frames of 320x240, 0.13 m apart
# The same 14 frames at the sequence's own 640x480. The COLMAP CLI's model of the 320x240 frames is about 5 cm off
# on the 1.7 m path, half its frames beyond the correctness bound, and COLMAP does not repeat itself exactly, so
# its status went between ok and diverged from run to run; at 640x480 about 80 % of the frames are correct.
FULL = InputOptions(fps=7.5, head=14)


def _check(rec, tmp_path: Path, width: int = 320) -> None:
    m = rec.metrics
    assert rec.status == "ok", m["failure"]
    s = m["system"]
    assert s["n_models"] >= 1 and s["largest_model_images"] >= 8
    assert s["registered_fraction"] == pytest.approx(m["tracked_fraction"])
    assert m["n_map_points"] == s["n_points"] > 200
    points, colours = read_ply(rec.run_dir / "points.ply")
    assert len(points) == m["n_map_points"] and colours is not None
    config, metrics = validate_run_dir(rec.run_dir)
    assert config.dataset.materialised and config.calibration["width"] == width
    assert metrics.ate_sim3_rmse is not None


def test_pycolmap_tiny_sequence(harness_cache: Path, tmp_path: Path) -> None:
    spec = RunSpec(system="pycolmap", dataset=str(clean_sequence(harness_cache)), input=TINY, out_root=tmp_path,
                   params={"max_features": 768, "overlap": 5}, appearance=False, timeout_s=600)  # fmt: skip
    _check(execute_run(spec), tmp_path)


@pytest.mark.skipif(colmap_binary() is None, reason="the colmap binary is not installed (apt-get install colmap)")
def test_colmap_cli_tiny_sequence(harness_cache: Path, tmp_path: Path) -> None:
    spec = RunSpec(system="colmap", dataset=str(clean_sequence(harness_cache)), input=FULL, out_root=tmp_path,
                   params={"max_features": 768, "overlap": 5}, appearance=False, timeout_s=600)  # fmt: skip
    rec = execute_run(spec)
    _check(rec, tmp_path, width=640)
    assert rec.version.startswith("colmap-3")
