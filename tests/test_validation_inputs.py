"""Every input the harness reads is validated: a bad file or option is one HarnessError line naming the file, the
field and what was expected (exit code 2 through the CLI), never a silently wrong result or a traceback."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from _datasets_fixtures import H, W, frame, write_euroc, write_image_folder

from harness.catalog.named import open_sequence
from harness.cli.main import main
from harness.errors import CalibrationError, DatasetError, FrameReadError, HarnessError, closest


def cli(args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> tuple[int, str, str]:
    """Run the real entry point (harness.cli.main.main) in-process: (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["harness", *args])
    with pytest.raises(SystemExit) as exc:
        main()
    cap = capsys.readouterr()
    return int(exc.value.code or 0), cap.out, cap.err


def one_error_line(code: int, err: str, *needles: str) -> str:
    """Assert exit code 2 and one 'error:' line without a traceback that contains every needle; return it."""
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# ---------------------------------------------------------------- names


def test_closest_names() -> None:
    assert closest("synthetic_trial", ["synthetic_trail", "euroc", "kitti"]) == "did you mean synthetic_trail?"
    assert closest("HEAD", ["head", "skip", "fps"]) == "did you mean head?"
    assert closest("zzzz", ["head", "skip"]) == ""


# ---------------------------------------------------------------- frames


def _euroc(tmp_path: Path, n: int = 4) -> Path:
    return write_euroc(tmp_path / "seq", n=n)


def _frames(root: Path) -> list[Path]:
    return sorted((root / "mav0" / "cam0" / "data").glob("*.png"))


def test_truncated_png_is_refused_naming_the_file(tmp_path: Path) -> None:
    root = _euroc(tmp_path)
    bad = _frames(root)[2]
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) // 3])
    seq = open_sequence(root)
    with pytest.raises(FrameReadError) as exc:
        list(seq)
    assert str(bad) in str(exc.value) and "PNG is truncated: no IEND chunk" in str(exc.value)
    kept = list(seq.allow_unreadable())  # skippable like any unreadable frame
    assert [f.index for f in kept] == [0, 1, 3]


def test_truncated_jpeg_is_refused_and_padding_is_allowed(tmp_path: Path) -> None:
    folder = tmp_path / "jpg"
    write_image_folder(folder, n=4, ext=".jpg")
    files = sorted(folder.glob("*.jpg"))
    whole = files[0].read_bytes()
    assert whole.endswith(b"\xff\xd9")
    files[0].write_bytes(whole + b"\x00" * 16)  # zero padding after the end-of-image marker is fine
    cut = files[1].read_bytes()
    files[1].write_bytes(cut[: len(cut) // 3])
    # OpenCV alone decodes the cut file into a full-size frame without complaint: that is what is refused
    assert cv2.imread(str(files[1])) is not None
    seq = open_sequence(folder, fps=10)
    frames = seq.allow_unreadable()
    assert [f.index for f in frames] == [0, 2, 3]
    with pytest.raises(FrameReadError, match="JPEG is truncated: no end-of-image marker FF D9") as exc:
        list(seq)
    assert str(files[1]) in str(exc.value)


def test_frame_of_another_size_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path, n=6)
    odd = _frames(root)[4]
    cv2.imwrite(str(odd), frame(4, W + 8, H, colour=False))
    with pytest.raises(DatasetError) as exc:
        list(open_sequence(root))
    msg = str(exc.value)
    assert str(odd) in msg and f"frame 4 is {W + 8}x{H} but the other frames of the sequence are {W}x{H}" in msg
    code, _, err = cli(["appearance", "run", str(root), "--skip", "0", "--fps", "0", "--out", str(tmp_path / "a")],
                       capsys, monkeypatch)
    one_error_line(code, err, str(odd), f"{W + 8}x{H}", "field 'width/height'")


# ---------------------------------------------------------------- calibration and missing frames


def _set_sensor(root: Path, resolution: str | None = None, intrinsics: str | None = None) -> Path:
    sensor = root / "mav0" / "cam0" / "sensor.yaml"
    text = sensor.read_text()
    if resolution is not None:
        text = text.replace(f"resolution: [{W}, {H}]", f"resolution: {resolution}")
    if intrinsics is not None:
        text = text.replace("intrinsics: [50.0, 50.0, 31.5, 23.5]", f"intrinsics: {intrinsics}")
    sensor.write_text(text)
    return sensor


def test_calibration_size_differs_from_the_images(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path)
    _set_sensor(root, resolution=f"[{W - 8}, {H}]")  # images are W x H, sensor.yaml says (W-8) x H
    first = str(_frames(root)[0])
    code, out, err = cli(["dataset", "info", str(root)], capsys, monkeypatch)
    line = one_error_line(code, err, first, "field 'width/height'",
                          f"image is {W}x{H} but the calibration is for {W - 8}x{H}")
    assert "resolution" not in out
    code, _, err = cli(["appearance", "run", str(root), "--skip", "0", "--out", str(tmp_path / "a")],
                       capsys, monkeypatch)
    assert one_error_line(code, err, first) == line
    from harness.run.api import InputOptions
    from harness.run.execute import open_input

    with pytest.raises(CalibrationError, match=f"image is {W}x{H} but the calibration is for {W - 8}x{H}"):
        list(open_input(str(root), InputOptions()))  # what `harness run` streams to the system


def test_principal_point_outside_the_image(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path)
    sensor = _set_sensor(root, intrinsics="[50.0, 50.0, 3672.0, 23.5]")
    for args in (["dataset", "info", str(root)], ["appearance", "run", str(root), "--out", str(tmp_path / "a")]):
        code, _, err = cli(args, capsys, monkeypatch)
        one_error_line(code, err, str(sensor), "field 'cx'", "principal point cx = 3672 lies outside the image",
                       f"-0.5 <= cx <= {W - 0.5:g}")
    from harness.run.api import InputOptions
    from harness.run.execute import open_input

    with pytest.raises(CalibrationError, match="field 'cx'"):
        open_input(str(root), InputOptions())
    cal = tmp_path / "cal.yaml"
    cal.write_text(f"width: {W}\nheight: {H}\nfx: 50\nfy: 50\ncx: 31.5\ncy: -7\n")
    code, _, err = cli(["dataset", "info", str(root), "--calibration", str(cal)], capsys, monkeypatch)
    one_error_line(code, err, str(cal), "field 'cy'", "cy = -7")


def test_missing_frame_is_reported_as_missing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path, n=5)
    gone = _frames(root)[3]
    gone.unlink()
    listing = root / "mav0" / "cam0" / "data.csv"
    code, _, err = cli(["dataset", "info", str(root)], capsys, monkeypatch)
    line = one_error_line(code, err, str(gone), f"1 of 5 frames listed in {listing} are missing on disk")
    assert "decode" not in line
    from harness.run.api import InputOptions
    from harness.run.execute import open_input

    with pytest.raises(FrameReadError, match="frame is missing on disk") as exc:
        list(open_input(str(root), InputOptions()))
    assert exc.value.file == str(gone) and str(listing) in str(exc.value)


# ---------------------------------------------------------------- input options and names


def test_resize_must_be_positive(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path)
    for value in ("[0,0]", "[-64,48]"):
        code, _, err = cli(["run", "--system", "orbslam3", "--dataset", str(root), "--set", f"input.resize={value}",
                            "--out", str(tmp_path / "runs")], capsys, monkeypatch)
        one_error_line(code, err, "field 'input.resize'", "impossible: expected (width, height)", "[640,480]")
    with pytest.raises(DatasetError, match="cannot resize to 0x48") as exc:
        open_sequence(root).resize(0, H)
    assert exc.value.field == "resize"


def test_unknown_keys_get_the_valid_and_closest_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    root = _euroc(tmp_path)
    code, _, err = cli(["run", "--system", "orbslam3", "--dataset", str(root), "--set", "input.haed=3",
                        "--out", str(tmp_path / "runs")], capsys, monkeypatch)
    line = one_error_line(code, err, "field 'input.haed'", "Extra inputs are not permitted", "did you mean head?")
    assert "valid keys: skip, start_s, end_s, fps, head, crop, resize" in line
    monkeypatch.setenv("HARNESS_DATA", str(tmp_path / "data"))
    code, _, err = cli(["dataset", "info", "synthetic_trial"], capsys, monkeypatch)
    one_error_line(code, err, "unknown dataset 'synthetic_trial'", "did you mean synthetic_trail")
    with pytest.raises(DatasetError, match="did you mean euroc"):
        open_sequence("eurok")
    with pytest.raises(HarnessError, match="did you mean camera") as exc:
        open_sequence(root, camra="cam0")  # reader options: closest only (the valid ones are listed already)
    assert exc.value.field == "camra" and "ground_truth" in (exc.value.expected or "")
    from harness.calibration import Calibration

    with pytest.raises(CalibrationError, match="did you mean distortion_coeffs") as exc:
        Calibration.from_dict({"width": W, "height": H, "fx": 1, "fy": 1, "cx": 1, "cy": 1,
                               "distortion_coefs": []}, source="cal.yaml")
    assert "valid keys: name, width, height" in str(exc.value)


def test_image_folder_hint_names_what_exists(tmp_path: Path) -> None:
    folder = tmp_path / "render"
    write_image_folder(folder, n=3)
    with pytest.raises(DatasetError) as exc:
        open_sequence(folder)
    text = str(exc.value)
    assert "times=FILE or fps=N" not in text and "option times=FILE" not in text
    assert "--from FOLDER --fps N" in text and "times.txt" in text
    (folder / "times.txt").write_text("".join(f"{i / 15:.9f}\n" for i in range(3)))  # the hint, followed
    assert open_sequence(folder).fps == pytest.approx(15.0)


# ---------------------------------------------------------------- trajectories


def _kitti_lines(n: int, scale_rot: float = 1.0, seed: int = 0) -> list[str]:
    """KITTI lines (%e, 7 significant digits as in the benchmark's files) of a wavy path with real rotations."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    rots = Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3))).as_matrix() * scale_rot
    out = []
    for i in range(n):
        m = np.hstack((rots[i], [[0.5 * i], [np.sin(0.1 * i)], [0.02 * i * i / n]]))
        out.append(" ".join(f"{v:e}" for v in m.reshape(-1)))
    return out


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def test_kitti_files_of_different_lengths_are_not_paired_by_index(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    ref = _write(tmp_path / "ref.txt", _kitti_lines(500))
    est = _write(tmp_path / "est.txt", _kitti_lines(400))
    code, out, err = cli(["eval", "traj", str(ref), str(est)], capsys, monkeypatch)
    one_error_line(code, err, f"500 poses in {ref} but 400 in {est}", "--ref-times / --est-times")
    assert "matched" not in out
    times = _write(tmp_path / "times.txt", [f"{0.1 * i:e}" for i in range(500)])
    est_times = _write(tmp_path / "est_times.txt", [f"{0.1 * i:e}" for i in range(400)])
    code, out, err = cli(["eval", "traj", str(ref), str(est), "--ref-times", str(times), "--est-times",
                          str(est_times), "--json"], capsys, monkeypatch)
    assert code == 0, err
    res = json.loads(out)
    assert (res["n_ref"], res["n_est"], res["n_matched"]) == (500, 400, 400)  # matched by time, as asked
    same = _write(tmp_path / "same.txt", _kitti_lines(500, seed=1))
    code, out, err = cli(["eval", "traj", str(ref), str(same), "--json"], capsys, monkeypatch)
    assert code == 0, err


def test_scaled_rotations_and_quaternions_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    good = _kitti_lines(50)
    ref = _write(tmp_path / "ref.txt", good)
    scaled = _kitti_lines(50, scale_rot=3.0)
    bad = _write(tmp_path / "scaled.txt", ["# a comment", *good[:10], *scaled[10:]])
    code, _, err = cli(["eval", "traj", str(ref), str(bad)], capsys, monkeypatch)
    one_error_line(code, err, str(bad), "field 'rotation'", "40 of 50 rotations are not rotation matrices",
                   "first: line 12", "max |R R^T - I| <= 0.001")
    zeros = _write(tmp_path / "zeros.txt", [*good[:5], "0 0 0 1 0 0 0 2 0 0 0 3", *good[6:]])
    code, _, err = cli(["eval", "traj", str(ref), str(zeros)], capsys, monkeypatch)
    one_error_line(code, err, str(zeros), "1 of 50 rotations", "first: line 6")
    tum = [f"{0.1 * i:.6f} {0.5 * i} 0 0 0 0 0 1" for i in range(50)]
    tum_ref = _write(tmp_path / "ref.tum", tum)
    tum_bad = _write(tmp_path / "bad.tum", [*tum[:7], *(f"{0.1 * i:.6f} {0.5 * i} 0 0 0 0 0 2" for i in range(7, 50))])
    code, _, err = cli(["eval", "traj", str(tum_ref), str(tum_bad)], capsys, monkeypatch)
    one_error_line(code, err, str(tum_bad), "field 'quaternion'", "43 of 50 quaternions are not unit",
                   "first: line 8, norm 2", "|norm - 1| <= 0.001")
    # rounding of the written digits is normalised as before (7 digits: |norm - 1| about 1e-7)
    from harness.formats.trajectory import read_trajectory

    rounded = _write(tmp_path / "rounded.tum", [f"{0.1 * i:.6f} 0 0 0 0.7071068 0 0 0.7071068" for i in range(3)])
    assert len(read_trajectory(rounded)) == 3
    assert len(read_trajectory(ref)) == 50


def test_n_align_must_be_positive(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    ref = _write(tmp_path / "ref.txt", _kitti_lines(20))
    for value in ("0", "-3"):
        code, out, err = cli(["eval", "traj", str(ref), str(ref), "--n-align", value], capsys, monkeypatch)
        one_error_line(code, err, "field '--n-align'", "a positive number of poses")
        assert out == ""
    code, _, err = cli(["eval", "traj", str(ref), str(ref), "--n-align", "5"], capsys, monkeypatch)
    assert code == 0, err


def test_binary_file_or_directory_as_trajectory(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    ref = _write(tmp_path / "ref.txt", _kitti_lines(20))
    png = tmp_path / "frame.png"
    cv2.imwrite(str(png), frame(0))
    folder = tmp_path / "run_dir"
    folder.mkdir()
    for est, needle in ((png, "is a binary file, not a trajectory"), (folder, "is a directory")):
        code, _, err = cli(["eval", "traj", str(ref), str(est)], capsys, monkeypatch)
        one_error_line(code, err, str(est), needle)
        code, _, err = cli(["eval", "traj", str(ref), str(est), "--est-format", "tum"], capsys, monkeypatch)
        one_error_line(code, err, str(est), needle)


# ---------------------------------------------------------------- GPS


GPS_HEADER = "timestamp,latitude,longitude,altitude,horizontal_accuracy_m"


def _gps_rows(n: int = 60) -> list[str]:
    return [f"{100.0 + i:.1f},{49.0 + 2e-5 * i:.8f},{-122.9 + 3e-5 * i:.8f},50.0,1.5" for i in range(n)]


def _tum_est(path: Path, n: int = 60) -> Path:
    return _write(path, [f"{100.0 + i:.1f} {0.5 * i} {0.2 * i} 0 0 0 0 1" for i in range(n)])


def test_gps_fields_are_checked_and_named(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    est = _tum_est(tmp_path / "est.tum")
    rows = _gps_rows()
    rows[4] = rows[4].rsplit(",", 1)[0] + ",-2.5"
    neg = _write(tmp_path / "neg.csv", [GPS_HEADER, *rows])
    code, _, err = cli(["eval", "gps", str(neg), str(est)], capsys, monkeypatch)
    one_error_line(code, err, str(neg), "field 'horizontal_accuracy_m'", "fix 4 (line 6)", "-2.5 m",
                   "1-sigma accuracy >= 0 m")
    rows = _gps_rows()
    rows[9] = "109.0,49.0,-222.9,50.0,1.5"
    lon = _write(tmp_path / "lon.csv", [GPS_HEADER, "", *rows])
    code, _, err = cli(["eval", "gps", str(lon), str(est)], capsys, monkeypatch)
    line = one_error_line(code, err, str(lon), "field 'longitude'", "fix 9 (line 12) has longitude -222.9",
                          "|longitude| <= 180")
    assert "'latitude'" not in line


def test_gps_window_must_be_positive(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    est = _tum_est(tmp_path / "est.tum")
    gps = _write(tmp_path / "gps.csv", [GPS_HEADER, *_gps_rows()])
    for option, value in (("--window-m", "0"), ("--window-m", "-50"), ("--stride-m", "0"), ("--max-gap-s", "-1")):
        code, out, err = cli(["eval", "gps", str(gps), str(est), option, value], capsys, monkeypatch)
        one_error_line(code, err, f"field '{option}'", "a positive number")
        assert out == ""
    code, _, err = cli(["eval", "gps", str(gps), str(est), "--window-m", "10", "--json"], capsys, monkeypatch)
    assert code == 0, err


def test_navsat_fixes_all_dropped_for_their_status(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    est = _tum_est(tmp_path / "est.tum")
    rows = ["%time,field.status.status,field.latitude,field.longitude,field.altitude"]
    rows += [f"{int((100 + i) * 1e9)},-1,{49.0 + 2e-5 * i},{-122.9 + 3e-5 * i},50" for i in range(30)]
    navsat = _write(tmp_path / "navsat_fix.csv", rows)
    code, _, err = cli(["eval", "gps", str(navsat), str(est)], capsys, monkeypatch)
    one_error_line(code, err, str(navsat), "field 'field.status.status'",
                   "all 30 fixes with a position have status < 0 (no fix) and were dropped for it, so none remain")


def test_all_zero_gps_track_hint_can_be_followed(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    est = _tum_est(tmp_path / "est.tum")
    zeros = _write(tmp_path / "zeros.csv", [GPS_HEADER, *(f"{100.0 + i:.1f},0,0,0," for i in range(60))])
    code, _, err = cli(["eval", "gps", str(zeros), str(est)], capsys, monkeypatch)
    line = one_error_line(code, err, str(zeros), "all 60 fixes are at the same position (latitude 0, longitude 0)",
                          "without a fix")
    assert "--align" not in line


def test_truncated_frames_in_a_zip_and_a_bag_message(tmp_path: Path) -> None:
    import zipfile

    from _datasets_fixtures import write_tum_mono
    from rosbags.typesys import Stores, get_typestore

    from harness.datasets.rosbag import image_from_msg

    root = write_tum_mono(tmp_path / "mono", n=4)
    with zipfile.ZipFile(root / "images.zip") as zf:
        members = {n: zf.read(n) for n in sorted(zf.namelist())}
    names = list(members)
    members[names[2]] = members[names[2]][: len(members[names[2]]) // 3]
    with zipfile.ZipFile(root / "images.zip", "w") as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    seq = open_sequence(root)
    with pytest.raises(FrameReadError, match="JPEG is truncated") as exc:
        list(seq)
    assert exc.value.file == f"{root / 'images.zip'}:{names[2]}"
    assert [f.index for f in seq.allow_unreadable()] == [0, 1, 3]

    types = get_typestore(Stores.ROS2_HUMBLE).types
    ok, buf = cv2.imencode(".jpg", frame(1))
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="c")
    msg = types["sensor_msgs/msg/CompressedImage"](header=header, format="jpeg", data=buf.reshape(-1)[: buf.size // 3])
    with pytest.raises(ValueError, match="JPEG is truncated"):
        image_from_msg(msg, "sensor_msgs/msg/CompressedImage")
    whole = types["sensor_msgs/msg/CompressedImage"](header=header, format="jpeg", data=buf.reshape(-1))
    assert image_from_msg(whole, "sensor_msgs/msg/CompressedImage").shape[:2] == (H, W)


def test_other_bad_trajectory_and_gps_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    from harness.errors import TrajectoryError
    from harness.formats.driver_frames import read_frames_table

    tum = _tum_est(tmp_path / "est.tum")
    times = _write(tmp_path / "times.txt", [f"{i:e}" for i in range(60)])
    code, _, err = cli(["eval", "traj", str(tum), str(tum), "--est-times", str(times)], capsys, monkeypatch)
    one_error_line(code, err, str(tum), "field 'times'", "a times file only for KITTI poses")
    png = tmp_path / "gps.png"
    cv2.imwrite(str(png), frame(2))
    code, _, err = cli(["eval", "gps", str(png), str(tum)], capsys, monkeypatch)
    one_error_line(code, err, str(png), "is a binary file, not GPS fixes")
    code, _, err = cli(["eval", "gps", str(png), str(tum), "--gps-format", "csv"], capsys, monkeypatch)
    one_error_line(code, err, str(png), "is not a CSV text file")
    with pytest.raises(TrajectoryError, match="is a binary file"):
        read_frames_table(png)


def test_stationary_estimate_against_gps_gets_a_hint_eval_gps_can_follow(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    gps = _write(tmp_path / "gps.csv", [GPS_HEADER, *_gps_rows()])
    still = _write(tmp_path / "still.tum", [f"{100.0 + i:.1f} 1 2 3 0 0 0 1" for i in range(60)])
    code, _, err = cli(["eval", "gps", str(gps), str(still)], capsys, monkeypatch)
    line = one_error_line(code, err, "degenerate", "the estimate or the reference barely moves", "use more poses")
    assert "--align none/origin" not in line
