"""The five forest layouts read as published (ROVER, FoMo, TartanAir, BotanicGarden, FinnForest): what
`dataset info` reports, each dataset's ground truth in its own frame and units brought to world-from-camera,
the camera selector, and the one-line errors on bad input in these layouts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _forest_fixtures import (
    write_botanic_garden,
    write_finnforest,
    write_fomo,
    write_rover,
    write_tartanair,
)
from scipy.spatial.transform import Rotation

from harness.calibration import Calibration, DistortionModel
from harness.catalog.info import dataset_info
from harness.catalog.named import open_sequence
from harness.datasets.layouts import detect_format
from harness.errors import CalibrationError, ConfigError, DatasetError, HarnessError
from harness.types.trajectory import Trajectory

N = 8
TIMES = 1000.0 + np.arange(N) / 10.0  # 10 Hz, 0.7 s
CAL = Calibration(name="fixture", width=64, height=48, fx=50.0, fy=52.0, cx=31.5, cy=23.5)


def _frames(w: int = 64, h: int = 48) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(N)]


def _gt() -> Trajectory:
    """World-from-camera: 0.1 m a frame along x with a turning heading (0.7 m in all)."""
    pos = np.column_stack([0.1 * np.arange(N), np.zeros(N), np.zeros(N)])
    quat = Rotation.from_euler("y", 5.0 * np.arange(N)[:, None], degrees=True).as_quat()
    return Trajectory(TIMES, pos, quat)


def _one_line(exc: HarnessError, *names: str) -> str:
    text = str(exc)
    assert "\n" not in text
    for n in names:
        assert n in text, text
    return text


# ---------------------------------------------------------------- ROVER


@pytest.mark.parametrize(("sensors", "gt_name"), [("official", "groundtruth.txt"), ("loaders", "ground_truth.txt"),
                                                   ("official", "groundtruth/groundtruth.csv")])
def test_rover_info_every_published_form(tmp_path: Path, sensors: str, gt_name: str) -> None:
    seq = write_rover(tmp_path / "garden_small_2023-08-18", _frames(), TIMES, _gt(), CAL, sensors=sensors,
                      gt_name=gt_name)
    assert detect_format(seq) == "rover"
    inf = dataset_info(seq)
    assert (inf.frames, inf.width, inf.height) == (N, 64, 48)
    assert inf.duration_s == pytest.approx(0.7) and inf.fps == pytest.approx(10.0)
    assert inf.camera == "d435i" and inf.cameras == ["d435i", "picam", "t265_left", "t265_right"]
    c = inf.calibration
    assert (c["fx"], c["fy"], c["cx"], c["cy"]) == (50.0, 52.0, 31.5, 23.5)
    assert c["distortion"] == "radtan" and c["T_body_cam"] and "states no model" in c["name"]
    # 4-Hz total-station positions sampled at the image times: one per image, the 0.7 m path
    assert inf.ground_truth_poses == N and inf.ground_truth_length_m == pytest.approx(0.7, abs=1e-6)
    assert inf.ground_truth_positions_only


def test_rover_cameras_and_fisheye(tmp_path: Path) -> None:
    seq = write_rover(tmp_path / "park_2023-07-31", _frames(), TIMES, _gt(), CAL)
    t265 = open_sequence(seq, camera="t265_left")
    assert t265.camera == "t265_left" and t265.calibration.distortion == DistortionModel.equidistant
    assert "as stated in the file" in t265.calibration.name
    assert next(iter(t265)).image.ndim == 2  # the T265 is monochrome
    assert np.allclose(t265.timestamps_s, TIMES + 0.002)  # its own clock
    pi = open_sequence(seq, camera="picam")
    assert pi.calibration.distortion == DistortionModel.equidistant and "states no model" in pi.calibration.name
    with pytest.raises(DatasetError, match="unknown camera 'zed'") as exc:
        open_sequence(seq, camera="zed")
    _one_line(exc.value, "d435i, picam, t265_left, t265_right")
    # the exporters: ORB-SLAM3 takes the fisheye as KannalaBrandt8, the pinhole-only systems refuse it clearly
    from runners.lsd_slam import to_lsd_cfg
    from runners.orbslam2 import to_orbslam2_settings
    from runners.orbslam3 import to_orbslam3_settings
    from runners.svo import to_svo_yaml

    fisheye = t265.calibration.model_copy(update={"fps": 30.0})
    assert 'Camera.type: "KannalaBrandt8"' in to_orbslam3_settings(fisheye)
    for export in (to_orbslam2_settings, to_svo_yaml, to_lsd_cfg):
        with pytest.raises(CalibrationError) as err:
            export(fisheye)
        _one_line(err.value, "equidistant", "fisheye", "input.camera=")


def test_rover_bad_input(tmp_path: Path) -> None:
    seq = write_rover(tmp_path / "campus_2024", _frames(), TIMES, _gt(), CAL)
    listed = seq / "intelrealsense_D435i" / "rgb.txt"
    first = listed.read_text().split()[1]
    (seq / "intelrealsense_D435i" / first).unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq)
    _one_line(exc.value, str(listed), f"{N - 1} of the {N} images", "rgb.txt")
    listed.unlink()  # a missing timestamp list: that camera is gone; asking for it names the cameras there are
    with pytest.raises(DatasetError, match="unknown camera 'd435i'"):
        open_sequence(seq, camera="d435i")
    (seq.parent / "calibration" / "calib_picam.yaml").unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq, camera="picam")
    _one_line(exc.value, "calib_picam.yaml", "calibration not found")


# ---------------------------------------------------------------- FoMo


def test_fomo_info_projected_ground_truth(tmp_path: Path) -> None:
    rec = write_fomo(tmp_path / "red_2024-11-21-10-34", _frames(), TIMES, _gt(), CAL, gt_rate_hz=20.0)
    assert detect_format(rec) == "fomo"
    inf = dataset_info(rec)
    assert (inf.frames, inf.width, inf.height, inf.camera) == (N, 64, 48, "zedx_left")
    assert inf.fps == pytest.approx(10.0, rel=1e-4) and inf.duration_s == pytest.approx(0.7, abs=1e-6)
    assert inf.calibration["fy"] == 52.0 and inf.calibration["distortion"] == "none"
    seq = open_sequence(rec)
    assert next(iter(seq)).image.shape == (48, 64, 3)  # the 4-channel PNGs lose their alpha
    gt = seq.ground_truth
    assert gt is not None and gt.positions_only and inf.ground_truth_positions_only
    # EPSG:2949 metres minus the first position: the fixture's path about the origin
    assert inf.ground_truth_poses == N and inf.ground_truth_length_m == pytest.approx(0.7, abs=1e-3)
    assert np.allclose(gt.positions, _gt().positions, atol=1e-3)


def test_fomo_unknown_frame_and_geodetic(tmp_path: Path) -> None:
    rec = write_fomo(tmp_path / "blue_2025", _frames(), TIMES, _gt(), CAL, origin=np.array([46.9, -71.1, 0.0]))
    with pytest.raises(DatasetError) as exc:
        open_sequence(rec)
    _one_line(exc.value, str(rec / "gt.txt"), "unknown frame", "EPSG:2949", "gt_crs")
    # the same numbers as geodetic degrees are far too far apart for the route: re-write them as tiny offsets
    lines = []
    for line in (rec / "gt.txt").read_text().splitlines():
        t, x, y, z, *q = line.split()
        lat = 47.3 + (float(x) - 46.9) / 111_132.0  # metres north -> degrees of latitude, near enough
        lines.append(f"{t} {lat:.10f} -71.15 {z} {' '.join(q)}")
    (rec / "gt.txt").write_text("\n".join(lines) + "\n")
    gt = open_sequence(rec, gt_crs="geodetic").ground_truth
    assert gt is not None and gt.positions_only
    assert np.allclose(gt.positions[:, 1], _gt().positions[: len(gt), 0], atol=5e-3)  # the path runs north
    with pytest.raises(ConfigError, match="gt_crs"):
        open_sequence(rec, gt_crs="epsg:4326")


# ---------------------------------------------------------------- TartanAir


def test_tartanair_ned_and_required_fps(tmp_path: Path) -> None:
    traj = write_tartanair(tmp_path / "seasonsforest" / "Easy" / "P000", _frames(640, 480), _gt())
    write_tartanair(tmp_path / "seasonsforest" / "Easy" / "P001", _frames(640, 480)[:3], _gt().subset(slice(0, 3)))
    env = tmp_path / "seasonsforest"
    assert detect_format(env) == "tartanair"
    with pytest.raises(DatasetError) as exc:
        open_sequence(env)
    _one_line(exc.value, str(traj / "pose_left.txt"), "no timestamps or frame rate", "fps=")
    inf = dataset_info(env, fps=10.0)
    assert (inf.name, inf.frames, inf.width, inf.height) == ("seasonsforest_Easy_P000", N, 640, 480)
    assert inf.duration_s == pytest.approx(0.7) and inf.fps == pytest.approx(10.0)
    assert (inf.calibration["fx"], inf.calibration["cx"], inf.calibration["cy"]) == (320.0, 320.0, 240.0)
    assert inf.ground_truth_poses == N and inf.ground_truth_length_m == pytest.approx(0.7)
    seq = open_sequence(env, fps=10.0)
    # NED back to camera axes: the same world-from-camera poses (relative to the first) as were written
    rel = np.linalg.inv(seq.ground_truth.matrices()[0]) @ seq.ground_truth.matrices()
    want = np.linalg.inv(_gt().matrices()[0]) @ _gt().matrices()
    assert np.allclose(rel, want, atol=1e-6)
    assert len(open_sequence(env, fps=10.0, trajectory="P001")) == 3
    (traj / "pose_left.txt").write_text("\n".join((traj / "pose_left.txt").read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(DatasetError) as exc:
        open_sequence(traj, fps=10.0)
    _one_line(exc.value, "pose_left.txt", f"{N - 1} poses but {N} images")


# ---------------------------------------------------------------- BotanicGarden


def test_botanic_garden_lidar_frame_to_camera(tmp_path: Path) -> None:
    seq, tf = write_botanic_garden(tmp_path / "1005_00", _frames(), TIMES, _gt(), CAL)
    assert detect_format(seq) == "botanic_garden"
    inf = dataset_info(seq)
    assert (inf.frames, inf.width, inf.height, inf.camera) == (N, 64, 48, "gray_left")
    assert inf.cameras == ["gray_left", "rgb_left"] and inf.fps == pytest.approx(10.0)
    # the 2x calibration file scaled to the images (pixel-centre convention)
    assert inf.calibration["fx"] == pytest.approx(50.0) and inf.calibration["cx"] == pytest.approx(31.5)
    assert inf.ground_truth_poses == N and inf.ground_truth_length_m == pytest.approx(0.7, abs=1e-6)
    gt = open_sequence(seq).ground_truth
    assert np.allclose(gt.matrices(), _gt().matrices(), atol=1e-6)  # T_world_cam = T_world_vlp16 @ T_vlp16_cam
    rgb = open_sequence(seq, camera="rgb_left")
    assert next(iter(rgb)).image.ndim == 3
    vlp16_from_rgb0 = np.linalg.inv(tf["T_rgb0_vlp16"])
    vlp16_from_gray0 = np.linalg.inv(tf["T_xsens_vlp16"]) @ tf["T_xsens_gray0"]
    want = _gt().matrices() @ np.linalg.inv(vlp16_from_gray0) @ vlp16_from_rgb0
    assert np.allclose(rgb.ground_truth.matrices(), want, atol=1e-6)


def test_botanic_garden_bad_input(tmp_path: Path) -> None:
    seq, _ = write_botanic_garden(tmp_path / "1018_00", _frames(), TIMES, _gt(), CAL)
    (seq / "c4a3a4" / f"{N - 1:06d}.tiff").unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq)
    _one_line(exc.value, str(seq / "1018_00_time_gray.txt"), f"has {N - 1} images, fewer than the {N}")
    (seq / "1018_00_time_gray.txt").unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq, format="botanic_garden")
    _one_line(exc.value, "1018_00_time_gray.txt", "timestamp list of the gray cameras not found")
    (tmp_path / "calib" / "extrinsics" / "calib_chain.yaml").unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq, camera="rgb_left")
    _one_line(exc.value, "GT_output.txt", "vlp16 frame", "calib_chain.yaml")
    assert open_sequence(seq, camera="rgb_left", gt_frame="camera").ground_truth is not None
    with pytest.raises(ConfigError, match="gt_frame"):
        open_sequence(seq, camera="rgb_left", gt_frame="livox")


# ---------------------------------------------------------------- FinnForest


def test_finnforest_index_matched(tmp_path: Path) -> None:
    seq = write_finnforest(tmp_path / "S01_13Hz", _frames(), TIMES, _gt(), CAL)
    assert detect_format(seq) == "finnforest"
    inf = dataset_info(seq)
    assert (inf.frames, inf.width, inf.height, inf.camera, inf.cameras) == (N, 64, 48, "cam2", ["cam2", "cam3"])
    assert inf.duration_s == pytest.approx(0.7) and inf.fps == pytest.approx(10.0)
    assert inf.calibration["fy"] == 52.0 and "P1 of stereoParam_cam23.YAML" in inf.calibration["name"]
    assert inf.ground_truth_poses == N and inf.ground_truth_length_m == pytest.approx(0.7, abs=1e-6)
    assert "P2" in open_sequence(seq, camera="cam3").calibration.name
    assert np.allclose(open_sequence(seq).ground_truth.matrices(), _gt().matrices(), atol=1e-6)
    inverted = open_sequence(seq, gt_camera_from_world=True).ground_truth.matrices()
    assert np.allclose(inverted, np.linalg.inv(_gt().matrices()), atol=1e-6)
    gt_file = seq / "GT_S01.txt"
    gt_file.write_text("\n".join(gt_file.read_text().splitlines()[:-2]) + "\n")
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq)
    _one_line(exc.value, str(gt_file), f"{N - 2} poses but {N} images", "matched by index")
    (seq / "images_cam2_sr22555667" / "000003.png").unlink()
    with pytest.raises(DatasetError) as exc:
        open_sequence(seq)
    _one_line(exc.value, "timestampSecNanoSec_S01.txt", f"{N - 1} images, fewer than the {N} timestamps")


# ---------------------------------------------------------------- catalog, prepare, CLI


def test_catalog_entries_and_prepared_camera(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_DATA", str(tmp_path / "data"))
    from harness.catalog.named import CATALOG
    from harness.catalog.prepare import prepare_dataset

    for name in ("rover", "fomo", "tartanair_seasonsforest", "tartanair_winter", "tartanair_gascola",
                 "botanic_garden", "finnforest"):
        e = CATALOG[name]
        assert e.how_to_get and e.format == name.split("_")[0] if name.startswith("tartanair") else e.format
        assert dataset_info(name).how_to_get == e.how_to_get
    assert CATALOG["tartanair_gascola"].url and CATALOG["tartanair_gascola"].reader_options == {"fps": 10.0}
    src = write_rover(tmp_path / "src" / "garden_small_2023-08-18", _frames(), TIMES, _gt(), CAL)
    prepare_dataset("rover", src, sequence="summer_t265", link=True, camera="t265_left")
    prepare_dataset("rover", src, sequence="summer")  # canonical copy of the default camera
    fish = open_sequence("rover:summer_t265")
    assert fish.camera == "t265_left" and fish.calibration.distortion == DistortionModel.equidistant
    copy = open_sequence("rover:summer")
    assert copy.camera == "d435i" and copy.ground_truth is not None and copy.ground_truth.positions_only
    assert dataset_info("rover:summer_t265", camera="t265_right").camera == "t265_right"


def test_cli_info_names_the_camera(tmp_path: Path) -> None:
    seq = write_rover(tmp_path / "park", _frames(), TIMES, _gt(), CAL)
    cmd = [sys.executable, "-m", "harness", "dataset", "info", str(seq), "--camera", "t265_left"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "camera:        t265_left (of d435i, picam, t265_left, t265_right; choose with --camera)" in out.stdout
    # the T265's clock runs 2 ms after the total station's last fix at its last frame: 7 positions, 0.60 m
    assert f"ground truth:  {N - 1} poses, 0.60 m (positions only)" in out.stdout
    js = json.loads(subprocess.run([*cmd, "--json"], capture_output=True, text=True, timeout=120).stdout)
    assert js["calibration"]["distortion"] == "equidistant"

