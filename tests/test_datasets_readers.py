"""Every reader on real EuRoC frames or on layouts generated in tmp_path, plus layout detection."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from _datasets_fixtures import (
    H,
    W,
    frame,
    mean_index,
    write_bag,
    write_image_folder,
    write_kitti,
    write_sfu,
    write_tum_mono,
    write_tum_rgbd,
    write_video,
)

from harness.calibration import Calibration, DistortionModel
from harness.catalog.named import open_sequence
from harness.datasets.layouts import detect_format

REPO = Path(__file__).resolve().parents[1]


def test_euroc_real_frames(shared_dir: Path) -> None:
    root = shared_dir / "data" / "euroc_v101_micro"
    assert detect_format(root) == "euroc"
    assert detect_format(root / "mav0") == "euroc"
    seq = open_sequence(root)
    assert len(seq) == 95
    assert seq.timestamps_s[0] == pytest.approx(1403715273.262142976, abs=1e-6)
    assert seq.fps == pytest.approx(20.0, rel=1e-3)
    assert seq.calibration.fx == 458.654 and seq.calibration.distortion == DistortionModel.radtan
    frames = list(seq.head(3))
    assert [f.index for f in frames] == [0, 1, 2]
    assert frames[0].image.shape == (480, 752) and frames[0].image.dtype == np.uint8
    ref = cv2.imread(str(root / "mav0/cam0/data/1403715273262142976.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(frames[0].image, ref)


def test_euroc_ground_truth_is_world_from_camera(shared_dir: Path) -> None:
    """The TUM gt beside mav0 is world-from-body; the reader applies T_BS so poses are world-from-camera."""
    root = shared_dir / "data" / "euroc_v101_micro"
    seq = open_sequence(root)
    gt = seq.ground_truth
    assert gt is not None and len(gt) == 2895
    raw = np.loadtxt(root / "V1_01_easy_gt_openvins.txt", comments="#")
    from scipy.spatial.transform import Rotation

    T_wb = np.eye(4)
    T_wb[:3, :3] = Rotation.from_quat(raw[0, 4:8]).as_matrix()
    T_wb[:3, 3] = raw[0, 1:4]
    T_wc = T_wb @ seq.calibration.T_body_cam_matrix
    assert np.allclose(gt.matrices()[0], T_wc, atol=1e-9)
    assert not np.allclose(gt.positions[0], raw[0, 1:4], atol=1e-3)  # the 6 cm lever arm was applied


def test_euroc_state_groundtruth_csv(shared_dir: Path, tmp_path: Path) -> None:
    src = shared_dir / "data" / "euroc_v101_micro" / "mav0"
    mav0 = tmp_path / "seq" / "mav0"
    (mav0 / "cam0").mkdir(parents=True)
    shutil.copy(src / "cam0" / "sensor.yaml", mav0 / "cam0")
    shutil.copy(src / "cam0" / "data.csv", mav0 / "cam0")
    (mav0 / "cam0" / "data").symlink_to(src / "cam0" / "data")
    (mav0 / "state_groundtruth_estimate0").mkdir()
    (mav0 / "state_groundtruth_estimate0" / "data.csv").write_text(
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n"
        "1403715273262142976,1.0,2.0,3.0,1.0,0.0,0.0,0.0,0,0,0,0,0,0,0,0,0\n"
        "1403715273312143104,1.1,2.0,3.0,1.0,0.0,0.0,0.0,0,0,0,0,0,0,0,0,0\n"
    )
    seq = open_sequence(tmp_path / "seq")
    T_bs = seq.calibration.T_body_cam_matrix
    assert len(seq.ground_truth) == 2
    assert np.allclose(seq.ground_truth.positions[0], np.array([1.0, 2.0, 3.0]) + T_bs[:3, 3])
    assert np.allclose(seq.ground_truth.matrices()[0][:3, :3], T_bs[:3, :3])


@pytest.mark.parametrize("fourcc,ext", [("mp4v", ".mp4"), ("MJPG", ".avi")])
def test_video_container_times(tmp_path: Path, fourcc: str, ext: str) -> None:
    path = write_video(tmp_path / f"v{ext}", n=12, fps=7.5, fourcc=fourcc)
    assert detect_format(path) == "video"
    seq = open_sequence(path)
    assert len(seq) == 12
    assert np.allclose(seq.timestamps_s, np.arange(12) / 7.5, atol=1e-3)
    assert seq.calibration.placeholder and not seq.calibration.user_supplied  # a guess, not a template
    assert (seq.calibration.width, seq.calibration.height) == (W, H)
    picked = [(f.index, mean_index(f.image)) for f in seq.skip(3).head(4)]
    assert picked == [(3, 3), (4, 4), (5, 5), (6, 6)]
    assert [mean_index(f.image) for f in seq.resample(2.5)] == [0, 3, 6, 9]


def test_video_fps_override_and_calibration(tmp_path: Path) -> None:
    path = write_video(tmp_path / "v.mp4", n=5)
    cal = Calibration(name="mine", width=W, height=H, fx=50, fy=50, cx=31.5, cy=23.5, fps=25)
    seq = open_sequence(path, fps=10.0, calibration=cal)
    assert np.allclose(seq.timestamps_s, [0, 0.1, 0.2, 0.3, 0.4])
    assert seq.calibration.name == "mine" and not seq.calibration.user_supplied


def test_image_folder_ns_names(tmp_path: Path) -> None:
    t = write_image_folder(tmp_path / "imgs", n=4, names="ns")
    seq = open_sequence(tmp_path / "imgs")
    assert np.allclose(seq.timestamps_s, t, atol=1e-6)
    assert [mean_index(f.image) for f in seq] == [0, 1, 2, 3]


def test_image_folder_times_file_and_fps(tmp_path: Path) -> None:
    write_image_folder(tmp_path / "a", n=3)
    (tmp_path / "a" / "times.txt").write_text("0 1.0 5.0\n1 1.5 5.0\n2 2.0 5.0\n")  # DSO style: id t exposure
    assert np.allclose(open_sequence(tmp_path / "a").timestamps_s, [1.0, 1.5, 2.0])
    write_image_folder(tmp_path / "b", n=3)
    custom = tmp_path / "my_times.txt"
    custom.write_text("10.0\n10.1\n10.2\n")
    assert np.allclose(open_sequence(tmp_path / "b", times=custom).timestamps_s, [10.0, 10.1, 10.2])
    assert np.allclose(open_sequence(tmp_path / "b", fps=4).timestamps_s, [0, 0.25, 0.5])


def test_kitti(tmp_path: Path) -> None:
    seq_dir = write_kitti(tmp_path)
    assert detect_format(seq_dir) == "kitti"
    seq = open_sequence(seq_dir)
    assert len(seq) == 5 and np.allclose(seq.timestamps_s, 0.103 * np.arange(5))
    cal = seq.calibration
    assert (cal.fx, cal.cx, cal.cy, cal.width, cal.height) == (70.70912, 31.01887, 23.31104, W, H)
    assert np.allclose(seq.ground_truth.positions[-1], [0.4, 0.0, 2.0])
    assert [mean_index(f.image) for f in seq] == list(range(5))


@pytest.mark.parametrize("zipped", [True, False])
def test_tum_mono(tmp_path: Path, zipped: bool) -> None:
    root = write_tum_mono(tmp_path / "sequence_01", n=5, zipped=zipped)
    assert detect_format(root) == "tum_mono"
    seq = open_sequence(root)
    assert len(seq) == 5 and np.allclose(seq.timestamps_s, 1.5 + 0.02 * np.arange(5))
    cal = seq.calibration
    assert cal.distortion == DistortionModel.fov and cal.fx == pytest.approx(0.535719 * W)
    assert set(seq.extras) == {"camera_txt", "pcalib", "vignette", "times", "exposure_times"}
    imgs = [f.image for f in seq]
    assert [mean_index(i) for i in imgs] == list(range(5)) and imgs[0].shape == (H, W)


def test_tum_rgbd(tmp_path: Path) -> None:
    root = write_tum_rgbd(tmp_path / "rgbd_dataset_freiburg1_xyz", n=3)
    assert detect_format(root) == "tum_rgbd"
    seq = open_sequence(root)
    assert seq.calibration.name == "TUM RGB-D fr1"  # the shipped public calibration, chosen by folder name
    assert len(seq.ground_truth) == 3 and seq.timestamps_s[0] == pytest.approx(1305031102.175304)
    assert next(iter(seq)).image.shape == (480, 640, 3)


def test_sfu(tmp_path: Path) -> None:
    root = write_sfu(tmp_path / "dry-a", n=6)
    assert detect_format(root) == "sfu"
    seq = open_sequence(root)
    assert len(seq) == 6 and seq.fps == pytest.approx(30.0, rel=1e-3)
    assert seq.gps is not None and len(seq.gps) == 4
    assert seq.gps.latitude_deg[1] == pytest.approx(49.271) and seq.gps.timestamps_s[0] == pytest.approx(1.4e9)
    assert np.all(np.isnan(seq.gps.horizontal_accuracy_m))
    assert open_sequence(root / "camera_stereo_left", format="sfu").gps is not None  # GPS found in the parent


@pytest.mark.parametrize("ros2", [False, True])
@pytest.mark.parametrize("compressed", [False, True])
def test_rosbag(tmp_path: Path, ros2: bool, compressed: bool) -> None:
    path = write_bag(tmp_path / ("bag" if ros2 else "x.bag"), ros2=ros2, n=6, compressed=compressed)
    assert detect_format(path) == "rosbag"
    seq = open_sequence(path)
    # header stamps (t0 + i*50 ms + 1 us), not the record times (+5 ms)
    assert np.allclose(seq.timestamps_s - 1.7e9, 0.05 * np.arange(6) + 1e-6, atol=1e-7)
    imgs = [f.image for f in seq]
    assert [mean_index(i) for i in imgs] == list(range(6))
    assert np.array_equal(imgs[2], frame(2))  # rgb8 / png decoded to the original BGR
    assert len(seq.gps) == 3 and seq.gps.horizontal_accuracy_m[0] == pytest.approx(2.0)


def test_rosbag_topic_choice(tmp_path: Path) -> None:
    path = write_bag(tmp_path / "x.bag", ros2=False, n=6, extra_topic=True)
    assert len(open_sequence(path)) == 6  # the topic with the most messages
    other = open_sequence(path, topic="/cam1/image_raw")
    assert len(other) == 2 and mean_index(next(iter(other)).image) == 20


def test_detect_order_canonical_wins(tmp_path: Path) -> None:
    from harness.datasets.canonical import CanonicalWriter

    cal = Calibration(width=W, height=H, fx=50, fy=50, cx=31.5, cy=23.5)
    with CanonicalWriter(tmp_path / "c", cal) as w:
        for i in range(3):
            w.write(0.1 * i, frame(i, colour=False))
    assert detect_format(tmp_path / "c") == "canonical"
    assert [mean_index(f.image) for f in open_sequence(tmp_path / "c")] == [0, 1, 2]


def test_video_variable_frame_rate_uses_presentation_times(tmp_path: Path) -> None:
    """The container says 30 fps, but the frames are irregular: timestamps must be the PTS, not i / 30."""
    pytest.importorskip("av")
    from _datasets_fixtures import write_vfr_video

    pts_ms = [0, 40, 60, 200, 210, 500]
    seq = open_sequence(write_vfr_video(tmp_path / "vfr.mkv", pts_ms))
    assert np.allclose(seq.timestamps_s, np.array(pts_ms) / 1000.0, atol=1e-6)
    assert [mean_index(f.image) for f in seq] == list(range(6))
    # grid 0 .1 .2 .3 .4 .5 s -> nearest frames at 0, .06, .2, .21, .5, .5 s
    assert list(seq.resample(10.0).source_indices) == [0, 2, 3, 4, 5]


def test_rosbag_record_times_and_unset_header_stamps(tmp_path: Path) -> None:
    path = write_bag(tmp_path / "x.bag", ros2=False, n=4)
    rec = open_sequence(path, timestamps="record")
    assert np.allclose(rec.timestamps_s - 1.7e9, 0.05 * np.arange(4) + 0.005, atol=1e-7)  # receive times


def test_rosbag_mono8_with_camera_info(tmp_path: Path) -> None:
    from _datasets_fixtures import write_mono8_bag_with_camera_info

    seq = open_sequence(write_mono8_bag_with_camera_info(tmp_path / "euroc_like.bag"))
    cal = seq.calibration
    assert not cal.user_supplied and (cal.fx, cal.fy, cal.cx, cal.cy) == (50.0, 51.0, 31.5, 23.5)
    assert cal.distortion == DistortionModel.radtan and cal.distortion_coeffs == [-0.28, 0.07, 0.0002, 0.00002]
    imgs = [f.image for f in seq]
    assert imgs[0].ndim == 2 and np.array_equal(imgs[1], frame(1, colour=False))
    assert seq.gps is None


def test_kitti_colour_camera(tmp_path: Path) -> None:
    seq_dir = write_kitti(tmp_path)
    (seq_dir / "image_2").mkdir()
    for i in range(5):
        cv2.imwrite(str(seq_dir / "image_2" / f"{i:06d}.png"), frame(i))
    seq = open_sequence(seq_dir, camera="image_2")
    assert next(iter(seq)).image.shape == (H, W, 3) and seq.calibration.name.endswith("image_2")


def test_video_timestamp_pass_is_cached_and_invalidated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    path = write_video(tmp_path / "v.mp4", n=5)
    assert len(open_sequence(path)) == 5
    scans = list((tmp_path / "cache" / "video_scans").glob("*.json"))
    assert len(scans) == 1
    import json

    assert len(json.loads(scans[0].read_text())["pts_ms"]) == 5
    assert np.allclose(open_sequence(path).timestamps_s, np.arange(5) / 25.0)  # served from the cache
    write_video(path, n=7)  # the file changes: size and mtime differ, so it is scanned again
    assert len(open_sequence(path)) == 7
    other = write_video(tmp_path / "w.mp4", n=3)
    open_sequence(other, cache=False)
    assert len(list((tmp_path / "cache" / "video_scans").glob("*.json"))) == 2


def test_folder_of_ros1_bags_is_one_sequence(tmp_path: Path) -> None:
    """Recordings split into several .bag files (as SFU's) are read together, in time order."""
    from _datasets_fixtures import write_mono8_bag_with_camera_info

    folder = tmp_path / "split"
    folder.mkdir()
    write_bag(folder / "part_b.bag", ros2=False, n=3)  # t0 = 1.7e9
    write_mono8_bag_with_camera_info(folder / "part_a.bag", n=2)  # earlier: 1.4e9, other topic
    assert detect_format(folder) == "rosbag"
    seq = open_sequence(folder, topic="/cam0/image_raw")
    assert len(seq) == 5 and np.all(np.diff(seq.timestamps_s) > 0)
    assert [f.image.ndim for f in seq] == [2, 2, 3, 3, 3]
