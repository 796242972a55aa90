"""Real end-to-end ORB-SLAM3 runs (pyorbslam3 in a child process) on a short clean synthetic sequence, and on the
real EuRoC micro clip (which correctly does not initialise)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.formats.ply import read_ply
from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.folder import validate_run_dir
from harness.run.store import ResultsStore
from harness.vocab import file_sha256

pytestmark = pytest.mark.slow


# lockstep pacing (the default): each frame goes in when every ORB-SLAM3 thread is idle, so 3000 features track on
# a shared 2-core machine as on a quiet one; the 3000-feature run at 320x240 (at 640x480 its lockstep mapping of 60
# frames costs 2.5 min on a quiet core, at 320x240 45 s)
@pytest.mark.parametrize(("n_features", "frames", "size"), [(1000, 80, None), (3000, 60, (320, 240))])
def test_orbslam3_tracks_synthetic(seq_dir: Path, vocab: Path, tmp_path: Path, n_features: int, frames: int,
                                   size: tuple[int, int] | None) -> None:  # fmt: skip
    spec = RunSpec(system="orbslam3", dataset=str(seq_dir), params={"n_features": n_features},
                   input=InputOptions(head=frames, resize=size), out_root=tmp_path, appearance=False,
                   timeout_s=600)  # fmt: skip
    rec = execute_run(spec)
    if rec.status == "ok" and (rec.metrics["ate_sim3_rmse"] or 1.0) >= 0.1:
        # ORB-SLAM3 is not deterministic: a poor monocular initialisation now and then gives 15-20 cm on this path
        # (seen once in CI at 3000 features); an adapter that mixes up poses fails both runs, so one more run decides
        tmp_path = tmp_path / "second-run"
        rec = execute_run(spec.model_copy(update={"out_root": tmp_path}))
    m = rec.metrics
    assert rec.status == "ok", m["failure"]
    assert m["tracked_fraction"] > 0.6 and m["init_frame"] < 20
    assert m["correct_fraction"] > 0.6 and m["pacing"] == {"mode": "lockstep"}
    assert m["system"]["driver_timing"]["lockstep_waits"] == frames and m["cpu_s"] > 0
    assert m["ate_sim3_rmse"] is not None and m["ate_sim3_rmse"] < 0.1  # metres, on a ~2 m path
    assert m["ate_coverage"] > 0.5 and m["n_keyframes"] >= 3 and m["n_map_points"] > 200
    assert 100 < m["peak_rss_mb"] < 2000 and m["ms_per_frame_median"] > 0
    config, _ = validate_run_dir(rec.run_dir)
    assert config.params["n_features"] == n_features
    assert f"Features per image: {n_features}" in (rec.run_dir / "log.txt").read_text()  # the setting is honoured
    vocabulary = config.resolved_inputs["vocabulary"]
    assert vocabulary.sha256 == file_sha256(vocab) and vocabulary.path == str(vocab.resolve())
    assert vocabulary.details["levels"] >= 5
    points, _ = read_ply(rec.run_dir / "points.ply")
    assert len(points) == m["n_map_points"]
    assert (rec.run_dir / "keyframes.tum").read_text().count("\n") == m["n_keyframes"]
    with ResultsStore.under(tmp_path) as store:
        (row,) = store.query(system="orbslam3")
    assert row.input_sha256 == {"vocabulary": vocabulary.sha256} and row.params["n_features"] == n_features


def test_euroc_micro_does_not_initialise(shared_dir: Path, vocab: Path, tmp_path: Path) -> None:
    clip = shared_dir / "data" / "euroc_v101_micro"
    spec = RunSpec(system="orbslam3", dataset=str(clip), out_root=tmp_path, appearance=False, timeout_s=240,
                   input=InputOptions(head=60))  # fmt: skip
    rec = execute_run(spec)
    assert rec.status == "not_initialised"  # the camera moves about 2 cm: monocular SLAM rightly refuses
    assert rec.metrics["n_frames"] == 60 and rec.metrics["n_tracked"] == 0 and rec.metrics["exit_code"] == 0
    config, metrics = validate_run_dir(rec.run_dir)
    assert config.dataset.materialised and config.calibration["distortion"] == "radtan"
    assert json.loads((rec.run_dir / "metrics.json").read_text())["status"] == "not_initialised"
