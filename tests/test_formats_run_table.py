"""A report's runs.csv (harness.formats.run_table): written from run metrics, read back, rendered as the markdown
table that documents quote."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.errors import HarnessError
from harness.formats.run_table import read_run_table, run_row, run_table_markdown, write_run_table


def test_round_trip_and_markdown(tmp_path: Path) -> None:
    rows = [
        run_row("dso", "dso", "synthetic_trail", 0, {}, "ok",
                {"tracked_fraction": 0.9733, "correct_fraction": 0.9733, "ate_sim3_rmse": 0.00159, "runtime_s": 99.9,
                 "cpu_s": 27.6, "load_average": 1.2, "pacing": {"mode": "lockstep"}}),
        run_row("lsd", "lsd_slam", "synthetic_trail", 0, {}, "diverged",
                {"tracked_fraction": 1.0, "correct_fraction": 0.12, "ate_sim3_rmse": 1.64, "failure": "only 12%",
                 "scale_drift_pct_per_100m": float("nan"), "pacing": {"mode": "lockstep"}}),
        run_row("o2", "orbslam2", "synthetic_forest", 0, {"n_features": 3000}, "not_initialised",
                {"tracked_fraction": 0.0, "correct_fraction": 0.0, "ate_sim3_rmse": None}),
    ]  # fmt: skip
    path = write_run_table(tmp_path / "runs.csv", rows)
    back = read_run_table(path)
    assert [r.status for r in back] == ["ok", "diverged", "not_initialised"]
    assert back[0].correct_fraction == pytest.approx(0.9733) and back[0].pacing == "lockstep"
    assert back[1].scale_drift_pct_per_100m is None and back[1].failure == "only 12%"
    assert back[2].params == "n_features=3000" and back[2].ate_sim3_rmse is None
    md = run_table_markdown(back).splitlines()
    assert md[0] == "| system | `synthetic_trail` | `synthetic_forest` |"
    assert md[2] == "| dso | ok, tracked 0.973, correct 0.973, ATE 1.59 mm | - |"
    assert md[3] == "| lsd_slam | diverged, tracked 1.000, correct 0.120, ATE 1.64 m | - |"
    assert md[4] == "| orbslam2 (n_features=3000) | - | not_initialised, tracked 0.000, correct 0.000, ATE - |"


def test_a_file_that_is_not_a_run_table_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "runs.csv"
    bad.write_text("run,status\nx,ok\n")
    with pytest.raises(HarnessError, match="wrong header") as err:
        read_run_table(bad)
    assert err.value.file == str(bad)
    rows = [run_row("a", "dso", "d", 0, {}, "ok", {"tracked_fraction": 0.5})]
    write_run_table(bad, rows)
    bad.write_text(bad.read_text().replace("0.5", "half"))
    with pytest.raises(HarnessError, match="line 2"):
        read_run_table(bad)
