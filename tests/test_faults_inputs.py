"""Fault matrix, values read: each bad value is refused in one line that names the file and the field (or the
option, or the environment variable) before any system starts; a full disk is named ENOSPC; a SIGKILL while the
appearance statistics are computed leaves no temporary folder in the cache after the next use; a table cut short
in its last line is an error naming the file and the line, never a shorter table."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.errors import CalibrationError, HarnessError
from harness.formats.euroc_sensor import from_euroc_sensor_yaml
from tests._orphans import session_processes, session_token
from tests._run_fixtures import write_tiny_sequence
from tests._run_seq import clean_sequence
from tests.test_run_safety import cli, one_line_error

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=20, width=160, height=120)


def _with_calibration(tiny: Path, tmp_path: Path, edit: str) -> Path:
    """A copy of the tiny dataset whose calibration.yaml has ``edit`` applied (a text substitution 'old=>new')."""
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    old, new = edit.split("=>")
    text = (data / "calibration.yaml").read_text()
    assert old in text
    (data / "calibration.yaml").write_text(text.replace(old, new))
    return data


RIGID_NOT = "user_supplied: false=>user_supplied: false\nT_body_cam: [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"


@pytest.mark.parametrize(("edit", "field", "words"), [
    ("fx: 50.0=>fx: .inf", "fx", "finite number"),
    ("fy: 50.0=>fy: .nan", "fy", "finite number"),
    ("distortion: none\ndistortion_coeffs: []=>distortion: radtan\ndistortion_coeffs: [.nan, 0, 0, 0]",
     "distortion_coeffs.0", "finite number"),
    ("fy: 50.0=>fy: 50.0\nfy: 60.0", "fy", "given twice"),
    (RIGID_NOT, "T_body_cam", "not a rigid transform"),
], ids=["fx_inf", "fy_nan", "distortion_nan", "duplicate_key", "T_not_rigid"])  # fmt: skip
def test_bad_calibration_is_exit_2_before_the_system_starts(tiny: Path, tmp_path: Path, capsys, monkeypatch,
                                                            edit: str, field: str, words: str) -> None:
    """A calibration with a non-finite number, a key given twice or a body-from-camera transform that is not rigid:
    `harness run` of ORB-SLAM3 ends with exit 2 and one line naming the file and the field; no run folder, no row,
    no system process (never a `crashed` run that --retry-failed would retry)."""
    data = _with_calibration(tiny, tmp_path, edit)
    out = tmp_path / "out"
    code, _, err = cli(["run", "-s", "orbslam3", "-d", str(data), "--out", str(out), "--no-appearance"], capsys,
                       monkeypatch)  # fmt: skip
    line = one_line_error(err)
    assert code == 2 and str(data / "calibration.yaml") in line and f"field '{field}'" in line and words in line
    assert not list(out.glob("orbslam3/*/*")) and not list(out.glob("orbslam3/*/.*"))
    assert not [c for c in session_processes(session_token()).values() if "orbslam3_child" in c]


def test_euroc_T_BS_must_be_rigid(tmp_path: Path) -> None:
    """EuRoC's sensor.yaml T_BS with a scaled rotation is refused, not replaced by the nearest rotation."""
    sensor = {"sensor_type": "camera", "rate_hz": 20, "resolution": [752, 480], "camera_model": "pinhole",
              "intrinsics": [458.654, 457.296, 367.215, 248.375], "distortion_model": "radial-tangential",
              "distortion_coefficients": [-0.28, 0.07, 0.0002, 1.8e-05],
              "T_BS": {"cols": 4, "rows": 4, "data": [1.1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}}  # fmt: skip
    path = tmp_path / "sensor.yaml"
    path.write_text(yaml.safe_dump(sensor))
    with pytest.raises(CalibrationError, match="not a rigid transform") as info:
        from_euroc_sensor_yaml(path)
    assert info.value.field == "T_BS" and str(path) in str(info.value)
    sensor["T_BS"]["data"][0] = 1.0
    path.write_text(yaml.safe_dump(sensor))
    assert from_euroc_sensor_yaml(path).T_body_cam is not None


def test_duplicate_key_in_an_experiment(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(f"name: dup\nsystems: [orbslam3]\ndatasets: [{tiny}]\nrepeats: 1\nrepeats: 3\n")
    code, _, err = cli(["sweep", str(exp), "--out", str(tmp_path / "sweep")], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and str(exp) in line and "field 'repeats'" in line and "given twice" in line


def test_a_grid_value_listed_twice_names_its_key(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump({"name": "grid", "systems": ["orbslam3"], "datasets": [str(tiny)],
                                   "grid": {"n_features": [1000, 2000, 1000]}}))  # fmt: skip
    code, _, err = cli(["sweep", str(exp), "--out", str(tmp_path / "sweep")], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and "field 'grid.n_features'" in line and "1000 twice" in line and "datasets" not in line


@pytest.mark.parametrize("option", ["--t-offset", "--t-max-diff", "--delta"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_option_blames_the_option(tmp_path: Path, capsys, monkeypatch, option: str, value: str) -> None:
    traj = tmp_path / "t.tum"
    traj.write_text("".join(f"{i}.0 {i} 0 0 0 0 0 1\n" for i in range(10)))
    code, _, err = cli(["eval", "traj", str(traj), str(traj), option, value], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and f"field '{option}'" in line and "finite" in line and str(traj) not in line


@pytest.mark.parametrize("variable", ["HARNESS_DATA", "HARNESS_CACHE", "HARNESS_RUNS"])
def test_folder_variable_naming_a_file(tmp_path: Path, capsys, monkeypatch, variable: str) -> None:
    a_file = tmp_path / "not-a-folder"
    a_file.write_text("x")
    monkeypatch.setenv(variable, str(a_file))
    code, _, err = cli(["run", "-s", "orbslam3", "-d", "euroc"], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and variable in line and str(a_file) in line and "not a folder" in line


def test_unreadable_video_is_one_line_without_ffmpeg_noise(tmp_path: Path) -> None:
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 64)  # a header, then no movie
    proc = subprocess.run([sys.executable, "-m", "harness", "run", "-s", "orbslam3", "-d", str(video), "--out",
                           str(tmp_path / "out"), "--no-appearance"], cwd=REPO, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert str(video) in lines[0] and "video cannot be opened" in lines[0]


@pytest.fixture
def small_tmpfs(tmp_path: Path) -> Path:
    """A real 2 MiB file system (tmpfs), mounted for the test; skips when this process may not mount."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)], capture_output=True,
                          text=True)  # fmt: skip
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here to fill a real disk: {proc.stderr.strip()}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_full_disk_while_writing_the_prepared_input(harness_cache: Path, small_tmpfs: Path, capsys,
                                                    monkeypatch) -> None:
    """A run whose output root fills up while the resized input frames are written: exit 2, one line naming the
    file and ENOSPC, and the unfinished run folder removed."""
    seq = clean_sequence(harness_cache)
    out = small_tmpfs / "out"
    code, _, err = cli(["run", "-s", "orbslam3", "-d", str(seq), "--set", "input.resize=[320,240]",
                        "--no-appearance", "--out", str(out)], capsys, monkeypatch)  # fmt: skip
    line = one_line_error(err)
    assert code == 2 and "No space left on device (ENOSPC)" in line and ".png" in line
    assert not list(out.glob("orbslam3/*/.*.partial")) and not list(out.glob("orbslam3/*/*"))


def test_sigkill_while_computing_appearance_leaves_no_temporary(harness_cache: Path, tmp_path: Path) -> None:
    """SIGKILL of `harness run` while it computes the appearance statistics leaves a temporary folder in the
    appearance cache; the next computation of that entry removes it and the cache holds only complete entries."""
    from harness.appearance import AppearanceSettings, cached_statistics
    from harness.catalog.named import open_sequence

    seq_dir = clean_sequence(harness_cache)
    cache = tmp_path / "cache"
    env = {**__import__("os").environ, "HARNESS_CACHE": str(cache)}
    proc = subprocess.Popen([sys.executable, "-m", "harness", "run", "-s", "orbslam3", "-d", str(seq_dir),
                             "--out", str(tmp_path / "out")], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not [p for p in (cache / "appearance").glob(".*") if p.is_dir()]:
            assert time.monotonic() < deadline and proc.poll() is None, "the appearance stage was not reached"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        proc.kill()
        proc.wait()
    (stale,) = [p for p in (cache / "appearance").glob(".*") if p.is_dir()]
    other = cache / "appearance" / ".0123456789abcdef.tmp-k1ll3d"  # another entry's, its computing process gone
    other.mkdir()
    (cache / "appearance" / ".0123456789abcdef.lock").touch()
    table = cached_statistics(open_sequence(str(seq_dir)), AppearanceSettings(fps=None, skip=0), cache_root=cache)
    assert len(table) == 100 and not stale.exists() and not other.exists()
    assert not [p for p in (cache / "appearance").glob(".*") if p.is_dir()]


@pytest.mark.parametrize("value", [".nan", ".inf"])
def test_non_finite_system_parameter(tiny: Path, tmp_path: Path, capsys, monkeypatch, value: str) -> None:
    """A float parameter with no bounds of its own (the oracle's ``scale``) given nan or inf: refused in one line
    naming the parameter before the system starts."""
    from runners import registry
    from tests._run_fixtures import OracleRunner

    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)
    out = tmp_path / "out"
    code, _, err = cli(["run", "-s", "test_oracle", "-d", str(tiny), "--set", f"scale={value}", "--out", str(out),
                        "--no-appearance"], capsys, monkeypatch)  # fmt: skip
    line = one_line_error(err)
    assert code == 2 and "field 'scale'" in line and "finite" in line and not list(out.glob("test_oracle/*/*"))


def _table_files() -> dict[str, tuple]:
    """Reader name -> (write a valid file of 10 rows into a folder and return its path, read it back)."""
    from harness.formats.driver_frames import read_frames_table, write_frames_table
    from harness.formats.euroc import read_euroc_csv, write_euroc_csv
    from harness.formats.gps_csv import read_gps_csv, write_gps_csv
    from harness.formats.kitti import read_kitti, write_kitti
    from harness.formats.navsat_csv import read_navsat_csv
    from harness.formats.ply import read_ply, write_ply
    from harness.formats.run_frames import read_run_frames, write_run_frames
    from harness.formats.run_table import RunRow, read_run_table, write_run_table
    from harness.formats.times import read_times
    from harness.formats.tum import read_tum, write_tum
    from harness.types.frames import FrameTable
    from harness.types.gps import GpsFixes
    from harness.types.trajectory import Trajectory

    n = 10
    t = 1.0 + 0.1 * np.arange(n)
    pos = np.cumsum(np.full((n, 3), 0.1), axis=0)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    traj = Trajectory(t, pos, quat)
    fixes = GpsFixes(t, 49.0 + 1e-5 * np.arange(n), np.full(n, -122.0), np.full(n, 300.0), np.full(n, 2.5))
    frames = FrameTable(index=np.arange(n), timestamps_s=t, state=np.array(["ok"] * n, dtype=object),
                        segment=np.zeros(n, dtype=np.int64), positions=pos, quat_xyzw=quat,
                        n_tracked_points=np.full(n, 100.0), process_ms=np.full(n, 5.0))  # fmt: skip
    row = RunRow(arm="orbslam3", system="orbslam3", dataset="synthetic_forest", repeat=0, params="", status="ok",
                 failure="", tracked_fraction=0.9, correct_fraction=0.8, ate_sim3_rmse=0.05,
                 scale_drift_pct_per_100m=1.0, runtime_s=12.0, cpu_s=20.0, load_average=1.5, pacing="realtime")

    def navsat(d: Path) -> Path:
        path = d / "navsat_fix.csv"
        path.write_text("%time,field.latitude,field.longitude,field.altitude,field.status.status\n" + "".join(
            f"{int(x * 1e9)},{49 + 1e-5 * i:.9f},-122.000000000,300.125,0\n" for i, x in enumerate(t)))
        return path

    def times(d: Path) -> Path:  # TUM monoVO: id t exposure_ms (a one-column file cut short is a shorter number)
        path = d / "times.txt"
        path.write_text("".join(f"{i} {x:.9f} 10.500\n" for i, x in enumerate(t)))
        return path

    def run_dir(d: Path) -> Path:
        write_run_frames(d / "frames.csv", frames, {"brightness": np.full(n, 0.5)})
        return d / "frames.csv"

    return {
        "tum": (lambda d: write_tum(d / "t.tum", traj), read_tum),
        "tum_system_output": (lambda d: write_tum(d / "t.tum", traj), lambda p: read_tum(p, lenient=True)),
        "times": (times, read_times),
        "kitti": (lambda d: (write_kitti(d / "poses.txt", traj), d / "poses.txt")[1], read_kitti),
        "euroc": (lambda d: (write_euroc_csv(d / "data.csv", traj), d / "data.csv")[1], read_euroc_csv),
        "gps_csv": (lambda d: (write_gps_csv(d / "gps.csv", fixes), d / "gps.csv")[1], read_gps_csv),
        "navsat_csv": (navsat, read_navsat_csv),
        "run_frames": (run_dir, lambda p: read_run_frames(p.parent, poses=False)),
        "driver_frames": (lambda d: write_frames_table(d / "driver_frames.csv", frames), read_frames_table),
        "run_table": (lambda d: write_run_table(d / "runs.csv", [row] * n), read_run_table),
        "ply_text": (lambda d: write_ply(d / "map.ply", pos, text=True), read_ply),
    }


@pytest.mark.parametrize("reader", list(_table_files()))
def test_a_table_cut_in_its_last_line_is_an_error(tmp_path: Path, reader: str) -> None:
    """Each shared reader of a text table: the valid file reads whole; the same file cut mid-way through its last
    line raises one line naming the file and that line (never a table one row shorter, nor a traceback)."""
    write, read = _table_files()[reader]
    path = write(tmp_path)
    whole = read(path)
    assert len(whole[0] if isinstance(whole, tuple) else whole) == 10
    data = path.read_bytes().rstrip(b"\n")
    start = data.rfind(b"\n") + 1
    path.write_bytes(data[: start + (len(data) - start) // 2])
    last = data.count(b"\n") + 1
    with pytest.raises(HarnessError) as info:
        read(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    assert f"line {last}:" in message or (reader == "ply_text" and "row 9" in message), message
