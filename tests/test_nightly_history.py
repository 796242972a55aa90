"""The nightly history page from real nightly runs (the three nights of tests/_nightly_fixtures.py, orbslam3 on the
70-frame trail clip, 3 repeats a night): the baseline night at 1000 ORB features, a rerun of it, and a third night
with 150 features, the injected regression (through the CLI). The page marks the regression where it happened, shows the band each night was judged by,
links every night to its report, and passes the browser check at 1280 and 390 px."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from harness.errors import ExperimentError
from harness.experiments.nightly.history import load_history
from harness.experiments.nightly.page import write_history
from harness.experiments.nightly.run import NightlyResult
from harness.experiments.sweep.sweepdir import open_store
from tests._browser import check_page
from tests._nightly_fixtures import NIGHTLY_ARM, NIGHTLY_REPEATS, ThreeNights

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def nights(three_nights: ThreeNights) -> tuple[Path, list[NightlyResult]]:
    """The nightly root of the three shared nights and the results of the first two (the third ran in the CLI)."""
    proc = three_nights.degraded
    assert proc.returncode == 1, proc.stdout + proc.stderr
    history_line = re.search(r"^history: (.+)$", proc.stdout, re.M)
    assert history_line and Path(history_line.group(1)) == three_nights.root / "history" / "index.html", proc.stdout
    return three_nights.root, [three_nights.created, three_nights.rerun]


def test_the_store_holds_every_night_with_the_checks_it_was_judged_by(nights: tuple[Path, list[NightlyResult]]) -> None:
    root, (first, second) = nights
    with open_store(root / "runs.sqlite") as store:
        history = load_history(store)
    assert [n.name for n in history.nights[:2]] == [first.sweep_dir.name, second.sweep_dir.name]
    assert len(history.nights) == 3
    base, rerun, bad = history.nights
    assert base.compared_with is None and base.saved_as is not None and not base.checks
    assert rerun.compared_with == base.saved_as and rerun.saved_as is None
    assert all(len(n.runs) == NIGHTLY_REPEATS for n in history.nights)
    # the rerun's checks are those the nightly printed, band for band
    stored = {(c.arm_id, c.metric): (c.low, c.high, c.current_median, c.verdict) for c in rerun.checks}
    judged = {(c.arm_id, c.metric): (c.low, c.high, c.current_median, c.verdict) for c in second.checks}
    assert stored.keys() == judged.keys() and stored
    for key, values in judged.items():
        assert all(a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(stored[key][:3], values[:3])), key
        assert stored[key][3] == values[3]
    assert not rerun.verdicts("regressed")
    assert {c.metric for c in bad.verdicts("regressed")} >= {"tracked_fraction", "success_rate"}
    # each night's run metrics are the store's own rows
    for run in bad.runs:
        assert store_value(root, run.run_id) == run.metrics["tracked_fraction"]


def store_value(root: Path, run_id: str) -> float:
    with open_store(root / "runs.sqlite") as store:
        record = store.get(run_id)
    assert record is not None
    return float(record.metrics["tracked_fraction"])


def test_the_page_marks_the_regression_and_links_every_night_to_its_report(
    nights: tuple[Path, list[NightlyResult]],
) -> None:
    root, (first, second) = nights
    with open_store(root / "runs.sqlite") as store:
        bad = load_history(store).nights[-1]
    page = root / "history" / "index.html"
    text = page.read_text()
    arm = NIGHTLY_ARM
    # the figures mark the third night only, on the metrics it regressed
    result = write_history(root)
    assert result.html == page and result.n_nights == 3
    assert result.regressions[(arm, "tracked_fraction")] == [bad.name]
    assert result.regressions[(arm, "success_rate")] == [bad.name]
    assert all(first.sweep_dir.name not in v and second.sweep_dir.name not in v for v in result.regressions.values())
    assert all(p.is_file() and p.stat().st_size > 5000 for p in result.figures)
    # the nights' table: the regressed night's row is marked and names its metrics; every night links its report
    row = re.search(rf'<tr id="night-{re.escape(bad.name)}" class="regressed">(.*?)</tr>', text)
    assert row and re.search(r"<td>orbslam3/trail_clip80/default: success_rate, tracked_fraction, .*init_frame \(missing\)",
                             row.group(1)), row and row.group(1)
    for night in (first.sweep_dir.name, second.sweep_dir.name, bad.name):
        assert f'href="../{night}/report/report.html"' in text
        assert (root / night / "report" / "report.html").is_file()
    assert text.count('class="regressed"') == 1
    assert "Regressed on the latest night: " in text and "Each small blue dot is one run" in text
    assert "http://" not in text and "https://" not in text  # nothing loaded from the network


def test_the_history_page_passes_the_browser_check(nights: tuple[Path, list[NightlyResult]], screenshots: Path) -> None:
    root, _ = nights
    result = check_page(root / "history" / "index.html", widths=(1280, 390), screenshot_dir=screenshots)
    assert result.n_images == len(list((root / "history" / "figures").glob("*.png")))
    assert len(result.linked_files) >= 3 + result.n_images  # three reports and every figure
    assert [w.width for w in result.widths] == [1280, 390]


def test_no_history_without_a_night(tmp_path: Path) -> None:
    with pytest.raises(ExperimentError, match="no results database"):
        write_history(tmp_path)
    with open_store(tmp_path / "runs.sqlite"):
        pass
    with pytest.raises(ExperimentError, match="no recorded night"):
        write_history(tmp_path)
