"""One real ORB-SLAM3 run (pyorbslam3, local backend) per forest layout reader, on rendered frames written in that
dataset's published layout with its ground truth in the dataset's own frame and units: a wrong conversion of the
ground truth (NED, the lidar extrinsic, EPSG:2949, index matching) or of the calibration shows as a large ATE."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from _forest_fixtures import write_botanic_garden, write_finnforest, write_fomo, write_rover, write_tartanair

from harness.catalog.named import open_sequence
from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.folder import validate_run_dir
from harness.traj.local_frame import POSITIONS_ONLY_NOTE

pytestmark = pytest.mark.slow
FRAMES = 60  # 2 m of the clean trail at 15 Hz


@pytest.fixture(scope="module")
def source(seq_dir: Path) -> tuple[list[np.ndarray], np.ndarray, object, object]:
    """The first frames of the clean trail (conftest's ``seq_dir``; ``vocab`` is conftest's too)."""
    seq = open_sequence(seq_dir).head(FRAMES)
    frames = [f.image for f in seq]
    gt = seq.ground_truth
    t = seq.timestamps_s
    nearest = np.argmin(np.abs(gt.timestamps_s[:, None] - t[None, :]), axis=0)  # times.txt rounds to 1 ns
    assert np.allclose(gt.timestamps_s[nearest], t, atol=1e-6)
    return frames, t, gt.subset(nearest).with_timestamps(t), seq.calibration


def _run(dataset: Path, vocab: Path, out: Path, camera: str | None = None, rectify: bool = False
         ) -> tuple[dict, dict]:
    spec = RunSpec(system="orbslam3", dataset=str(dataset), params={"n_features": 1000, "vocab": str(vocab.resolve())},
                   input=InputOptions(camera=camera, rectify=rectify), out_root=out, appearance=False,
                   timeout_s=300)
    rec = execute_run(spec)
    if rec.status != "ok" or (rec.metrics["ate_sim3_rmse"] or 1.0) >= 0.1:
        rec = execute_run(spec.model_copy(update={"out_root": out / "second-run"}))  # ORB-SLAM3 is not deterministic
    validate_run_dir(rec.run_dir)
    config = yaml.safe_load((rec.run_dir / "config.yaml").read_text())
    m = rec.metrics
    assert rec.status == "ok", m["failure"]
    assert m["tracked_fraction"] > 0.6 and m["ate_coverage"] > 0.5
    assert m["ate_sim3_rmse"] is not None and m["ate_sim3_rmse"] < 0.1  # metres, on a 2 m path
    return m, config


@pytest.mark.parametrize("rectify", [False, True])
def test_run_rover_t265_fisheye(source, vocab: Path, tmp_path: Path, rectify: bool) -> None:
    frames, t, gt, cal = source
    seq = write_rover(tmp_path / "garden_large_2024-05-29_1", frames, t, gt, cal)
    m, config = _run(seq, vocab, tmp_path / "runs", camera="t265_left", rectify=rectify)
    assert POSITIONS_ONLY_NOTE in m["score_notes"] and config["dataset"]["ground_truth_positions_only"]
    assert config["dataset"]["camera"] == "t265_left" and config["spec"]["input"]["camera"] == "t265_left"
    # the run records whether the fisheye went to the system as such (KannalaBrandt8) or rectified to a pinhole
    assert config["spec"]["input"]["rectify"] is rectify
    assert config["calibration"]["distortion"] == ("none" if rectify else "equidistant")
    assert ("rectified from equidistant" in config["calibration"]["name"]) is rectify


def test_run_fomo(source, vocab: Path, tmp_path: Path) -> None:
    frames, t, gt, cal = source
    rec = write_fomo(tmp_path / "red_2024-11-21-10-34", frames, t, gt, cal)
    m, config = _run(rec, vocab, tmp_path / "runs")
    assert POSITIONS_ONLY_NOTE in m["score_notes"] and config["dataset"]["camera"] == "zedx_left"


def test_run_tartanair(source, vocab: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    frames, t, gt, cal = source
    # bring the rendered 457-px focal length to TartanAir's 320 px: shrink, then pad to 640x480 about the centre
    s = 320.0 / cal.fx
    w, h = round(640 * s), round(480 * s)
    padded = []
    for img in frames:
        canvas = np.zeros((480, 640, 3), np.uint8)
        small = cv2.resize(img if img.ndim == 3 else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR), (w, h),
                           interpolation=cv2.INTER_AREA)
        canvas[(480 - h) // 2:(480 - h) // 2 + h, (640 - w) // 2:(640 - w) // 2 + w] = small
        padded.append(canvas)
    # the clean sequence runs at 15 Hz: prepare it as a catalog entry would be, with its rate
    traj = write_tartanair(tmp_path / "gascola" / "Easy" / "P000", padded, gt)
    from harness.catalog.prepare import prepare_dataset

    data = tmp_path / "data"
    out = prepare_dataset("tartanair_gascola", traj, root=data, fps=15.0, link=True)
    monkeypatch.setenv("HARNESS_DATA", str(data))
    m, config = _run(Path("tartanair_gascola"), vocab, tmp_path / "runs")
    assert out.is_dir() and POSITIONS_ONLY_NOTE not in m["score_notes"]
    assert config["calibration"]["fx"] == 320.0


def test_run_botanic_garden(source, vocab: Path, tmp_path: Path) -> None:
    frames, t, gt, cal = source
    seq, _ = write_botanic_garden(tmp_path / "1005_00", frames, t, gt, cal)
    m, config = _run(seq, vocab, tmp_path / "runs")
    assert config["dataset"]["camera"] == "gray_left" and config["calibration"]["fx"] == pytest.approx(cal.fx)


def test_run_finnforest(source, vocab: Path, tmp_path: Path) -> None:
    frames, t, gt, cal = source
    seq = write_finnforest(tmp_path / "S01_13Hz", frames, t, gt, cal)
    m, config = _run(seq, vocab, tmp_path / "runs")
    assert config["dataset"]["camera"] == "cam2" and not config["dataset"]["ground_truth_positions_only"]
