"""The pipeline on real EuRoC frames and generated sequences: resampling, odd inputs, parallel == serial, cache."""

from __future__ import annotations

import itertools
import json
import logging
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _appearance_fixtures import CountingSource, translated_frames, write_sequence

from harness.appearance import (
    COLUMNS,
    AppearanceSettings,
    cache_key,
    cached_statistics,
    join_by_timestamp,
    kept_frames,
    read_appearance_csv,
    run_appearance,
)
from harness.appearance.parallel import plan_chunks
from harness.appearance.table import AppearanceTable
from harness.errors import ConfigError, DatasetError

EUROC = "data/euroc_v101_micro"


@pytest.fixture(scope="module")
def euroc(shared_dir: Path):
    from harness.catalog.named import open_sequence

    return open_sequence(shared_dir / EUROC)


@pytest.fixture(scope="module")
def moving(tmp_path_factory: pytest.TempPathFactory):
    """100 textured 160x120 frames at 20 Hz moving 2 px right, 1 px down per frame; frame 50 is black."""
    frames = translated_frames(100, 160, 120, step=(2, 1), seed=1)
    frames[50] = np.zeros_like(frames[50])
    return write_sequence(tmp_path_factory.mktemp("moving"), frames, 100.0 + np.arange(100) * 0.05)


def test_real_euroc_frames(euroc, tmp_path: Path) -> None:
    result = run_appearance(euroc, AppearanceSettings(), tmp_path)
    lines = result.appearance_csv.read_text().splitlines()
    assert lines[0] == "index,timestamp,luminance,luminance_change,contrast,contrast_change,kl_divergence,laplacian_var,sift_matches,reprojected_mse"
    table = result.table
    # 95 frames at 20 Hz, skip 30, resampled to 10 Hz: every other frame from index 30
    np.testing.assert_array_equal(table.index, np.arange(30, 95, 2))
    np.testing.assert_allclose(np.diff(table.timestamp_s), 0.1, atol=1e-3)
    first = lines[1].split(",")
    assert first[0] == "30" and first[3] == first[5] == first[6] == first[8] == first[9] == ""
    v = table.values
    assert np.all((v["luminance"] > 0.3) & (v["luminance"] < 0.8))
    assert np.all(v["laplacian_var"] > 100)
    # the camera moves ~2 cm in the clip: most SIFT features match and the homography explains the pair
    assert np.nanmedian(v["sift_matches"]) > 50 and np.nanmax(v["sift_matches"]) <= 101
    assert np.nanmax(v["reprojected_mse"]) < 1e-3
    assert np.nanmax(v["kl_divergence"]) < 0.05
    summary = json.loads(result.summary_json.read_text())
    assert summary["settings"] == {"fps": 10.0, "skip": 30, "crop": "none"}
    assert set(summary["conventions"]) >= {"kl_divergence", "laplacian_var", "sift_matches", "reprojected_mse"}
    lum = summary["statistics"]["luminance_change"]
    assert list(lum) == ["n", "median", "q1", "q3", "p5", "p95", "min", "max", "mean"] and lum["n"] == 32
    assert lum["median"] == pytest.approx(float(np.nanmedian(v["luminance_change"])))
    assert read_appearance_csv(result.appearance_csv).values["kl_divergence"].tobytes() == v["kl_divergence"].tobytes()


def test_real_euroc_crop_top_half(euroc) -> None:
    kept = kept_frames(euroc, AppearanceSettings(crop="top-half", skip=90))
    assert len(kept) == 3 and next(iter(kept)).image.shape == (240, 752)
    table = run_appearance(euroc, AppearanceSettings(crop="top-half", skip=90)).table
    assert len(table) == 3 and np.all(table.values["sift_matches"][1:] > 20)


def test_parallel_output_is_identical_to_serial(moving, tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    settings = AppearanceSettings(fps=None, skip=0)
    assert len(plan_chunks(100, 2)) == 4
    with caplog.at_level(logging.WARNING):
        serial = run_appearance(moving, settings, tmp_path / "serial", workers=1)
    parallel = run_appearance(moving, settings, tmp_path / "parallel", workers=2)
    assert serial.appearance_csv.read_bytes() == parallel.appearance_csv.read_bytes()
    assert serial.summary == parallel.summary
    t = serial.table
    assert len(t) == 100 and np.nanmin(t.values["sift_matches"][1:50]) > 30
    assert np.isnan(t.values["contrast"][50]) and serial.summary["n_contrast_undefined"] == 1
    assert np.isnan(t.values["contrast_change"][50]) and np.isnan(t.values["contrast_change"][51])
    assert any("contrast is undefined" in r.getMessage() for r in caplog.records)


def test_parallel_with_an_unpicklable_sequence_forks(moving, tmp_path: Path) -> None:
    cropped = moving.crop((0, 0, 120, 100)).head(40)  # a crop closure: cannot be pickled, so workers fork
    settings = AppearanceSettings(fps=None, skip=0)
    serial = run_appearance(cropped, settings, tmp_path / "s")
    parallel = run_appearance(cropped, settings, tmp_path / "p", workers=2)
    assert serial.appearance_csv.read_bytes() == parallel.appearance_csv.read_bytes() and len(serial.table) == 40


def test_chunks_cover_every_frame_once() -> None:
    for n in (1, 15, 16, 33, 100, 5000):
        chunks = plan_chunks(n, 2)
        assert chunks[0][0] == 0 and chunks[-1][1] == n
        assert all(a[1] == b[0] for a, b in itertools.pairwise(chunks))


def test_single_frame(moving) -> None:
    result = run_appearance(moving.head(1), AppearanceSettings(skip=0))
    assert len(result.table) == 1
    row = result.table.row(0)
    assert row["luminance"] is not None and row["luminance_change"] is None and row["sift_matches"] is None
    assert result.summary["statistics"]["kl_divergence"] == {
        "n": 0, "median": None, "q1": None, "q3": None, "p5": None, "p95": None, "min": None, "max": None, "mean": None
    }


def test_source_slower_than_10_fps_keeps_every_frame(tmp_path: Path) -> None:
    frames = translated_frames(12, 96, 72, step=(1, 1), seed=2)
    seq = write_sequence(tmp_path / "slow", frames, np.arange(12) * 0.2)  # 5 Hz
    table = run_appearance(seq, AppearanceSettings(skip=2)).table
    np.testing.assert_array_equal(table.index, np.arange(2, 12))


def test_resampling_a_fast_source_to_the_10_hz_grid(moving) -> None:
    # 20 Hz, skip 3: the grid starts at the first kept frame (index 3), nearest frames every 0.1 s
    kept = kept_frames(moving, AppearanceSettings(skip=3))
    np.testing.assert_array_equal(kept.source_indices, np.arange(3, 100, 2))


def test_skipping_everything_is_a_clear_error(moving) -> None:
    with pytest.raises(DatasetError, match="no frames left after skipping 200 of 100"):
        run_appearance(moving, AppearanceSettings(skip=200))


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match="skip"):
        AppearanceSettings.from_options(skip=-1)
    with pytest.raises(ConfigError, match="colour"):
        AppearanceSettings.from_options(colour=True)
    assert AppearanceSettings.from_options(fps=None).fps is None


def test_cache_hit_does_not_recompute(moving, tmp_path: Path) -> None:
    counting = CountingSource(moving.source)
    seq = replace(moving, source=counting).head(12)
    settings = AppearanceSettings(fps=None, skip=0)
    first = cached_statistics(seq, settings, cache_root=tmp_path)
    assert counting.frames_read == 12
    key = cache_key(seq, settings)
    assert (tmp_path / "appearance" / key / "appearance.csv").is_file()
    assert not [p for p in (tmp_path / "appearance").iterdir() if p.name.startswith(".") and p.is_dir()]  # no temp
    second = cached_statistics(seq, settings, cache_root=tmp_path)
    assert counting.frames_read == 12  # read from the cache: no frame decoded again
    for name in first.values:
        assert first.values[name].tobytes() == second.values[name].tobytes()
    assert cache_key(seq, AppearanceSettings(fps=None, skip=1)) != key
    assert cache_key(seq.head(11), settings) != key


class _SlowSource(CountingSource):
    """Decodes like CountingSource but takes 20 ms a frame, so two first uses surely overlap."""

    def read(self, indices: np.ndarray):
        for item in super().read(indices):
            time.sleep(0.02)
            yield item


def test_concurrent_first_uses_compute_the_table_once(moving, tmp_path: Path) -> None:
    settings = AppearanceSettings(fps=None, skip=0)
    sources = [_SlowSource(moving.source) for _ in range(2)]
    start = threading.Barrier(2)
    tables: list[AppearanceTable] = []

    def first_use(source: CountingSource) -> None:
        start.wait()
        tables.append(cached_statistics(replace(moving, source=source).head(12), settings, cache_root=tmp_path))

    threads = [threading.Thread(target=first_use, args=(s,)) for s in sources]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert len(tables) == 2
    assert sorted(s.frames_read for s in sources) == [0, 12]  # one computed, the other waited and read it
    for name in tables[0].values:
        assert tables[0].values[name].tobytes() == tables[1].values[name].tobytes()


def test_cache_entry_of_the_older_layout_is_replaced(moving, tmp_path: Path) -> None:
    seq = moving.head(4)
    settings = AppearanceSettings(fps=None, skip=0)
    old = tmp_path / "appearance" / cache_key(seq, settings)
    old.mkdir(parents=True)
    (old / "frames.csv").write_text("index,timestamp\n")  # the table's name before it became appearance.csv
    table = cached_statistics(seq, settings, cache_root=tmp_path)
    assert len(table) == 4 and (old / "appearance.csv").is_file() and not (old / "frames.csv").exists()


def test_cache_defaults_to_harness_cache(moving, harness_cache: Path) -> None:
    seq = moving.head(3)
    cached_statistics(seq, AppearanceSettings(fps=None, skip=0))
    assert (harness_cache / "appearance" / cache_key(seq, AppearanceSettings(fps=None, skip=0)) / "appearance.csv").is_file()


def test_join_by_timestamp_is_an_as_of_join() -> None:
    nan = np.nan
    table = AppearanceTable(
        index=np.array([30, 32, 34]),
        timestamp_s=np.array([1.0, 1.1, 1.2]),
        values={name: np.array([nan, 2.0, 3.0]) if name == "luminance_change" else np.array([1.0, 2.0, 3.0])
                for name in COLUMNS[2:]},
    )
    joined = join_by_timestamp(table, np.array([0.5, 1.0, 1.05, 1.1 - 1e-9, 1.2, 9.0]))
    np.testing.assert_array_equal(joined.index, [-1, 30, 30, 32, 34, 34])
    np.testing.assert_array_equal(joined.values["luminance"], [nan, 1.0, 1.0, 2.0, 3.0, 3.0])
    rows = joined.rows()
    assert rows[0]["index"] is None and rows[0]["luminance"] is None
    assert rows[1]["luminance_change"] is None and rows[3]["sift_matches"] == 2


def test_every_frame_table_joins_each_frame_to_itself(moving, tmp_path: Path) -> None:
    seq = moving.head(5)
    table = cached_statistics(seq, AppearanceSettings(fps=None, skip=0), cache_root=tmp_path)
    joined = join_by_timestamp(table, seq.timestamps_s)
    np.testing.assert_array_equal(joined.index, np.arange(5))


def test_parallel_equals_serial_across_unreadable_overlap_frames(moving, tmp_path: Path) -> None:
    import shutil

    from harness.datasets.canonical import read_canonical

    root = tmp_path / "corrupt"
    shutil.copytree(moving.source.path, root)
    for i in (24, 48, 49):  # the overlap frame of chunk 2 (starts at 25) and both frames before chunk 3 (starts at 50)
        (root / "images" / f"{i:06d}.png").write_bytes(b"not a png")
    seq = read_canonical(root).allow_unreadable()
    settings = AppearanceSettings(fps=None, skip=0)
    serial = run_appearance(seq, settings, tmp_path / "s")
    parallel = run_appearance(seq, settings, tmp_path / "p", workers=2)
    assert len(serial.table) == 97 and 24 not in serial.table.index
    assert not np.isnan(serial.table.values["kl_divergence"][serial.table.index == 50][0])  # paired with frame 47
    assert serial.appearance_csv.read_bytes() == parallel.appearance_csv.read_bytes()


def test_cache_is_not_served_for_a_regenerated_dataset(tmp_path: Path) -> None:
    """Same path, same timestamps, new images (a dataset regenerated in place): the cache must recompute."""
    import os

    import numpy as np

    from harness.appearance import AppearanceSettings, cached_statistics
    from harness.calibration import Calibration
    from harness.datasets.canonical import CanonicalWriter, read_canonical

    cal = Calibration(width=64, height=48, fx=50, fy=50, cx=31.5, cy=23.5)

    def write(level: int) -> None:
        with CanonicalWriter(tmp_path / "seq", cal) as w:
            for i in range(4):
                w.write(i * 0.1, np.full((48, 64), level + 10 * i, np.uint8))

    settings = AppearanceSettings(fps=None, skip=0)
    write(50)
    first = cached_statistics(read_canonical(tmp_path / "seq"), settings, cache_root=tmp_path / "cache")
    for f in (tmp_path / "seq" / "images").iterdir():  # an old mtime, so the rewrite surely changes it
        os.utime(f, ns=(0, 0))
    first_again = cached_statistics(read_canonical(tmp_path / "seq"), settings, cache_root=tmp_path / "cache")
    write(120)
    second = cached_statistics(read_canonical(tmp_path / "seq"), settings, cache_root=tmp_path / "cache")
    assert abs(first.rows()[0]["luminance"] - 50 / 255) < 1e-9
    assert abs(first_again.rows()[0]["luminance"] - 50 / 255) < 1e-9
    assert abs(second.rows()[0]["luminance"] - 120 / 255) < 1e-9
