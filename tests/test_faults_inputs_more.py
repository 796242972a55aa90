"""Fault matrix, inputs (continued): numbers out of range or too long for their field, files that are not UTF-8,
a key given twice in JSON as in YAML, a times file with a byte-order mark, and archives fetched from a loopback
HTTP server that hold links or paths outside their folder. Each refusal is exit 2 and one line naming the file or
the option and the field, never a traceback; a failed fetch leaves nothing behind and a retry starts clean."""

from __future__ import annotations

import codecs
import io
import json
import shutil
import stat
import tarfile
import zipfile
from pathlib import Path

import pytest

from harness.formats.times import read_times
from tests._datasets_fixtures import RangeServer, write_euroc, zip_tree
from tests._run_fixtures import write_tiny_sequence
from tests.test_run_safety import cli, one_line_error

LONG = "1" + "0" * 5000  # beyond Python's 4300-digit limit of int(str)
NOT_UTF8 = b"\xff\xfe"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=12, width=64, height=48)


def _run(tiny: Path, tmp_path: Path, *extra: str) -> list[str]:
    return ["run", "-s", "orbslam3", "-d", str(tiny), "--out", str(tmp_path / "out"), "--no-appearance", *extra]


def _refused(argv: list[str], capsys, monkeypatch, *fragments: str) -> str:
    code, _, err = cli(argv, capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2, err
    for fragment in fragments:
        assert fragment in line, (fragment, line)
    return line


# -- numbers out of range or too long ----------------------------------------------------------------------------


@pytest.mark.parametrize(("option", "value", "words"), [
    ("--memory-mb", "99999999999999999999", "less than or equal to 1073741824"),
    ("--memory-mb", "9999999999999", "less than or equal to 1073741824"),  # fits an int64, not in bytes
    ("--memory-mb", "0", "greater than 0"),
    ("--memory-mb", LONG, "integer"),
    ("--timeout", "-5", "greater than 0"),
    ("--repeat", "0", "greater than or equal to 1"),
])  # fmt: skip
def test_option_out_of_range_names_the_option(tiny: Path, tmp_path: Path, capsys, monkeypatch, option: str,
                                              value: str, words: str) -> None:  # fmt: skip
    line = _refused(_run(tiny, tmp_path, option, value), capsys, monkeypatch, f"field '{option}'", words)
    assert "memory_limit_mb" not in line and "timeout_s" not in line and not (tmp_path / "out").exists()


@pytest.mark.parametrize(("option", "value", "words"), [
    ("--levels", "99999999999999999999", "5 <= L <= 10"),  # a DBoW2 header ORB-SLAM reads as an int
    ("--features", "99999999999999999999", "1 <= n_features <= 100000"),  # OverflowError in OpenCV before
    ("--max-images", "-1", "at least 1 image"),  # ValueError in the sampler before
    ("--k", "1", "2 <= k <= 20"),
])  # fmt: skip
def test_vocab_build_option_out_of_range(tiny: Path, tmp_path: Path, capsys, monkeypatch, option: str, value: str,
                                         words: str) -> None:  # fmt: skip
    out = tmp_path / "voc.txt"
    _refused(["vocab", "build", "--images", str(tiny / "images"), "-o", str(out), option, value], capsys,
             monkeypatch, f"field '{option}'", words)  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize(("param", "value"), [("random_seed", "99999999999"), ("num_threads", "99999999999"),
                                              ("max_image_size", "99999999999")])  # fmt: skip
def test_system_parameter_beyond_what_the_system_takes(tiny: Path, tmp_path: Path, capsys, monkeypatch, param: str,
                                                       value: str) -> None:  # fmt: skip
    """pycolmap's integers go to C ints: a value beyond them is refused naming the parameter, before the system."""
    argv = ["run", "-s", "pycolmap", "-d", str(tiny), "--out", str(tmp_path / "out"), "--no-appearance",
            "--set", f"{param}={value}"]  # fmt: skip
    _refused(argv, capsys, monkeypatch, f"field '{param}'", "less than or equal to")
    assert not list((tmp_path / "out").glob("pycolmap/*/*"))


@pytest.mark.parametrize(("item", "field"), [(f"n_features={LONG}", "--set n_features"),
                                           (f"input.resize=[{LONG},240]", "--set input.resize")])  # fmt: skip
def test_a_5000_digit_number_in_set(tiny: Path, tmp_path: Path, capsys, monkeypatch, item: str, field: str) -> None:
    _refused(_run(tiny, tmp_path, "--set", item), capsys, monkeypatch, f"field '{field}'", "5001 digits",
             "at most 4300")  # fmt: skip


def test_a_5000_digit_number_in_an_experiment(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(f"name: x\nsystems: [orbslam3]\ndatasets: [{tiny}]\nrepeats: {LONG}\n")
    _refused(["sweep", str(exp), "--out", str(tmp_path / "sweep")], capsys, monkeypatch, str(exp),
             "field 'repeats'", "5001 digits")  # fmt: skip
    assert not (tmp_path / "sweep").exists()


@pytest.mark.parametrize("option", ["--params", "--config"])
def test_a_5000_digit_number_in_a_file(tiny: Path, tmp_path: Path, capsys, monkeypatch, option: str) -> None:
    path = tmp_path / "f.yaml"
    path.write_text(f"n_features: {LONG}\n" if option == "--params" else
                    f"system: orbslam3\ndataset: {tiny}\nmemory_limit_mb: {LONG}\n")  # fmt: skip
    field = "n_features" if option == "--params" else "memory_limit_mb"
    _refused(_run(tiny, tmp_path, option, str(path)), capsys, monkeypatch, str(path), f"field '{field}'",
             "5001 digits", "line ")  # fmt: skip


def test_a_5000_digit_number_in_a_calibration(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    cal = data / "calibration.yaml"
    cal.write_text(cal.read_text().replace("width: 64", f"width: {LONG}"))
    _refused(["dataset", "info", str(data)], capsys, monkeypatch, str(cal), "field 'width'", "5001 digits")
    cal.write_text(cal.read_text().replace(f"width: {LONG}", "width: 64").replace("distortion_coeffs: []",
                                                                                  f"distortion_coeffs: [{LONG}]"))
    _refused(["dataset", "info", str(data)], capsys, monkeypatch, str(cal), "5001 digits", "line ")


# -- files that are not UTF-8 ------------------------------------------------------------------------------------


def _not_utf8(path: Path, text: str) -> Path:
    """``text`` with two bytes that are not UTF-8 after its first 7 characters."""
    path.write_bytes(text[:7].encode() + NOT_UTF8 + text[7:].encode())
    return path


@pytest.mark.parametrize("option", ["--params", "--config"])
def test_run_file_not_utf8(tiny: Path, tmp_path: Path, capsys, monkeypatch, option: str) -> None:
    path = _not_utf8(tmp_path / "f.yaml", "n_features: 1000\n" if option == "--params" else
                     f"system: orbslam3\ndataset: {tiny}\n")  # fmt: skip
    _refused(_run(tiny, tmp_path, option, str(path)), capsys, monkeypatch, str(path),
             "not UTF-8 text (byte 0xff at offset 7)")  # fmt: skip


def test_calibration_not_utf8(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    cal = data / "calibration.yaml"
    _not_utf8(cal, cal.read_text())
    _refused(["dataset", "info", str(data)], capsys, monkeypatch, str(cal), "not UTF-8 text (byte 0xff at offset 7)")


def test_experiment_not_utf8(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    exp = _not_utf8(tmp_path / "exp.yaml", f"name: x\nsystems: [orbslam3]\ndatasets: [{tiny}]\n")
    _refused(["sweep", str(exp), "--out", str(tmp_path / "sweep")], capsys, monkeypatch, str(exp),
             "not UTF-8 text (byte 0xff at offset 7)")  # fmt: skip
    assert not (tmp_path / "sweep").exists()


# -- a key given twice -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ['{"n_features": 1000, "n_features": 2000}',
                                  '{\n  "n_features": 1000,\n  "n_features": 2000\n}', "{n_features: 1, n_features: 2}"],
                         ids=["json_one_line", "json_lines", "yaml_flow"])  # fmt: skip
def test_a_params_file_with_a_key_twice(tiny: Path, tmp_path: Path, capsys, monkeypatch, text: str) -> None:
    path = tmp_path / "p.json"
    path.write_text(text)
    _refused(_run(tiny, tmp_path, "--params", str(path)), capsys, monkeypatch, str(path), "field 'n_features'",
             "given twice")  # fmt: skip


def test_a_camera_info_json_with_a_key_twice(tmp_path: Path) -> None:
    from harness.errors import CalibrationError
    from harness.formats.camera_info_json import read_camera_info_json

    path = tmp_path / "cam.json"
    k = "[50, 0, 31.5, 0, 50, 23.5, 0, 0, 1]"
    path.write_text(f'{{"k": {k}, "d": [0, 0, 0, 0], "k": {k}}}')
    with pytest.raises(CalibrationError) as info:
        read_camera_info_json(path, 64, 48, None, "cam")
    assert info.value.field == "k" and "given twice" in str(info.value) and str(path) in str(info.value)
    path.write_text(f'{{"k": {k}, "d": [0, 0, 0, 0]}}')
    assert read_camera_info_json(path, 64, 48, None, "cam").fx == 50


# -- times.txt with a byte-order mark ----------------------------------------------------------------------------


def test_times_with_a_byte_order_mark_reads(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    """The mark is the encoding's, not the first timestamp's: the file reads as without it (as every text reader
    of the harness does); bytes that are not UTF-8 are named with their offset."""
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    times = data / "times.txt"
    plain = read_times(times)
    times.write_bytes(codecs.BOM_UTF8 + times.read_bytes())
    assert (read_times(times) == plain).all()
    code, out, err = cli(["dataset", "info", str(data), "--json"], capsys, monkeypatch)
    assert code == 0 and json.loads(out)["frames"] == 12, err
    times.write_bytes(b"100.0\n\xff100.1\n")
    _refused(["dataset", "info", str(data)], capsys, monkeypatch, str(times), "not UTF-8 text (byte 0xff at offset 6)")


# -- fetch: archives with links or paths outside, failures that leave nothing -----------------------------------


@pytest.fixture
def data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "data"
    monkeypatch.setenv("HARNESS_DATA", str(root))
    return root


def _zip_with(tree: Path, archive: Path, name: str, link: bool) -> Path:
    """``tree`` zipped (as the EuRoC archive), plus an entry ``name``: a symbolic link to /etc when ``link``."""
    zip_tree(tree, archive)
    with zipfile.ZipFile(archive, "a") as zf:
        info = zipfile.ZipInfo(name)
        if link:
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc" if link else "x")
    return archive


def _fetch(archive: Path, data: Path, capsys, monkeypatch) -> tuple[int, str, str]:
    srv = RangeServer(archive.read_bytes(), "V1_01_easy.zip")
    monkeypatch.setenv("HARNESS_DATASET_MIRROR", srv.base + "/mirror")
    try:
        return cli(["dataset", "fetch", "euroc", "--timeout", "5"], capsys, monkeypatch)
    finally:
        srv.close()
        shutil.rmtree(data / "downloads", ignore_errors=True)  # the next fetch downloads its own archive


def _leftovers(data: Path) -> list[Path]:
    return [p for p in data.iterdir() if p.name != "downloads" and not p.name.endswith(".lock")] \
        if data.exists() else []  # fmt: skip


@pytest.mark.parametrize(("name", "link", "words"), [
    ("V1_01_easy/mav0/cam0/data/link", True, "is a symbolic link"),
    ("V1_01_easy/../../escaped.txt", False, "would land outside the extraction folder"),
    ("/tmp/absolute.txt", False, "would land outside the extraction folder"),
], ids=["symlink", "dotdot", "absolute"])  # fmt: skip
def test_fetch_refuses_a_zip_entry_by_name(data: Path, tmp_path: Path, capsys, monkeypatch, name: str,
                                           link: bool, words: str) -> None:  # fmt: skip
    archive = _zip_with(write_euroc(tmp_path / "src" / "V1_01_easy", n=3), tmp_path / "V1_01_easy.zip", name, link)
    code, _, err = _fetch(archive, data, capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and f"archive entry '{name}'" in line and words in line and "V1_01_easy.zip" in line
    assert _leftovers(data) == [] and not (tmp_path / "escaped.txt").exists()


def _tar_with(tree: Path, archive: Path, kind: bytes, name: str) -> Path:
    with tarfile.open(archive, "w:gz") as tf:
        tf.add(tree, arcname=tree.name)
        info = tarfile.TarInfo(name)
        info.type, info.linkname = kind, "/etc/passwd" if kind == tarfile.SYMTYPE else f"{tree.name}/mav0"
        if kind == tarfile.REGTYPE:
            info.size = 1
            tf.addfile(info, io.BytesIO(b"x"))
        else:
            tf.addfile(info)
    return archive


@pytest.mark.parametrize(("kind", "name", "words"), [
    (tarfile.SYMTYPE, "V1_01_easy/inside_link", "is a symbolic link (to '/etc/passwd')"),
    (tarfile.LNKTYPE, "V1_01_easy/hard", "is a hard link"),
    (tarfile.REGTYPE, "../escaped.txt", "would land outside the extraction folder"),
    (tarfile.FIFOTYPE, "V1_01_easy/pipe", "not a regular file or folder"),
], ids=["symlink", "hardlink", "dotdot", "fifo"])  # fmt: skip
def test_prepare_refuses_a_tar_entry_by_name(data: Path, tmp_path: Path, capsys, monkeypatch, kind: bytes,
                                             name: str, words: str) -> None:  # fmt: skip
    archive = _tar_with(write_euroc(tmp_path / "src" / "V1_01_easy", n=3), tmp_path / "V1.tar.gz", kind, name)
    code, _, err = cli(["dataset", "prepare", "euroc", "--from", str(archive)], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and f"archive entry '{name}'" in line and words in line and str(archive) in line
    assert _leftovers(data) == []


def test_failed_fetch_removes_its_extraction_and_a_retry_starts_clean(data: Path, tmp_path: Path, capsys,
                                                                      monkeypatch) -> None:  # fmt: skip
    """An archive that is no dataset: exit 2, no `.euroc.source` left. A folder a killed fetch left behind holds
    a file of an earlier archive: the next fetch extracts into an empty folder, and succeeds."""
    junk = tmp_path / "junk" / "V1_01_easy"
    junk.mkdir(parents=True)
    (junk / "readme.txt").write_text("not a dataset\n")
    code, _, err = _fetch(zip_tree(junk, tmp_path / "junk.zip"), data, capsys, monkeypatch)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert _leftovers(data) == []
    stale = data / ".euroc.source" / "earlier_archive"
    stale.mkdir(parents=True)
    (stale / "survivor.txt").write_text("from an earlier fetch\n")
    good = zip_tree(write_euroc(tmp_path / "src" / "V1_01_easy", n=3), tmp_path / "V1_01_easy.zip")
    code, _, err = _fetch(good, data, capsys, monkeypatch)
    assert code == 0, err
    assert (data / "euroc" / "times.txt").read_text().count("\n") == 3
    assert not (data / ".euroc.source").exists() and not list(data.rglob("survivor.txt"))


# -- hints that name what exists; values that could not be computed ---------------------------------------------


def _gps_walk(d: Path, n: int) -> tuple[Path, Path]:
    """GPS fixes (1 Hz, 0.3 m noise) of a 1 m/s walk that curves, and an estimate of it at half scale."""
    import numpy as np

    from harness.formats.gps_csv import write_gps_csv
    from harness.formats.tum import write_tum
    from harness.types.gps import GpsFixes
    from harness.types.trajectory import Trajectory

    t = np.arange(n, dtype=float)
    rng = np.random.default_rng(0)
    north, east = 10 * np.sin(t / 20) + rng.normal(0, 0.3, n), t + rng.normal(0, 0.3, n)
    fixes = GpsFixes(t, 49.0 + north / 111111.0, -122.0 + east / (111111.0 * np.cos(np.radians(49.0))),
                     np.full(n, 100.0), np.full(n, 1.0))  # fmt: skip
    write_gps_csv(d / "gps.csv", fixes)
    te = np.arange(0.0, max(n - 1, 1) + 1e-9, 0.1)
    pos = np.stack([0.5 * te, 5 * np.sin(te / 20), np.zeros_like(te)], axis=1)
    write_tum(d / "est.tum", Trajectory(te, pos, np.tile([0.0, 0.0, 0.0, 1.0], (len(te), 1))))
    return d / "gps.csv", d / "est.tum"


def test_one_gps_fix_says_so(tmp_path: Path, capsys, monkeypatch) -> None:
    """Nothing was rejected and no option sets an accuracy limit: the message says how many fixes there are."""
    gps, est = _gps_walk(tmp_path, 1)
    line = _refused(["eval", "gps", str(gps), str(est)], capsys, monkeypatch, str(gps), "has 1 GPS fix",
                    "at least 2")  # fmt: skip
    assert "max_accuracy_m" not in line and "rejection" not in line


@pytest.mark.parametrize(("argv", "hint"), [
    (["--window-m", "5", "--stride-m", "1000"], "pass a smaller --stride-m (now 1000)"),
    (["--window-m", "500"], "pass a smaller --window-m (now 500)"),
    (["--stride-m", "1e-300"], "pass a larger --stride-m (now 1e-300)"),  # an array no machine holds, before
], ids=["one_window", "no_window", "tiny_stride"])  # fmt: skip
def test_a_drift_that_cannot_be_computed_reads_na_with_its_reason(tmp_path: Path, capsys, monkeypatch,
                                                                  argv: list[str], hint: str) -> None:  # fmt: skip
    """Text and JSON give the same reason; the text never prints nan and its hint is an option of eval gps."""
    gps, est = _gps_walk(tmp_path, 101)
    code, out, err = cli(["eval", "gps", str(gps), str(est), *argv, "--json"], capsys, monkeypatch)
    assert code == 0, err
    data = json.loads(out)
    assert data["scale_drift_windowed_pct_per_100m"] is None and data["scale_ratio_last_first"] is None
    reason = data["scale_drift_windowed_reason"]
    assert reason and data["scale_ratio_last_first_reason"] == reason and "field '" not in reason
    assert data["scale_drift_pct_per_100m"] is not None and data["scale_drift_reason"] is None
    code, out, err = cli(["eval", "gps", str(gps), str(est), *argv], capsys, monkeypatch)
    text = " ".join(out.split())
    assert code == 0 and "nan" not in text.lower(), out
    assert f"windowed scale drift n/a: {reason}; {hint}" in text


def test_a_short_run_names_the_command_with_a_window_option(tiny: Path, tmp_path: Path, monkeypatch) -> None:
    """`harness run` has no --window-m: no score note of a run tells the user to pass one to it."""
    from harness.run.api import RunSpec, execute_run
    from runners import registry
    from tests._run_fixtures import OracleRunner

    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)
    rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp_path / "out", appearance=False))
    notes = rec.metrics["score_notes"]
    assert any("window" in n for n in notes), notes  # the 1.2 m clip is shorter than one 50 m window
    assert not [n for n in notes if "--window-m" in n and "harness eval gps" not in n], notes


def test_unreadable_image_hint_names_a_command_that_exists(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    """From a folder the hint says what to do with the file; the prepare command it names is written out whole."""
    data = tmp_path / "folder"
    shutil.copytree(tiny, data)
    first = sorted((data / "images").iterdir())[0]
    first.write_bytes(first.read_bytes()[:40])
    line = _refused(_run(data, tmp_path), capsys, monkeypatch, first.name, "re-copy or re-extract the file")
    assert "prepare ..." not in line and "`harness dataset prepare NAME --from PATH --skip-unreadable`" in line


def test_duplicate_ground_truth_hint_names_no_eval_option(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    """A canonical folder's ground truth with a repeated time reaches `harness dataset info` and `harness run`,
    which have no --allow-duplicate-timestamps: the hint says what to do with the file."""
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    gt = data / "groundtruth.tum"
    lines = gt.read_text().splitlines(keepends=True)
    gt.write_text("".join(lines[:4] + [lines[3]] + lines[4:]))
    line = _refused(["dataset", "info", str(data)], capsys, monkeypatch, str(gt), "duplicate timestamps",
                    "sort the file by time")  # fmt: skip
    assert "--allow-duplicate-timestamps" not in line


def test_eval_gps_times_hint_names_its_own_options(tmp_path: Path, capsys, monkeypatch) -> None:
    gps, est = _gps_walk(tmp_path, 101)
    times = tmp_path / "times.txt"
    times.write_text("0.0\n")
    line = _refused(["eval", "gps", str(gps), str(est), "--est-times", str(times)], capsys, monkeypatch,
                    "--est-times", "--est-format kitti")  # fmt: skip
    assert "drop --ref-times" not in line


def test_kitti_errors_on_a_short_path_name_no_missing_option(tmp_path: Path, capsys, monkeypatch) -> None:
    """`eval traj --kitti` on a 50 m path: the KITTI lengths are not an option of eval traj, and the hint says so."""
    _, est = _gps_walk(tmp_path, 101)
    line = _refused(["eval", "traj", str(est), str(est), "--kitti"], capsys, monkeypatch, "shortest KITTI length",
                    "100..800 m")  # fmt: skip
    assert "lengths_m" not in line.split(";", 1)[1]


def test_a_trajectory_not_utf8_names_the_byte_and_offset(tmp_path: Path, capsys, monkeypatch) -> None:
    _, est = _gps_walk(tmp_path, 101)
    bad = tmp_path / "bad.tum"
    bad.write_bytes(b"0 0 0 0 0 0 0 1\n\xff1 0 0 0 0 0 0 1\n")
    _refused(["eval", "traj", str(bad), str(est)], capsys, monkeypatch, str(bad),
             "is not UTF-8 text (byte 0xff at offset 16)")  # fmt: skip
