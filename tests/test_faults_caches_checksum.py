"""Fault matrix, caches that notice: every cache entry carries a checksum written with it
(harness.formats.entry_checksum); one changed or damaged on disk since is computed again with a warning (an
appearance table, a synthetic dataset, the default vocabulary, a video's timestamp pass) or, for a prepared copy of
the user's data, refused in one line with the command that prepares it again. An entry of an older harness, without
a checksum, is adopted once."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from harness.appearance import AppearanceSettings, cached_statistics
from harness.appearance.cache import cache_dir
from harness.appearance.pipeline import APPEARANCE_CSV
from harness.catalog.named import open_sequence
from harness.catalog.prepare import prepare_dataset
from harness.errors import DatasetError
from harness.formats import entry_checksum
from harness.formats.entry_checksum import CHECKSUM, checksum_path, verify_entry, write_checksum
from harness.run.api import RunSpec, execute_run
from harness.synth import make_params
from harness.synth.embedded import ensure_generated
from harness.vocab import default_vocabulary, default_vocabulary_path
from runners import registry
from tests._datasets_fixtures import write_euroc, write_video
from tests._run_fixtures import OracleRunner, write_tiny_sequence

PER_FRAME = AppearanceSettings(fps=None, skip=0)


def _params(frames: int = 4):
    return make_params("forest", frames=frames, fps=10.0, camera={"width": 160, "height": 120},
                       motion={"length_m": 1.0})  # fmt: skip


def _edit_cell(csv_path: Path, row: int, column: str, value: str) -> None:
    """Write ``value`` into one cell of a CSV table (row 0 = the first data row), keeping everything else."""
    lines = csv_path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row + 1].split(",")
    cells[header.index(column)] = value
    lines[row + 1] = ",".join(cells)
    csv_path.write_text("\n".join(lines) + "\n")


def test_checksum_records_images_by_size_and_other_files_by_content(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    entry = tmp_path / "entry"
    (entry / "images").mkdir(parents=True)
    (entry / "images" / "0.png").write_bytes(b"\x89PNG" + bytes(100))
    (entry / "times.txt").write_text("0.0\n0.1\n")
    (entry / "big.bin").write_bytes(bytes(range(256)) * 40)
    monkeypatch.setattr(entry_checksum, "FULL_HASH_BYTES", 4096)
    monkeypatch.setattr(entry_checksum, "EDGE_BYTES", 1024)
    records = json.loads(write_checksum(entry).read_text())["files"]
    assert records["images/0.png"] == {"size": 104}
    assert set(records["times.txt"]) == {"size", "sha256"} and set(records["big.bin"]) == {"size", "head_tail_sha256"}
    assert verify_entry(entry) is None
    (entry / "times.txt").write_text("0.0\n0.2\n")  # same size, other content
    assert verify_entry(entry) == "times.txt changed (its content differs from the checksum written with it)"
    (entry / "times.txt").write_text("0.0\n0.1\n")
    (entry / "images" / "0.png").write_bytes(b"\x89PNG" + bytes(50))
    assert verify_entry(entry) == "images/0.png changed size (104 -> 54 bytes)"
    (entry / "images" / "0.png").write_bytes(b"\x89PNG" + bytes(100))
    (entry / "images" / "1.png").write_bytes(b"x")
    assert verify_entry(entry) == "images/1.png was added"
    (entry / "images" / "1.png").unlink()
    (entry / "times.txt").unlink()
    assert verify_entry(entry) == "times.txt is missing"
    checksum_path(entry).write_text("{not json")
    assert "its checksum cannot be read" in str(verify_entry(entry))


def test_nan_written_into_a_cached_appearance_table_is_recomputed(tmp_path: Path, caplog,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The fault-matrix case: `nan` written over one frame's luminance in the cached appearance.csv. The next run
    notices (a warning naming the entry and the file), computes the table again, and its frames.csv has the
    frame's luminance."""
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)
    tiny = write_tiny_sequence(tmp_path / "tiny", n=12, width=96, height=72)
    spec = RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp_path / "runs")
    first = execute_run(spec)
    (entry,) = [p for p in (tmp_path / "cache" / "appearance").iterdir() if not p.name.startswith(".")]
    assert (entry / CHECKSUM).is_file()
    good = _frame_cell(first.run_dir, 5, "luminance")
    _edit_cell(entry / APPEARANCE_CSV, 5, "luminance", "nan")
    with caplog.at_level(logging.WARNING):
        second = execute_run(spec.model_copy(update={"repeat": 1}))
    assert _frame_cell(second.run_dir, 5, "luminance") == good != ""
    warned = [r.getMessage() for r in caplog.records if "appearance cache entry" in r.getMessage()]
    assert len(warned) == 1 and "changed on disk" in warned[0] and "appearance.csv changed" in warned[0]
    assert verify_entry(entry) is None  # the entry written again, with its checksum


def _frame_cell(run_dir: Path, row: int, column: str) -> str:
    lines = (run_dir / "frames.csv").read_text().splitlines()
    return lines[row + 1].split(",")[lines[0].split(",").index(column)]


def test_an_appearance_entry_without_a_checksum_is_adopted_once(tmp_path: Path, caplog) -> None:
    seq = open_sequence(write_tiny_sequence(tmp_path / "tiny", n=6, width=96, height=72))
    table = cached_statistics(seq, PER_FRAME, cache_root=tmp_path / "cache")
    entry = cache_dir(seq, PER_FRAME, tmp_path / "cache")
    (entry / CHECKSUM).unlink()  # as an older harness left it
    with caplog.at_level(logging.WARNING):
        again = cached_statistics(seq, PER_FRAME, cache_root=tmp_path / "cache")
    assert np.array_equal(again.values["luminance"], table.values["luminance"])
    assert any("adopted as it is" in r.getMessage() for r in caplog.records)
    assert (entry / CHECKSUM).is_file() and verify_entry(entry) is None


def test_a_damaged_synthetic_dataset_is_generated_again(tmp_path: Path, caplog) -> None:
    out = ensure_generated(_params(), tmp_path / "synthetic_a", workers=1)
    frame = sorted((out / "images").iterdir())[2]
    size, truth = frame.stat().st_size, (out / "groundtruth.tum").read_text()
    frame.write_bytes(frame.read_bytes()[: size // 2])  # cut short, as a full disk or a killed copy leaves it
    with caplog.at_level(logging.WARNING):
        assert ensure_generated(_params(), out, workers=1) == out
    assert frame.stat().st_size == size
    assert any("changed on disk since it was generated" in r.getMessage() and frame.name in r.getMessage()
               for r in caplog.records)
    (out / "groundtruth.tum").write_text(truth.replace("0.", "1.", 1))  # an edited reference, same size
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        ensure_generated(_params(), out, workers=1)
    assert (out / "groundtruth.tum").read_text() == truth
    assert any("groundtruth.tum changed" in r.getMessage() for r in caplog.records)


def test_a_changed_prepared_copy_is_refused_naming_the_command(tmp_path: Path) -> None:
    src = write_euroc(tmp_path / "dl" / "V1_01_easy", n=6)
    root = tmp_path / "data"
    out = prepare_dataset("euroc", src, root=root)
    assert (out / CHECKSUM).is_file() and len(open_sequence("euroc", root=root)) == 6
    times = out / "times.txt"
    times.write_text(times.read_text().replace("1", "2", 1))
    with pytest.raises(DatasetError) as err:
        open_sequence("euroc", root=root)
    assert "changed on disk since it was prepared (times.txt changed" in err.value.message
    assert err.value.hint == f"prepare it again: harness dataset prepare euroc --from {src} --overwrite"
    prepare_dataset("euroc", src, root=root, overwrite=True)
    assert len(open_sequence("euroc", root=root)) == 6


def test_a_changed_default_vocabulary_is_built_again(tmp_path: Path, caplog, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    frames = ensure_generated(_params(8), tmp_path / "frames", workers=1)
    path = default_vocabulary(images=[frames])
    assert checksum_path(path).is_file() and verify_entry(path) is None
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # cut short
    with caplog.at_level(logging.WARNING):
        assert default_vocabulary(images=[frames]) == path
    assert path.read_text() == text and verify_entry(path) is None
    assert any("changed on disk since it was built" in r.getMessage() for r in caplog.records)
    assert sorted(p.name for p in path.parent.iterdir()) == sorted(
        [f".{path.name}.lock", path.name, checksum_path(path).name])
    assert default_vocabulary_path() == path


def test_a_changed_video_timestamp_pass_is_scanned_again(tmp_path: Path, caplog,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    video = write_video(tmp_path / "v.mp4", n=8, fps=8.0)
    t = open_sequence(video).timestamps_s
    (scan,) = [p for p in (tmp_path / "cache" / "video_scans").glob("*.json") if not p.name.startswith(".")]
    assert verify_entry(scan) is None
    data = json.loads(scan.read_text())
    data["pts_ms"] = [p * 2 for p in data["pts_ms"]]  # valid JSON, wrong times
    scan.write_text(json.dumps(data))
    with caplog.at_level(logging.WARNING):
        again = open_sequence(video).timestamps_s
    assert np.allclose(again, t) and np.allclose(t, np.arange(8) / 8.0, atol=1e-3)
    assert any("scanning the video again" in r.getMessage() for r in caplog.records)
