"""Calibration readers on the OpenCV/ROS/EuRoC YAML files found in the wild, and their errors on malformed files
(a CalibrationError naming the file, the field and what was expected)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from harness.calibration import DistortionModel
from harness.errors import CalibrationError
from harness.formats.calibration import load_calibration
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.euroc_sensor import from_euroc_sensor_yaml
from harness.formats.opencv_calib import from_opencv_yaml
from harness.formats.opencv_yaml import load_yaml_tolerant

# as OpenCV's camera_calibration tutorial program writes it (saveCameraParams)
OPENCV_SAMPLE = """\
%YAML:1.0
---
calibration_time: "Tue 12 May 2026 10:00:00 AM UTC"
nr_of_frames: 25
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5000000372529030e-02
# flags: +fix_principal_point
flags: 4
fisheye_model: {fisheye}
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.0001e+02, 0., 3.195e+02, 0., 5.0002e+02, 2.395e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: {n}
   cols: 1
   dt: d
   data: [ {coeffs} ]
avg_reprojection_error: 3.1e-01
"""


def test_opencv_calibration_sample_pinhole_and_fisheye(tmp_path: Path) -> None:
    p = tmp_path / "out_camera_data.yml"
    p.write_text(OPENCV_SAMPLE.format(fisheye=0, n=5, coeffs="-2.8e-01, 7.3e-02, 1.9e-04, 1.7e-05, 1.0e-03"))
    c = load_calibration(p)
    assert (c.width, c.height, c.fx, c.fy, c.cx, c.cy) == (640, 480, 500.01, 500.02, 319.5, 239.5)
    assert c.distortion == DistortionModel.radtan and c.distortion_coeffs == [-0.28, 0.073, 1.9e-04, 1.7e-05, 1e-3]
    p.write_text(OPENCV_SAMPLE.format(fisheye=1, n=4, coeffs="0.1, 0.01, 0.001, 0.0001"))
    f = from_opencv_yaml(p)
    assert f.distortion == DistortionModel.equidistant and f.distortion_coeffs == [0.1, 0.01, 0.001, 0.0001]


def test_opencv_matrix_keeps_the_numbers_as_written(tmp_path: Path) -> None:
    """``dt: f`` (float32 in OpenCV) matrices, as in ORB-SLAM3 settings, are read at the precision written."""
    p = tmp_path / "settings.yaml"
    p.write_text(textwrap.dedent("""\
        %YAML:1.0
        File.version: "1.0"
        Camera1.fx: 458.654
        Tbc: !!opencv-matrix
           rows: 4
           cols: 4
           dt: f
           data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                 0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
                -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
                 0.0, 0.0, 0.0, 1.0]
        """))
    data = load_yaml_tolerant(p)
    assert data["File.version"] == "1.0" and data["Camera1.fx"] == 458.654
    assert data["Tbc"]["dt"] == "f" and data["Tbc"]["data"][0] == 0.0148655429818


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("image_width: 640\n\timage_height: 480\n", r"bad\.yaml: not valid YAML at line 2, column 1: found character"),
        ("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   data: [ 1, 2, 3\n",
         r"bad\.yaml: not valid YAML at line 5, column 1: expected ',' or ']'"),
        ("camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\nimage_width: wide\nimage_height: 480\n",
         r"bad\.yaml: field 'image_width/image_height': not numeric \(expected positive integers\)"),
        ("camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\nimage_width: 640\nimage_height: 480\n"
         "distortion_coefficients: [a, b, c, d]\n", r"field 'distortion_coefficients': not numeric"),
        ("camera_matrix: {rows: 3, cols: 3, data: [500, 0, 320]}\nimage_width: 640\nimage_height: 480\n",
         r"field 'camera_matrix': has 3 values \(expected 3x3 = 9 numbers\)"),
        ("", r"bad\.yaml: expected a mapping"),
    ],
)
def test_malformed_opencv_yaml(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(CalibrationError, match=match):
        from_opencv_yaml(p)


def test_not_text_and_directories(tmp_path: Path) -> None:
    png = tmp_path / "calib.yaml"
    png.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    for read in (from_opencv_yaml, from_euroc_sensor_yaml, read_calibration_yaml):
        with pytest.raises(CalibrationError, match=r"calib\.yaml: not UTF-8 text \(byte 0x89 at offset 0\) \(expected a YAML calibration"):
            read(png)
    with pytest.raises(CalibrationError, match="is a directory"):
        read_calibration_yaml(tmp_path)


def test_euroc_sensor_yaml_errors(tmp_path: Path) -> None:
    base = ("%YAML:1.0\nsensor_type: camera\nrate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
            "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 0.00002]\n")
    p = tmp_path / "sensor.yaml"
    p.write_text(base + "intrinsics: [458.654, 457.296, 367.215, 248.375]\n")
    c = from_euroc_sensor_yaml(p)
    assert (c.width, c.height, c.fx, c.distortion_coeffs) == (752, 480, 458.654, [-0.28, 0.07, 0.0002, 0.00002])
    p.write_text(base + "intrinsics: [458.654, fv, 367.215, 248.375]\n")
    with pytest.raises(CalibrationError, match=r"sensor\.yaml: field 'intrinsics': not numeric \(expected \[fu, fv"):
        from_euroc_sensor_yaml(p)
    p.write_text(base + "intrinsics: [458.654, 367.215, 248.375]\n")
    with pytest.raises(CalibrationError, match=r"field 'intrinsics': has 3 values \(expected \[fu, fv, cu, cv\]\)"):
        from_euroc_sensor_yaml(p)
