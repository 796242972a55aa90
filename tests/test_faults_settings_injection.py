"""Fault matrix, files written for a system: no user string (the calibration's name, the dataset folder's name, a
path, a parameter value) can add, drop or change a key of a settings, camera or argument file of any of the six
systems. Each file is parsed back with the reader the system uses (OpenCV's FileStorage for the ORB systems, the
driver's own ``key=value`` and ``key: value`` rules, the children's argparse, ``json.loads``) or the project's reader
of the format, and compared with the file written from a clean input; what cannot be written is refused with a
SettingsError naming the field before the system starts. One real ORB-SLAM3 run shows the system accepting the
escaped settings of an image folder whose name holds a newline and a settings key, and of a name that breaks YAML."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from harness.calibration import Calibration
from harness.catalog.named import open_sequence
from harness.datasets.canonical import CanonicalWriter, read_canonical
from harness.errors import ConfigError, HarnessError, SettingsError
from harness.formats.driver_args import key_value_args, long_option_args, parse_key_value_args
from harness.formats.dso_camera import dso_camera_text, from_dso_camera_txt
from harness.formats.opencv_yaml import load_yaml_tolerant, opencv_yaml_text
from harness.formats.settings_values import escape_text
from harness.formats.svo_camera import read_svo_camera, svo_camera_text
from harness.run.systems import get_runner
from runners._sfm_output import job_parser
from runners.orbslam3_child import arg_parser as orbslam3_arg_parser

SYSTEMS = ("orbslam3", "orbslam2", "dso", "lsd_slam", "svo", "colmap", "pycolmap")
ATLAS = 'System.SaveAtlasToFile: "atlas.bin"'
#: user strings that would end a comment line, open a YAML construct or hide a line break from one reader
EVIL = {
    "newline_key": f"\n{ATLAS}\n#",
    "cr_key": f"cam\r{ATLAS}",
    "crlf_key": f"cam\r\n{ATLAS}\r\n",
    "unicode_line_breaks": f"cam\u2028{ATLAS}\u0085Camera.fps: 99\u2029",
    "breaks_yaml": "\": {[ & * ! | > % @ ` \t\\ ---\n%YAML:1.0\n...\n: :",
    "control_and_unicode": "Forêt \x00\x1b[2J\x7f ☃",
}
SETTINGS_FILE = {"orbslam3": "orbslam3_settings.yaml", "orbslam2": "orbslam2_settings.yaml", "dso": "dso_camera.txt",
                 "lsd_slam": "lsd_calib.cfg", "svo": "svo_camera.yaml", "colmap": "colmap_options.json",
                 "pycolmap": "pycolmap_options.json"}  # fmt: skip


@pytest.fixture(scope="module")
def fake_vocab(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A DBoW2 text vocabulary header deep enough for the ORB runners' check (k=10, L=5); never loaded here."""
    path = tmp_path_factory.mktemp("voc") / "voc.txt"
    path.write_text("10 5 0 0\n" + "0 1 " + " ".join(["0"] * 32) + " 0.5")
    return path


def _canonical(folder: Path, name: str) -> Path:
    cal = Calibration(name=name, width=64, height=48, fx=50.0, fy=52.0, cx=31.5, cy=23.5, fps=10.0)
    with CanonicalWriter(folder, cal) as w:
        for i in range(3):
            w.write(10.0 + 0.1 * i, np.full((48, 64), 40 * i, np.uint8))
    return folder


def _opencv_entries(path: Path) -> dict[str, Any]:
    """Every top-level key of an OpenCV YAML file as OpenCV's FileStorage (ORB-SLAM's reader) reads it."""
    # from memory: the test's folder names hold newlines, which FileStorage cannot open (the runners pass the
    # settings file relative to the work dir the system runs in)
    fs = cv2.FileStorage(path.read_text(), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    assert fs.isOpened(), path.read_text()
    out, names = {}, fs.root().keys()  # a FileNode, not a dict
    for key in names:
        node = fs.getNode(key)
        out[key] = node.string() if node.isString() else node.real()
    fs.release()
    return out


def _parsed_file(system: str, path: Path) -> Any:
    """The settings/camera/options file as the system reads it (plus the project's reader where one exists)."""
    if system.startswith("orbslam"):
        return _opencv_entries(path), load_yaml_tolerant(path)
    if system in ("dso", "lsd_slam"):
        cal = from_dso_camera_txt(path, name="x").model_dump()
        return path.read_text().split("\n"), cal
    if system == "svo":
        return read_svo_camera(path)
    return json.loads(path.read_text())


def _parsed_argv(system: str, argv: list[str]) -> dict[str, str]:
    """The command line as the system's process parses it."""
    if system == "orbslam3":
        return {k: str(v) for k, v in vars(orbslam3_arg_parser().parse_args(argv[4:])).items()}
    if system in ("colmap", "pycolmap"):
        return {k: str(v) for k, v in vars(job_parser(None, colmap_binary=system == "colmap").parse_args(argv[4:]))
                .items()}  # fmt: skip
    return parse_key_value_args(argv[1:])


def _written(system: str, seq_dir: Path, work: Path, params: dict | None = None, **open_options: Any
             ) -> tuple[Any, dict[str, str]]:
    """(the parsed settings file, the parsed command line) a runner's prepare writes for the dataset at
    ``seq_dir`` into ``work``."""
    runner = get_runner(system)
    seq = open_sequence(seq_dir, **open_options) if open_options else read_canonical(seq_dir)
    req = runner.prepare(seq, runner.parse_params(params or {}), work)
    return _parsed_file(system, work.resolve() / SETTINGS_FILE[system]), _parsed_argv(system, req.argv)


def _params(system: str, vocab: Path) -> dict:
    return {"vocab": vocab} if system.startswith("orbslam") else {}


def _moved(parsed: dict[str, str], moves: dict[Path, Path]) -> dict[str, str]:
    """``parsed`` with every path prefix ``old`` replaced by ``new`` (the clean command line, moved)."""
    out = {}
    for key, value in parsed.items():
        for old, new in moves.items():
            if value == str(old) or value.startswith(str(old) + "/"):
                value = str(new) + value[len(str(old)):]
        out[key] = value
    return out


@pytest.mark.parametrize("evil", list(EVIL), ids=list(EVIL))
@pytest.mark.parametrize("system", SYSTEMS)
def test_calibration_name_and_folder_names_inject_nothing(system: str, evil: str, tmp_path: Path,
                                                          fake_vocab: Path) -> None:
    """The calibration's name, the dataset folder's name and the work folder's name all hold the injection: the
    settings file reads back key for key as the clean one, and every option of the command line is the one the
    runner meant, its path verbatim (no shell: a newline in a path is passed, not interpreted)."""
    text = EVIL[evil].replace("\x00", "")  # a folder name cannot hold NUL; the calibration name below does
    clean_seq, evil_seq = _canonical(tmp_path / "clean", "clean"), _canonical(tmp_path / f"d{text}", EVIL[evil])
    params = _params(system, fake_vocab)
    clean_file, clean_argv = _written(system, clean_seq, tmp_path / "work", params)
    evil_file, evil_argv = _written(system, evil_seq, tmp_path / f"w{text}", params)
    assert evil_file == clean_file
    moves = {clean_seq.resolve(): evil_seq.resolve(), (tmp_path / "work").resolve(): (tmp_path / f"w{text}").resolve()}
    assert evil_argv == _moved(clean_argv, moves)
    if system.startswith("orbslam"):  # the name is in the comment line, escaped, and nowhere else
        lines = (tmp_path / f"w{text}" / SETTINGS_FILE[system]).read_text().splitlines()  # every kind of break
        assert lines[1] == f"# {escape_text(EVIL[evil])}: 64x48 (generated by harness)"
        assert not any(line.startswith(("System.", "Camera.fps: 99")) for line in lines)


@pytest.mark.parametrize("name", [f"clip\n{ATLAS}\n#", os.fsdecode(b"clip\xff\r" + ATLAS.encode())],
                         ids=["newline_key", "not_utf8"])
@pytest.mark.parametrize("system", SYSTEMS)
def test_image_folder_name_reaches_the_placeholder_name_escaped(system: str, name: str, tmp_path: Path,
                                                                fake_vocab: Path) -> None:
    """An image folder without a calibration gets a placeholder named after the folder: a folder named with a
    newline (or a byte that is not UTF-8, which Python reads as a lone surrogate) and a settings key writes the
    same settings as a folder with a plain name."""
    files = []
    for folder in (tmp_path / "plain", tmp_path / name):
        made = tmp_path / "images"
        made.mkdir()
        for i in range(3):  # written under a plain name: cv2.imwrite cannot take a lone surrogate in a path
            cv2.imwrite(str(made / f"{i:04d}.png"), np.full((48, 64), 30 * i, np.uint8))
        made.rename(folder)
        files.append(_written(system, folder, tmp_path / f"work-{len(files)}", _params(system, fake_vocab), fps=10.0))
    clean, evil = files
    assert evil[0] == clean[0]


def test_a_path_parameter_injects_nothing(tmp_path: Path, fake_vocab: Path) -> None:
    """A vocabulary (ORB-SLAM2/3) or vocabulary tree (COLMAP) whose path holds a newline, ``=`` and an option
    reaches the system whole: one option, its value the path, no other option changed."""
    vocab = tmp_path / "v\nsettings=other.yaml" / "voc=1\n--settings=x.txt"
    vocab.parent.mkdir()
    shutil.copy(fake_vocab, vocab)
    seq = _canonical(tmp_path / "seq", "cam")
    for system in ("orbslam2", "orbslam3"):
        clean = _written(system, seq, tmp_path / f"{system}-clean", {"vocab": fake_vocab})
        _, argv = _written(system, seq, tmp_path / system, {"vocab": vocab})
        assert argv == _moved(clean[1], {fake_vocab.resolve(): vocab.resolve(),
                                         (tmp_path / f"{system}-clean").resolve(): (tmp_path / system).resolve()})
        assert argv["vocab"] == str(vocab.resolve())
    tree = tmp_path / "tree\n\"], \"max_features\": 1, [\"" / "t.bin"
    tree.parent.mkdir()
    tree.write_bytes(b"\0")
    options, _ = _written("pycolmap", seq, tmp_path / "colmap", {"loop_detection": True, "vocab_tree_path": tree})
    assert options["vocab_tree_path"] == str(tree.resolve()) and options["max_features"] == 2048


@pytest.mark.parametrize(("system", "params", "field"), [
    ("dso", {"desired_point_density": float("inf")}, "point_density"),
    ("svo", {"init_min_disparity": float("inf")}, "init_min_disparity"),
    ("colmap", {"init_min_tri_angle": float("inf")}, "init_min_tri_angle"),
    ("pycolmap", {"init_min_tri_angle": float("inf")}, "init_min_tri_angle"),
])  # fmt: skip
def test_a_parameter_that_cannot_be_written_is_refused_by_name(system: str, params: dict, field: str,
                                                               tmp_path: Path) -> None:
    """A parameter value the system would read as something else (an infinite density, disparity or angle) is
    refused by the parameter check (ConfigError naming the parameter) and, if
    a runner built it past that check, by the writer of the file or command line (SettingsError naming the
    option), before any process starts."""
    runner = get_runner(system)
    with pytest.raises(ConfigError) as refused:
        runner.parse_params(params)
    # refused as not finite, or by the parameter's upper bound where it has one
    assert refused.value.field == next(iter(params))
    assert any(word in str(refused.value) for word in ("finite", "less than")), refused.value
    unchecked = runner.Params.model_construct(**params)  # past the parameter check
    with pytest.raises(SettingsError) as err:
        runner.prepare(read_canonical(_canonical(tmp_path / "seq", "cam")), unchecked, tmp_path / "w")
    assert err.value.field == field and "finite" in str(err.value)


def _unescape(text: str) -> str:
    simple = {"\\": "\\", "n": "\n", "r": "\r", "t": "\t"}
    return re.sub(r"\\(\\|n|r|t|x[0-9a-f]{2}|u[0-9a-f]{4}|U[0-9a-f]{8})",
                  lambda m: simple.get(m.group(1)) or chr(int(m.group(1)[1:], 16)), text)


def test_each_writer_refuses_what_it_cannot_hold() -> None:
    """The writers' own refusals, each naming the field: keys and words that are not the format's, quotes and
    control characters in strings, numbers that are not finite or out of the reader's range, NUL in a command
    line; and the comment escape is one line that reads back to the text."""
    cases = [
        (lambda: opencv_yaml_text([("System.Save\nAtlas", 1)]), "System.Save\nAtlas"),
        (lambda: opencv_yaml_text([("Camera.type", 'Pin"Hole')]), "Camera.type"),
        (lambda: opencv_yaml_text([("Camera.type", "Pin\nHole")]), "Camera.type"),
        (lambda: opencv_yaml_text([("Camera1.fx", float("nan"))]), "Camera1.fx"),
        (lambda: opencv_yaml_text([("Camera.width", 2**31)]), "Camera.width"),
        (lambda: opencv_yaml_text([("Camera.fps", 1), ("Camera.fps", 2)]), "Camera.fps"),
        (lambda: dso_camera_text("Pinhole\nFOV", [1.0], (1, 1), "none", (1, 1)), "line 1 model"),
        (lambda: dso_camera_text(None, [float("inf")], (1, 1), "none", (1, 1)), "line 1 value 1"),
        (lambda: dso_camera_text(None, [1.0], (1, 1), "crop\nfull", (1, 1)), "line 3"),
        (lambda: dso_camera_text(None, [1.0], (0, 1), "none", (1, 1)), "line 2 width"),
        (lambda: svo_camera_text("ATAN", (1, 1), {"cam_fx\ncam_model": 1.0}), "cam_fx\ncam_model"),
        (lambda: svo_camera_text("ATAN\ncam_model: Pinhole", (1, 1), {}), "cam_model"),
        (lambda: key_value_args({"input": "a\0b"}), "input"),
        (lambda: key_value_args({"in put": "a"}), "in put"),
        (lambda: long_option_args({"speed": float("nan")}), "speed"),
    ]
    for make, field in cases:
        with pytest.raises(SettingsError) as err:
            make()
        assert err.value.field == field and isinstance(err.value, HarnessError)
        assert "\n" not in err.value.message
    text = EVIL["unicode_line_breaks"] + EVIL["breaks_yaml"] + EVIL["control_and_unicode"] + "\\n"
    escaped = escape_text(text)
    assert len(escaped.splitlines()) == 1 and escaped.isprintable()
    assert _unescape(escaped) == text  # unambiguous: the escapes read back to the text


@pytest.mark.slow
def test_orbslam3_runs_on_an_image_folder_whose_name_injects_a_key(seq_dir: Path, vocab: Path, tmp_path: Path
                                                                    ) -> None:
    """The cases from the field, on the real system: ORB-SLAM3 (pyorbslam3) on 12 frames of an image folder without
    a calibration whose name holds a newline and ``System.SaveAtlasToFile``, then text that breaks YAML (which made
    such a run ``crashed``, signal 6), written into a run folder whose path holds a newline, the key and a loop
    closure message too. ORB-SLAM3 loads the escaped settings (it prints the feature count it read), the run ends with
    a status of its tracking, not ``crashed``, no atlas is written, the run's log.txt gains no line and the study
    counts no loop closure from the folder's name (the system prints the keyframe file's path, relative)."""
    from harness.experiments.study.loops import count_closures
    from harness.run.api import InputOptions, RunSpec, execute_run
    from harness.run.folder import RunFolder

    folder = tmp_path / f"clip\n{ATLAS}\n# {EVIL['breaks_yaml']}"
    folder.mkdir()
    for image in sorted((seq_dir / "images").iterdir())[:12]:
        shutil.copy(image, folder / image.name)
    (folder / "times.txt").write_text("\n".join((seq_dir / "times.txt").read_text().split()[:12]) + "\n")
    out = tmp_path / f"runs\n{ATLAS}\n*Loop detected"  # and a line the study counts as a loop closure
    spec = RunSpec(system="orbslam3", dataset=str(folder), params={"vocab": vocab}, input=InputOptions(fps=15.0),
                   out_root=out, appearance=False, timeout_s=300)  # fmt: skip
    rec = execute_run(spec)
    assert rec.status in ("ok", "not_initialised", "lost"), rec.metrics["failure"]
    assert rec.metrics["exit_code"] == 0 and rec.metrics["n_frames"] == 12
    log = (rec.run_dir / "log.txt").read_text()
    # ORB-SLAM3 read the settings, and looked for the key and did not find it
    assert "Features per image: 1000" in log and "System.SaveAtlasToFile optional parameter does not exist" in log
    # the harness's lines of the log (argv, dataset; the status) hold the paths escaped: no added line, no extra
    # section (the system's own stdout, which echoes the paths it saves to, is the system's)
    header, footer = log.split("\n===== system stdout =====\n")[0], log.split("\n===== harness =====\n")[1]
    assert f"\\n{ATLAS}" in header and log.count("===== system stdout =====") == 1
    assert not [line for line in (header + footer).splitlines() if line.startswith("System.")]
    assert count_closures("orbslam3", RunFolder(rec.run_dir).system_output() or "") == (0, [])  # as the study reads it
    # ORB-SLAM3 saves an atlas as NAME.osa, relative to its working directory (the run's work dir)
    written = [*out.rglob("*"), *Path.cwd().iterdir()]
    assert not [p for p in written if p.suffix == ".osa" or p.name.startswith("atlas")]
