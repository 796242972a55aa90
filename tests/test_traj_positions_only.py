"""Position-only ground truth as a first-class reference (ATE, tracked fraction, scale drift from 3-DoF positions,
the results saying so), map coordinates to a local metric frame, the camera input option, and `dataset fetch`
of the TartanAir entries (loopback mirror; the real host is unreachable here)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from _datasets_fixtures import RangeServer, zip_tree
from _forest_fixtures import write_tartanair
from scipy.spatial.transform import Rotation

from harness.errors import NetworkError
from harness.run.api import InputOptions, RunSpec
from harness.traj.local_frame import POSITIONS_ONLY_NOTE, geodetic_to_local, projected_to_local
from harness.traj.run_score import score_run
from harness.types.trajectory import Trajectory


def _walk(n: int = 400, step_m: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.1
    s = np.arange(n) * step_m
    return t, np.column_stack([s, 5.0 * np.sin(s / 15.0), 0.2 * np.cos(s / 7.0)])  # 100 m, winding


def test_score_run_on_position_only_reference() -> None:
    t, p = _walk()
    gt = Trajectory.from_positions(t, p, positions_only=True)
    rot = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    est = 0.5 * p @ rot.T + [3.0, -1.0, 0.5]  # a Sim(3) of the truth: ATE 0
    est[:100] = np.nan  # not tracked before frame 100
    q = np.tile([0.3, -0.2, 0.1, 0.9], (len(t), 1))  # orientations that the reference cannot judge
    score = score_run(t, None, None, None, est, q, ground_truth=gt)
    assert score.tracking.tracked_fraction == pytest.approx(0.75)
    assert score.ate_sim3_rmse == pytest.approx(0.0, abs=1e-9) and score.ate_coverage == pytest.approx(0.75)
    assert score.scale_drift_pct_per_100m == pytest.approx(0.0, abs=1e-6)
    assert POSITIONS_ONLY_NOTE in score.notes
    # a growing scale is seen from positions alone
    grow = p * (1.0 + 0.002 * np.arange(len(t)))[:, None]
    drift = score_run(t, None, None, None, grow, q, ground_truth=gt).scale_drift_pct_per_100m
    assert drift is not None and abs(drift) > 10
    full = score_run(t, None, None, None, est, q, ground_truth=Trajectory.from_positions(t, p))
    assert POSITIONS_ONLY_NOTE not in full.notes  # a 6-DoF reference says nothing of the kind


def test_flag_survives_subsets() -> None:
    t, p = _walk(10)
    gt = Trajectory.from_positions(t, p, positions_only=True)
    assert gt.subset(slice(2, 5)).positions_only and gt.shifted(1.0).positions_only
    assert not Trajectory.from_positions(t, p).positions_only


def test_local_frames() -> None:
    xyz = np.array([[321_000.0, 5_245_000.0, 800.0], [321_003.0, 5_245_004.0, 801.0]])
    assert np.allclose(projected_to_local(xyz), [[0, 0, 0], [3, 4, 1]])
    enu = geodetic_to_local(np.array([47.3, 47.3 + 100 / 111_132.954]), np.array([-71.1, -71.1]), np.zeros(2))
    assert np.allclose(enu[1], [0.0, 100.0, 0.0], atol=0.5)  # 100 m north


def test_camera_option_keeps_old_hashes() -> None:
    spec = RunSpec(system="orbslam3", dataset="x")
    old = json.dumps({"params": {}, "input": {k: v for k, v in InputOptions().model_dump(mode="json").items()
                                              if k not in ("camera", "rectify", "calibration")}}, sort_keys=True)
    assert spec.params_hash() == hashlib.sha256(old.encode()).hexdigest()[:16]
    chosen = spec.model_copy(update={"input": InputOptions(camera="t265_left")})
    assert chosen.params_hash() != spec.params_hash()
    straight = spec.model_copy(update={"input": InputOptions(rectify=True)})
    assert straight.params_hash() not in (spec.params_hash(), chosen.params_hash())


def test_fetch_tartanair_from_mirror_and_unreachable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from harness.catalog.fetch import fetch_dataset
    from harness.catalog.info import dataset_info
    from harness.catalog.named import open_sequence

    monkeypatch.setenv("HARNESS_DATA", str(tmp_path / "data"))
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 255, (480, 640, 3), dtype=np.uint8) for _ in range(4)]
    t = np.arange(4) / 10.0
    gt = Trajectory.from_positions(t, np.column_stack([0.2 * np.arange(4), np.zeros(4), np.zeros(4)]))
    env = tmp_path / "src" / "gascola"
    write_tartanair(env / "gascola" / "Easy" / "P000", frames, gt)  # the archive nests <env>/<env>/Easy/P000
    archive = zip_tree(env, tmp_path / "image_left.zip")
    srv = RangeServer(archive.read_bytes(), "image_left.zip")
    try:
        monkeypatch.setenv("HARNESS_DATASET_MIRROR", srv.base + "/mirror")
        out = fetch_dataset("tartanair_gascola", timeout_s=5)
    finally:
        srv.close()
    assert srv.requests[0][0] == "/mirror/image_left.zip"
    assert (tmp_path / "data" / "downloads" / "tartanair_gascola" / "image_left.zip").is_file()
    seq = open_sequence("tartanair_gascola")
    assert out.name == "tartanair_gascola" and len(seq) == 4 and seq.fps == pytest.approx(10.0)
    assert dataset_info("tartanair_gascola").ground_truth_length_m == pytest.approx(0.6)
    monkeypatch.delenv("HARNESS_DATASET_MIRROR")
    with pytest.raises(NetworkError) as exc:
        fetch_dataset("tartanair_seasonsforest", timeout_s=2)
    text = str(exc.value)
    assert "cannot reach airlab-cloud.andrew.cmu.edu:8080" in text and "seasonsforest/Easy/image_left.zip" in text
    assert "\n" not in text
