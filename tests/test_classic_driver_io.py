"""docker/common/harness_driver.h, the I/O every classic driver shares, compiled for real with each system's -std
and -march and run on a canonical sequence; its output must satisfy the driver contract readers in harness/run/contract.py.

(The drivers themselves link ORB-SLAM2 / DSO / LSD-SLAM / SVO, whose sources cannot be downloaded here: they are
compiled only inside the images, by `harness build --system S --source PATH`.)"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.calibration import Calibration
from harness.datasets.canonical import CanonicalWriter
from harness.images.build import DOCKER_DIR
from harness.run.contract import FrameState, collect_driver_output
from harness.run.systems import get_runner
from runners._classic import ClassicRunner

GXX = shutil.which("g++")
pytestmark = pytest.mark.skipif(GXX is None, reason="no C++ compiler (g++) on this machine")


@pytest.fixture(scope="module")
def canonical(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("drv") / "seq"
    cal = Calibration(width=32, height=24, fx=30.0, fy=30.0, cx=15.5, cy=11.5, fps=10.0)
    with CanonicalWriter(d, cal) as w:
        for i in range(8):
            w.write(100.0 + 0.1 * i, np.full((24, 32), i, np.uint8))
    return d


@pytest.mark.parametrize("flags", [["-std=c++11", "-march=native"], ["-std=c++0x", "-msse3", "-msse4.1"]])
def test_driver_io_compiles_and_meets_the_contract(flags: list[str], canonical: Path, tmp_path: Path) -> None:
    exe = tmp_path / "selftest"
    cmd = [GXX, *flags, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{DOCKER_DIR / 'common'}",
           str(DOCKER_DIR / "common" / "selftest.cpp"), "-o", str(exe)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.run([str(exe), f"input={canonical}", f"out={out}", "angle=0.25"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    result = collect_driver_output(out)
    frames = result.frames
    assert [f.index for f in frames] == list(range(8))
    assert np.allclose([f.timestamp_s for f in frames], 100.0 + 0.1 * np.arange(8))
    assert [f.state for f in frames[:3]] == [FrameState.not_initialised, FrameState.not_initialised, FrameState.ok]
    assert frames[5].pose_world_from_cam is None and frames[5].state is FrameState.not_initialised
    # a map reset (frame 5 not initialised after being tracked) starts segment 1 at the next tracked frame
    assert [f.segment for f in frames] == [0, 0, 0, 0, 0, 0, 1, 1]
    # the written world-from-camera pose is the inverse of the Tcw the selftest fed in
    for f in frames:
        if f.pose_world_from_cam is None:
            continue
        a = 0.25 * f.index
        tcw = np.eye(4)
        tcw[:3, :3] = Rotation.from_rotvec([0, a, 0]).as_matrix()
        tcw[:3, 3] = [0.1 * f.index, -0.2, 1.5]
        assert np.allclose(f.pose_world_from_cam, np.linalg.inv(tcw), atol=1e-6)
        assert f.n_tracked_points == 10 * f.index and f.process_ms == 1.5
    assert result.keyframes is not None and list(np.round(result.keyframes.timestamps_s, 3)) == [100.2, 100.4, 100.6]
    assert result.points.shape == (5, 3)  # the NaN point was dropped
    assert np.allclose(result.points[:, 1], 2 * result.points[:, 0]) and result.colours[4].tolist() == [200, 7, 255]


def test_driver_rejects_bad_arguments(canonical: Path, tmp_path: Path) -> None:
    exe = tmp_path / "selftest"
    subprocess.run([GXX, "-std=c++11", f"-I{DOCKER_DIR / 'common'}", str(DOCKER_DIR / "common" / "selftest.cpp"),
                    "-o", str(exe)], check=True)  # fmt: skip
    bad = subprocess.run([str(exe), f"input={canonical}", f"out={tmp_path}", "angel=1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown argument angel" in bad.stderr
    missing = subprocess.run([str(exe), f"out={tmp_path}"], capture_output=True, text=True)
    assert missing.returncode == 2 and "missing required argument input" in missing.stderr
    (tmp_path / "short").mkdir()
    shutil.copytree(canonical / "images", tmp_path / "short" / "images")
    (tmp_path / "short" / "times.txt").write_text("1.0\n2.0\n")
    short = subprocess.run([str(exe), f"input={tmp_path / 'short'}", f"out={tmp_path}"], capture_output=True, text=True)
    assert short.returncode == 2 and "8 images but 2 timestamps" in short.stderr


@pytest.mark.parametrize("system", ["orbslam2", "dso", "lsd_slam", "svo"])
def test_local_backend_needs_the_driver_on_path(system: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    runner = get_runner(system)
    assert isinstance(runner, ClassicRunner)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert "not on PATH" in runner.unavailable_reason("local")
    fake = tmp_path / runner.driver
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    assert runner.unavailable_reason("local") is None
