"""`harness appearance run SOURCE...` and `harness appearance compare DIR...` end to end."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from _appearance_fixtures import translated_frames, write_sequence
from typer.testing import CliRunner

from harness.cli.main import app

runner = CliRunner()


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("appearance_sources")
    slow = write_sequence(root / "slow_pan", translated_frames(14, 120, 90, step=(1, 0), seed=3), np.arange(14) * 0.1)
    fast = write_sequence(root / "fast_pan", translated_frames(14, 120, 90, step=(6, 2), seed=4), np.arange(14) * 0.1)
    return slow.source.path, fast.source.path


def test_one_and_two_workers_write_the_same_tables(sources: tuple[Path, Path], tmp_path: Path) -> None:
    slow, fast = sources
    res = runner.invoke(app, ["appearance", "run", str(slow), str(fast), "--skip", "2", "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    assert "slow_pan: 12 frames" in res.output and "kl_divergence" in res.output
    res2 = runner.invoke(app, ["appearance", "run", str(slow), "--skip", "2", "--workers", "2", "--out", str(tmp_path / "b")])
    assert res2.exit_code == 0, res2.output
    a = (tmp_path / "a" / "slow_pan" / "appearance.csv").read_bytes()
    assert a == (tmp_path / "b" / "slow_pan" / "appearance.csv").read_bytes()
    summary = json.loads((tmp_path / "a" / "fast_pan" / "summary.json").read_text())
    assert summary["statistics"]["sift_matches"]["n"] == 11 and summary["settings"]["skip"] == 2


def test_fps_zero_keeps_every_frame_and_crop_is_applied(sources: tuple[Path, Path], tmp_path: Path) -> None:
    slow, _ = sources
    res = runner.invoke(app, ["appearance", "run", str(slow), "--fps", "0", "--skip", "0", "--crop", "bottom-half",
                              "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "slow_pan" / "summary.json").read_text())
    assert summary["n_frames"] == 14 and summary["settings"] == {"fps": None, "skip": 0, "crop": "bottom-half"}


def test_bad_option_is_refused(sources: tuple[Path, Path], tmp_path: Path) -> None:
    res = runner.invoke(app, ["appearance", "run", str(sources[0]), "--crop", "left-half", "--out", str(tmp_path)])
    assert res.exit_code != 0 and "left-half" in res.output


def test_compare_draws_figures_tables_and_distances(sources: tuple[Path, Path], tmp_path: Path) -> None:
    slow, fast = sources
    out = tmp_path / "runs"
    assert runner.invoke(app, ["appearance", "run", str(slow), str(fast), "--skip", "0", "--out", str(out)]).exit_code == 0
    report = tmp_path / "report"
    res = runner.invoke(app, ["appearance", "compare", str(out / "slow_pan"), str(out / "fast_pan"), str(out / "slow_pan"),
                              "--out", str(report)])
    assert res.exit_code == 0, res.output
    for name in ("fig3_primary.png", "fig4_secondary.png"):
        assert (report / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (report / "report.md").read_text()
    assert "| kl_divergence |" in md and "fast_pan" in md
    with (report / "distances.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8 * 3  # 8 statistics x 3 pairs
    same = [r for r in rows if r["statistic"] == "luminance" and r["dataset_a"].startswith("slow_pan")
            and r["dataset_b"].startswith("slow_pan")]
    assert len(same) == 1 and float(same[0]["ks_statistic"]) == 0.0 and float(same[0]["wasserstein"]) == 0.0
    moved = [r for r in rows if r["statistic"] == "sift_matches" and "fast_pan" in (r["dataset_a"], r["dataset_b"])]
    assert len(moved) == 2 and all(float(r["ks_statistic"]) > 0 for r in moved)


def test_compare_a_parent_directory_and_a_missing_one(sources: tuple[Path, Path], tmp_path: Path) -> None:
    slow, fast = sources
    out = tmp_path / "runs"
    assert runner.invoke(app, ["appearance", "run", str(slow), str(fast), "--skip", "0", "--out", str(out)]).exit_code == 0
    from harness.appearance.compare import compare_datasets
    from harness.errors import DatasetError

    report = compare_datasets([out], tmp_path / "r")
    assert report.datasets == ["fast_pan", "slow_pan"]
    with pytest.raises(DatasetError, match="no appearance table"):
        compare_datasets([tmp_path / "nothing"], tmp_path / "r2")


def test_compare_with_a_single_frame_dataset_has_empty_distances(sources: tuple[Path, Path], tmp_path: Path) -> None:
    from harness.appearance import AppearanceSettings, run_appearance
    from harness.appearance.compare import compare_datasets
    from harness.catalog.named import open_sequence

    seq = open_sequence(sources[0])
    run_appearance(seq.head(1), AppearanceSettings(skip=0), tmp_path / "one")
    run_appearance(seq, AppearanceSettings(skip=0), tmp_path / "all")
    report = compare_datasets([tmp_path / "one", tmp_path / "all"], tmp_path / "report")
    kl = [d for d in report.distances if d.statistic == "kl_divergence"]
    assert len(kl) == 1 and kl[0].n_a == 0 and kl[0].ks_statistic is None and kl[0].wasserstein is None
    lum = next(d for d in report.distances if d.statistic == "luminance")
    assert lum.n_a == 1 and lum.ks_statistic is not None
    assert (tmp_path / "report" / "fig3_primary.png").is_file()


def test_bad_appearance_csv_names_the_file(tmp_path: Path) -> None:
    from harness.appearance import read_appearance_csv
    from harness.errors import DatasetError

    bad = tmp_path / "appearance.csv"
    bad.write_text("index,timestamp,luminance\n0,0.0,0.5\n")
    with pytest.raises(DatasetError, match=r"appearance\.csv.*header"):
        read_appearance_csv(bad)
