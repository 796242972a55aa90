"""Nightly regression with real orbslam3 runs: a baseline at 1000 ORB features, a rerun of the same configuration
(nothing flagged) and a degraded change (150 features) that the bands catch, through the CLI's exit code."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from _experiments_fixtures import clip_dataset, harness_env, write_experiment

from harness.errors import ExperimentError
from harness.experiments.nightly.baselines import MIGRATIONS, list_baselines, load_baseline
from harness.experiments.nightly.run import run_nightly
from harness.experiments.sweep.sweepdir import open_store

pytestmark = pytest.mark.slow

#: A clip on which 150 ORB features per image lose track that 1000 features keep (measured, see docs).
NIGHTLY_FRAMES = 70


@pytest.fixture(scope="module")
def dataset() -> str:
    return clip_dataset()


def test_missing_baseline_fails_before_running(tmp_path: Path) -> None:
    exp = write_experiment(tmp_path / "n.yaml", "nightly_missing", "synthetic_forest", params={"n_features": 1000})
    with pytest.raises(ExperimentError, match="no baseline named 'main'.*--update-baseline"):
        run_nightly(exp, "main", root=tmp_path / "root")
    assert not any((tmp_path / "root").glob("*/plan.json"))


def test_regression_detected_and_baseline_rerun_passes(tmp_path: Path, dataset: str) -> None:
    root = tmp_path / "nightly"
    good = write_experiment(tmp_path / "nightly.yaml", "nightly_test", dataset, params={"n_features": 1000},
                            repeats=3, frames=NIGHTLY_FRAMES)
    created = run_nightly(good, "main", root=root, update_baseline=True, workers=2)
    assert created.baseline_updated and not created.compared and not created.errors

    with open_store(root / "runs.sqlite") as store:
        baseline = load_baseline(store, "main")
        assert baseline is not None and len(baseline.runs) == 3
        assert baseline.system_versions["orbslam3"].startswith("pyorbslam3-")
        assert baseline.harness_version
        assert [name for name, _, n in list_baselines(store)] == ["main"]
        assert store.schema_version("experiments") == len(MIGRATIONS) and store.count() == 3

    rerun = run_nightly(good, "main", root=root, workers=2, junit_path=tmp_path / "pass.xml")
    verdicts = {(c.arm_id, c.metric): c.verdict for c in rerun.checks}
    assert ("orbslam3/trail_clip80/default", "tracked_fraction") in verdicts
    outside = [(c.metric, c.verdict, c.baseline_median, c.current_median, c.low, c.high)
               for c in rerun.checks if c.verdict != "pass"]
    assert not rerun.regressed, outside
    suite = ET.parse(tmp_path / "pass.xml").getroot()
    assert suite.get("failures") == "0" and int(suite.get("tests")) == len(rerun.checks)

    degraded = write_experiment(tmp_path / "nightly150.yaml", "nightly_test", dataset, params={"n_features": 150},
                                repeats=3, frames=NIGHTLY_FRAMES)
    cmd = [sys.executable, "-m", "harness", "nightly", str(degraded), "--baseline", "main", "--root", str(root),
           "--junit", str(tmp_path / "fail.xml"), "--workers", "2", "-q"]
    proc = subprocess.run(cmd, env=harness_env(), capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "regressed" in proc.stdout and "regressed against baseline 'main'" in proc.stderr
    suite = ET.parse(tmp_path / "fail.xml").getroot()
    failed = [c.get("name") for c in suite.iter("testcase") if c.find("failure") is not None]
    assert "tracked_fraction" in failed or "longest_tracked_fraction" in failed
    with open_store(root / "runs.sqlite") as store:
        assert store.count() == 9  # every night's runs are kept in the results database
