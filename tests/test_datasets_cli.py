"""The dataset commands through the real CLI entry point (subprocess: exit codes and one-line errors)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _datasets_fixtures import RangeServer, write_euroc, write_video, zip_tree


def run(args: list[str], data_root: Path, **env: str) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "HARNESS_DATA": str(data_root), "COLUMNS": "200", **env}
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], capture_output=True, text=True, env=full_env, timeout=120
    )


def test_datasets_table_and_info_json(tmp_path: Path, shared_dir: Path) -> None:
    out = run(["datasets"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert "sfu_forest" in out.stdout and "not prepared" in out.stdout and "synthetic_trail" in out.stdout
    root = shared_dir / "data" / "euroc_v101_micro"
    info = run(["dataset", "info", str(root), "--json"], tmp_path)
    assert info.returncode == 0, info.stderr
    data = json.loads(info.stdout)
    assert data["format"] == "euroc" and data["frames"] == 95 and data["width"] == 752
    assert data["ground_truth_poses"] == 2895 and data["gps_fixes"] is None
    assert data["duration_s"] == pytest.approx(4.7, abs=1e-3)
    text = run(["dataset", "info", str(root)], tmp_path)
    assert "frames:        95" in text.stdout and "radtan" in text.stdout


def test_errors_are_one_line_and_nonzero(tmp_path: Path) -> None:
    out = run(["dataset", "info", "no_such_dataset"], tmp_path)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown dataset 'no_such_dataset'" in lines[0] and "sfu_forest" in lines[0]
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video at all" * 50)
    out = run(["dataset", "info", str(bad)], tmp_path)
    assert out.returncode == 2 and "video cannot be opened" in out.stderr and "Traceback" not in out.stderr
    out = run(["dataset", "fetch", "kitti"], tmp_path)
    assert out.returncode == 2 and "no download URL" in out.stderr


def test_prepare_with_progress_then_info(tmp_path: Path) -> None:
    video = write_video(tmp_path / "bebop.avi", n=5, fps=30.0, fourcc="MJPG")
    cal = tmp_path / "cal.yaml"
    cal.write_text("name: mine\nwidth: 64\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\nfps: 30\n")
    data = tmp_path / "data"
    out = run(["dataset", "prepare", "bebop_indoor", "--from", str(video), "--calibration", str(cal)], data)
    assert out.returncode == 0, out.stderr
    assert f"prepared bebop_indoor: {data / 'bebop_indoor'}" in out.stdout
    info = json.loads(run(["dataset", "info", "bebop_indoor", "--json"], data).stdout)
    assert info["frames"] == 5 and info["format"] == "canonical" and info["calibration"]["name"] == "mine"
    assert info["environment"] == "structured_indoor"  # the catalog entry's: an office
    text = run(["dataset", "info", "synthetic_street"], data).stdout
    assert "environment:   structured_outdoor" in text and "prepared:      no" in text


def test_fetch_from_loopback_mirror_and_unreachable(tmp_path: Path) -> None:
    archive = zip_tree(write_euroc(tmp_path / "src" / "V1_01_easy", n=3), tmp_path / "V1_01_easy.zip")
    srv = RangeServer(archive.read_bytes(), "V1_01_easy.zip")
    data = tmp_path / "data"
    try:
        out = run(["dataset", "fetch", "euroc"], data, HARNESS_DATASET_MIRROR=srv.base + "/mirror")
    finally:
        srv.close()
    assert out.returncode == 0, out.stderr
    assert srv.requests[0][0] == "/mirror/V1_01_easy.zip"
    assert (data / "euroc" / "times.txt").read_text().count("\n") == 3
    out = run(
        ["dataset", "fetch", "euroc", "--timeout", "1"],
        tmp_path / "data2",
        HARNESS_DATASET_MIRROR="http://127.0.0.1:9/",
    )
    assert out.returncode == 2 and "cannot reach 127.0.0.1:9 within 1 s" in out.stderr
