"""Nightly regression with real orbslam3 runs (the three nights of tests/_nightly_fixtures.py): a baseline at 1000
ORB features, a rerun of the same configuration (nothing flagged) and a degraded change (150 features) that the
bands catch, through the CLI's exit code."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from _experiments_fixtures import write_experiment

from harness.errors import ExperimentError
from harness.experiments.nightly.baselines import MIGRATIONS, list_baselines, load_baseline
from harness.experiments.nightly.run import run_nightly
from harness.experiments.sweep.sweepdir import open_store
from tests._nightly_fixtures import NIGHTLY_ARM, NIGHTLY_REPEATS, ThreeNights

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("three_nights")]  # one worker builds the nights


def test_missing_baseline_fails_before_running(tmp_path: Path) -> None:
    exp = write_experiment(tmp_path / "n.yaml", "nightly_missing", "synthetic_forest", params={"n_features": 1000})
    with pytest.raises(ExperimentError, match="no baseline named 'main'.*--update-baseline"):
        run_nightly(exp, "main", root=tmp_path / "root")
    assert not any((tmp_path / "root").glob("*/plan.json"))


def test_regression_detected_and_baseline_rerun_passes(three_nights: ThreeNights) -> None:
    root, tmp = three_nights.root, three_nights.tmp
    created = three_nights.created
    assert created.baseline_updated and not created.compared and not created.errors

    with open_store(root / "runs.sqlite") as store:
        baseline = load_baseline(store, "main")
        assert baseline is not None and len(baseline.runs) == NIGHTLY_REPEATS
        assert baseline.system_versions["orbslam3"].startswith("pyorbslam3-")
        assert baseline.harness_version
        assert [name for name, _, n in list_baselines(store)] == ["main"]
        assert baseline.sweep_dir == str(created.sweep_dir)

    rerun = three_nights.rerun
    verdicts = {(c.arm_id, c.metric): c.verdict for c in rerun.checks}
    assert (NIGHTLY_ARM, "tracked_fraction") in verdicts
    outside = [(c.metric, c.verdict, c.baseline_median, c.current_median, c.low, c.high)
               for c in rerun.checks if c.verdict != "pass"]
    assert not rerun.regressed, outside
    suite = ET.parse(tmp / "pass.xml").getroot()
    assert suite.get("failures") == "0" and int(suite.get("tests")) == len(rerun.verdicts) == len(rerun.checks)

    proc = three_nights.degraded  # 150 features through the CLI
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "regressed" in proc.stdout and "regressed against baseline 'main'" in proc.stderr
    suite = ET.parse(tmp / "fail.xml").getroot()
    failed = [c.get("name") for c in suite.iter("testcase") if c.find("failure") is not None]
    assert "tracked_fraction" in failed or "longest_tracked_fraction" in failed
    with open_store(root / "runs.sqlite") as store:
        assert store.count() == 3 * NIGHTLY_REPEATS  # every night's runs are kept in the results database
        assert store.schema_version("experiments") == len(MIGRATIONS)
