"""Calibration importers and exporters: every export compared with an exact expected file."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError, ConfigError
from harness.formats.calibration import load_calibration
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.dso_camera import from_dso_camera_txt
from harness.formats.euroc_sensor import from_euroc_sensor_yaml
from harness.formats.kitti_calib import from_kitti_calib
from harness.formats.opencv_calib import from_opencv_yaml
from runners.dso import to_dso_camera
from runners.lsd_slam import to_lsd_cfg
from runners.orbslam2 import to_orbslam2_settings
from runners.orbslam3 import to_orbslam3_settings
from runners.pycolmap import to_colmap
from runners.svo import to_svo_yaml

REPO = Path(__file__).resolve().parents[1]
CALS = REPO / "calibrations"


@pytest.fixture()
def euroc() -> Calibration:
    return read_calibration_yaml(CALS / "euroc_cam0.yaml")


@pytest.fixture()
def kitti() -> Calibration:
    return read_calibration_yaml(CALS / "kitti_00-02.yaml")


def fov_cal() -> Calibration:
    return Calibration(
        name="fov",
        width=640,
        height=480,
        fx=320.0,
        fy=320.0,
        cx=319.5,
        cy=239.5,
        distortion="fov",
        distortion_coeffs=[0.9],
        fps=30.0,
    )


VIEWER = """\
Viewer.KeyFrameSize: 0.05
Viewer.KeyFrameLineWidth: 1.0
Viewer.GraphLineWidth: 0.9
Viewer.PointSize: 2.0
Viewer.CameraSize: 0.08
Viewer.CameraLineWidth: 3.0
Viewer.ViewpointX: 0.0
Viewer.ViewpointY: -0.7
Viewer.ViewpointZ: -1.8
Viewer.ViewpointF: 500.0
"""


# -- importers ------------------------------------------------------------------------------------------------


def test_euroc_sensor_yaml_real(shared_dir: Path) -> None:
    cal = from_euroc_sensor_yaml(shared_dir / "data/euroc_v101_micro/mav0/cam0/sensor.yaml")
    assert (cal.width, cal.height, cal.fx, cal.fy, cal.cx, cal.cy) == (752, 480, 458.654, 457.296, 367.215, 248.375)
    assert cal.distortion == DistortionModel.radtan
    assert cal.distortion_coeffs == [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
    assert cal.fps == 20.0
    T = cal.T_body_cam_matrix
    assert T[0, 3] == pytest.approx(-0.0216401454975) and np.allclose(T[3], [0, 0, 0, 1])
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)
    shipped = read_calibration_yaml(CALS / "euroc_cam0.yaml")
    assert shipped.model_dump(exclude={"name"}) == cal.model_dump(exclude={"name"})


def test_kitti_calib(tmp_path: Path) -> None:
    p = tmp_path / "calib.txt"
    p.write_text(
        "P0: 7.188560e+02 0 6.071928e+02 0 0 7.188560e+02 1.852157e+02 0 0 0 1 0\n"
        "P2: 7.188560e+02 0 6.071928e+02 4.538225e+01 0 7.188560e+02 1.852157e+02 -1.130887e-01 0 0 1 3.779761e-03\n"
    )
    cal = from_kitti_calib(p, 1241, 376)
    shipped = read_calibration_yaml(CALS / "kitti_00-02.yaml")
    assert (cal.fx, cal.fy, cal.cx, cal.cy) == (shipped.fx, shipped.fy, shipped.cx, shipped.cy)
    assert cal.distortion == DistortionModel.none and cal.fps == 10.0
    with pytest.raises(CalibrationError, match="P3"):
        from_kitti_calib(p, 1241, 376, camera="P3")


def test_dso_camera_txt_relative_fov(tmp_path: Path) -> None:
    p = tmp_path / "camera.txt"
    p.write_text("0.535719 0.669567 0.493249 0.500409 0.897966\n1280 1024\ncrop\n640 480\n")
    cal = from_dso_camera_txt(p)
    assert cal.distortion == DistortionModel.fov and cal.distortion_coeffs == [0.897966]
    assert cal.fx == pytest.approx(0.535719 * 1280) and cal.fy == pytest.approx(0.669567 * 1024)
    assert cal.cx == pytest.approx(0.493249 * 1280 - 0.5) and cal.cy == pytest.approx(0.500409 * 1024 - 0.5)
    assert (cal.width, cal.height) == (1280, 1024)


def test_dso_camera_txt_models(tmp_path: Path) -> None:
    p = tmp_path / "camera.txt"
    p.write_text("RadTan 458.654 457.296 367.215 248.375 -0.28 0.07 0.0002 0.00002\n752 480\ncrop\n752 480\n")
    c = from_dso_camera_txt(p)
    assert c.distortion == DistortionModel.radtan and c.cx == 367.215 and len(c.distortion_coeffs) == 4
    p.write_text("458.654 457.296 367.215 248.375 -0.28 0.07 0.0002 0.00002\n752 480\ncrop\n752 480\n")
    assert from_dso_camera_txt(p).distortion == DistortionModel.radtan  # 8 numbers without prefix = RadTan
    p.write_text("EquiDistant 400 400 320 240 0.1 0.01 0.001 0.0001\n640 480\ncrop\n640 480\n")
    assert from_dso_camera_txt(p).distortion == DistortionModel.equidistant
    p.write_text("Pinhole 400 400 320 240 0\n640 480\nnone\n640 480\n")
    assert from_dso_camera_txt(p).distortion == DistortionModel.none
    p.write_text("Weird 1 2 3\n640 480\n")
    with pytest.raises(CalibrationError, match="line 1"):
        from_dso_camera_txt(p)


def test_opencv_and_ros_yaml(tmp_path: Path) -> None:
    cv = tmp_path / "cv.yaml"
    cv.write_text(
        textwrap.dedent("""\
        %YAML:1.0
        image_width: 640
        image_height: 480
        camera_matrix: !!opencv-matrix
           rows: 3
           cols: 3
           dt: d
           data: [ 500., 0., 320.5, 0., 501., 240.5, 0., 0., 1. ]
        distortion_coefficients: !!opencv-matrix
           rows: 1
           cols: 5
           dt: d
           data: [ -0.1, 0.01, 0.001, 0.002, 0. ]
        """)
    )
    c = from_opencv_yaml(cv)
    assert (c.fx, c.fy, c.cx, c.cy) == (500.0, 501.0, 320.5, 240.5)
    assert c.distortion_coeffs == [-0.1, 0.01, 0.001, 0.002]  # zero k3 dropped
    ros = tmp_path / "ros.yaml"
    ros.write_text(
        textwrap.dedent("""\
        image_width: 752
        image_height: 480
        camera_name: cam0
        camera_matrix: {rows: 3, cols: 3, data: [458.0, 0, 367.0, 0, 457.0, 248.0, 0, 0, 1]}
        distortion_model: equidistant
        distortion_coefficients: {rows: 1, cols: 4, data: [0.1, 0.01, 0.001, 0.0001]}
        """)
    )
    r = from_opencv_yaml(ros)
    assert r.distortion == DistortionModel.equidistant and r.width == 752
    assert load_calibration(ros).model_dump() == r.model_dump()  # content sniffing
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera_matrix: [1, 2, 3]\nimage_width: 10\nimage_height: 10\n")
    with pytest.raises(CalibrationError, match="camera_matrix"):
        from_opencv_yaml(bad)


def test_schema_refuses_unknown_keys_and_bad_coeffs(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("width: 10\nheight: 10\nfx: 1\nfy: 1\ncx: 5\ncy: 5\nfocal: 3\n")
    with pytest.raises(CalibrationError, match="focal"):
        read_calibration_yaml(p)
    p.write_text("width: 10\nheight: 10\nfx: 1\nfy: 1\ncx: 5\ncy: 5\ndistortion: radtan\ndistortion_coeffs: [1, 2]\n")
    with pytest.raises(CalibrationError, match="4 or 5"):
        read_calibration_yaml(p)


def test_shipped_calibrations_load() -> None:
    files = sorted(CALS.glob("*.yaml"))
    names = {f.stem for f in files}
    assert {
        "euroc_cam0",
        "kitti_00-02",
        "kitti_03",
        "kitti_04-12",
        "tum_rgbd_fr1",
        "tum_rgbd_fr2",
        "tum_rgbd_fr3",
        "sfu",
        "hillwood_ar",
        "hillwood_bebop",
        "bebop_indoor",
        "unreal",
    } <= names
    table1 = {
        "sfu": (752, 480, 30),
        "hillwood_ar": (320, 240, 15),
        "hillwood_bebop": (1920, 1080, 30),
        "bebop_indoor": (1920, 1080, 30),
        "unreal": (640, 480, 30),
    }
    for f in files:
        cal = read_calibration_yaml(f)
        if f.stem in table1:
            assert cal.user_supplied and (cal.width, cal.height, cal.fps) == table1[f.stem]
        else:
            assert not cal.user_supplied


# -- exporters (exact files) ----------------------------------------------------------------------------------


def test_orbslam2_settings_exact(euroc: Calibration) -> None:
    expected = (
        "%YAML:1.0\n# EuRoC cam0: 752x480 (generated by harness)\n\n"
        "Camera.fx: 458.654\nCamera.fy: 457.296\nCamera.cx: 367.215\nCamera.cy: 248.375\n\n"
        "Camera.k1: -0.28340811\nCamera.k2: 0.07395907\nCamera.p1: 0.00019359\nCamera.p2: 1.76187114e-05\n\n"
        "Camera.fps: 20.0\nCamera.RGB: 0\n\n"
        "ORBextractor.nFeatures: 3000\nORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 8\n"
        "ORBextractor.iniThFAST: 20\nORBextractor.minThFAST: 7\n\n" + VIEWER
    )
    assert to_orbslam2_settings(euroc, {"nFeatures": 3000}) == expected


def test_orbslam2_k3_and_refusals() -> None:
    fr1 = read_calibration_yaml(CALS / "tum_rgbd_fr1.yaml")
    text = to_orbslam2_settings(fr1)
    assert "Camera.p2: 0.002628\nCamera.k3: 1.163314\n\nCamera.fps: 30.0\n" in text
    with pytest.raises(CalibrationError, match="radial-tangential"):
        to_orbslam2_settings(fov_cal())
    with pytest.raises(ConfigError, match="nFeaturez"):
        to_orbslam2_settings(fr1, {"nFeaturez": 10})
    with pytest.raises(CalibrationError, match="fps"):
        to_orbslam2_settings(fr1.model_copy(update={"fps": None}))


def test_orbslam3_settings_exact(kitti: Calibration) -> None:
    expected = (
        "%YAML:1.0\n# KITTI 00-02 cam0: 1241x376 (generated by harness)\n\n"
        'File.version: "1.0"\n\nCamera.type: "PinHole"\n\n'
        "Camera1.fx: 718.856\nCamera1.fy: 718.856\nCamera1.cx: 607.1928\nCamera1.cy: 185.2157\n\n"
        "Camera1.k1: 0.0\nCamera1.k2: 0.0\nCamera1.p1: 0.0\nCamera1.p2: 0.0\n\n"
        "Camera.width: 1241\nCamera.height: 376\nCamera.newWidth: 620\nCamera.newHeight: 188\n\n"
        "Camera.fps: 10\nCamera.RGB: 1\n\n"
        "ORBextractor.nFeatures: 2000\nORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 8\n"
        "ORBextractor.iniThFAST: 20\nORBextractor.minThFAST: 7\n\n" + VIEWER
    )
    assert to_orbslam3_settings(kitti, {"nFeatures": 2000, "rgb": True}, new_size=(620, 188)) == expected


def test_orbslam3_fisheye() -> None:
    cal = Calibration(
        name="fish",
        width=640,
        height=480,
        fx=300,
        fy=300,
        cx=320,
        cy=240,
        distortion="equidistant",
        distortion_coeffs=[0.1, 0.01, 0.001, 0.0001],
        fps=30,
    )
    text = to_orbslam3_settings(cal)
    assert 'Camera.type: "KannalaBrandt8"' in text
    assert "Camera1.k1: 0.1\nCamera1.k2: 0.01\nCamera1.k3: 0.001\nCamera1.k4: 0.0001\n" in text


def test_orbslam3_settings_load_in_pyorbslam3(euroc: Calibration, tmp_path: Path) -> None:
    """The real ORB-SLAM3 settings parser accepts our file (run in a child: a C++ abort must not kill pytest)."""
    pytest.importorskip("pyorbslam3")
    (tmp_path / "s.yaml").write_text(to_orbslam3_settings(euroc, {"nFeatures": 1234}))
    leaves = ["0 1 " + " ".join([b] * 32) + " 1.0" for b in ("0", "255")]
    (tmp_path / "voc.txt").write_text("\n".join(["2 1 0 0", *leaves]))  # smallest valid DBoW2 text vocabulary
    code = (
        "from pyorbslam3 import Slam, Sensor; import numpy as np;"
        "s = Slam('voc.txt', 's.yaml', Sensor.MONOCULAR, use_viewer=False);"
        "r = s.track_monocular(np.zeros((480, 752), np.uint8), 0.0); print('STATE', r.state); s.shutdown()"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    log = out.stdout + out.stderr
    assert out.returncode == 0, log
    assert "Features per image: 1234" in log
    assert "Camera 1 parameters (Pinhole): [ 458.654 457.296 367.215 248.375 ]" in log
    assert "STATE" in log


def test_dso_camera_exact(euroc: Calibration, kitti: Calibration) -> None:
    assert to_dso_camera(euroc) == (
        "RadTan 458.654 457.296 367.215 248.375 -0.28340811 0.07395907 0.00019359 1.76187114e-05\n"
        "752 480\ncrop\n752 480\n"
    )
    assert to_dso_camera(kitti) == "Pinhole 718.856 718.856 607.1928 185.2157 0\n1241 376\nnone\n1241 376\n"
    assert to_dso_camera(fov_cal(), out_size=(640, 480)) == "FOV 320.0 320.0 319.5 239.5 0.9\n640 480\ncrop\n640 480\n"
    with pytest.raises(CalibrationError, match="k3"):
        to_dso_camera(read_calibration_yaml(CALS / "tum_rgbd_fr1.yaml"))


def test_dso_round_trip(euroc: Calibration, tmp_path: Path) -> None:
    p = tmp_path / "camera.txt"
    p.write_text(to_dso_camera(euroc))
    back = from_dso_camera_txt(p)
    assert (back.fx, back.fy, back.cx, back.cy, back.distortion_coeffs) == (
        euroc.fx,
        euroc.fy,
        euroc.cx,
        euroc.cy,
        euroc.distortion_coeffs,
    )


def test_lsd_cfg_exact(euroc: Calibration) -> None:
    assert to_lsd_cfg(euroc) == (
        "458.654 457.296 367.215 248.375 -0.28340811 0.07395907 0.00019359 1.76187114e-05\n752 480\ncrop\n752 480\n"
    )
    # FOV: relative intrinsics (fx/w, fy/h, (cx+0.5)/w, (cy+0.5)/h) and omega; 640x480 is a multiple of 16
    assert to_lsd_cfg(fov_cal()) == "0.5 0.6666666666666666 0.5 0.5 0.9\n640 480\ncrop\n640 480\n"
    pin = Calibration(width=1241, height=376, fx=718.856, fy=718.856, cx=620.0, cy=188.0)
    assert to_lsd_cfg(pin).splitlines()[1:] == ["1241 376", "crop", "1232 368"]  # rounded down to multiples of 16
    with pytest.raises(CalibrationError, match="multiple of 16"):
        to_lsd_cfg(pin, out_size=(1241, 376))


def test_svo_yaml_exact(euroc: Calibration) -> None:
    assert to_svo_yaml(euroc) == (
        "cam_model: Pinhole\ncam_width: 752\ncam_height: 480\ncam_fx: 458.654\ncam_fy: 457.296\n"
        "cam_cx: 367.215\ncam_cy: 248.375\ncam_d0: -0.28340811\ncam_d1: 0.07395907\ncam_d2: 0.00019359\n"
        "cam_d3: 1.76187114e-05\n"
    )
    assert to_svo_yaml(fov_cal()) == (
        "cam_model: ATAN\ncam_width: 640\ncam_height: 480\ncam_fx: 0.5\ncam_fy: 0.6666666666666666\n"
        "cam_cx: 0.5\ncam_cy: 0.5\ncam_d0: 0.9\n"
    )


def test_colmap_exact(euroc: Calibration, kitti: Calibration) -> None:
    assert to_colmap(euroc) == (
        "OPENCV",
        [458.654, 457.296, 367.715, 248.875, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
    )
    assert to_colmap(kitti) == ("PINHOLE", [718.856, 718.856, 607.6928, 185.7157])
    fr1 = read_calibration_yaml(CALS / "tum_rgbd_fr1.yaml")
    model, params = to_colmap(fr1)
    assert model == "FULL_OPENCV" and params[8:] == [1.163314, 0.0, 0.0, 0.0]
    assert to_colmap(fov_cal()) == ("FOV", [320.0, 320.0, 320.0, 240.0, 0.9])


def test_colmap_models_accepted_by_pycolmap(euroc: Calibration) -> None:
    pycolmap = pytest.importorskip("pycolmap")
    fish = Calibration(
        width=640,
        height=480,
        fx=300,
        fy=300,
        cx=320,
        cy=240,
        distortion="equidistant",
        distortion_coeffs=[0.1, 0.01, 0.001, 0.0001],
    )
    for cal in (
        euroc,
        read_calibration_yaml(CALS / "tum_rgbd_fr1.yaml"),
        fov_cal(),
        fish,
        read_calibration_yaml(CALS / "kitti_04-12.yaml"),
    ):
        model, params = to_colmap(cal)
        cam = pycolmap.Camera(model=model, width=cal.width, height=cal.height, params=params)
        assert cam.model.name == model
        assert cam.verify_params()
        # COLMAP's principal point is ours + 0.5 (pixel-corner origin)
        assert cam.principal_point_x == pytest.approx(cal.cx + 0.5)
