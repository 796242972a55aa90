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
from harness.experiments.nightly.baselines import BandCheck
from harness.experiments.nightly.history import load_history
from harness.experiments.nightly.page import write_history
from harness.experiments.nightly.run import NightlyResult
from harness.experiments.sweep.sweepdir import open_store
from tests._browser import check_page
from tests._nightly_fixtures import NIGHTLY_ARM, NIGHTLY_REPEATS, ThreeNights

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("three_nights")]  # one worker builds the nights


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


def _store_nights(root: Path, n_nights: int) -> list[str]:
    """``n_nights`` nights of one arm in a real results database, as ``run_nightly`` records them: night 0 the
    baseline (tracked 0.9 in its 2 runs), then reruns with the nightly's own band check; night 5 regresses
    (tracked 0.5), night 9 improves its ATE, night 11 misses it. Only night 3's report is still on disk."""
    from harness.experiments.config import Direction, RegressionConfig
    from harness.experiments.nightly.baselines import NightlyRun
    from harness.experiments.nightly.history import record_night
    from harness.experiments.nightly.run import judge, metric_band
    from harness.run.model import RunRecord

    cfg, names = RegressionConfig(), []
    base_tracked, base_ate = [0.9, 0.9], [0.02, 0.021]
    with open_store(root / "runs.sqlite") as store:
        for i in range(n_nights):
            name = f"202612{i + 1:02d}T021700Z"
            names.append(name)
            tracked = 0.5 if i == 5 else 0.9
            ate = 0.002 if i == 9 else math.nan if i == 11 else 0.02
            runs = []
            for repeat in range(2):
                metrics = {"tracked_fraction": tracked} | ({} if math.isnan(ate) else {"ate_sim3_rmse": ate})
                record = RunRecord(run_id=f"{name}-{repeat}", key=f"{name}-{repeat}", run_dir=root / name / str(repeat),
                                   status="ok", metrics=metrics, params={}, system="orbslam3", dataset="clip",
                                   repeat=repeat, created_at=float(i))  # fmt: skip
                store.add(record)
                runs.append(NightlyRun(NIGHTLY_ARM, repeat, record.run_id, "ok", metrics))
            checks = []
            if i > 0:
                for metric, base, value, direction in (("tracked_fraction", base_tracked, tracked, Direction.higher),
                                                       ("ate_sim3_rmse", base_ate, ate, Direction.lower)):  # fmt: skip
                    band = metric_band(base, metric, cfg)
                    assert band is not None
                    checks.append(BandCheck(NIGHTLY_ARM, metric, direction.value, 2, 2, band.centre, value, band.low,
                                             band.high, judge(value, band, direction)))  # fmt: skip
            report = f"{name}/report/report.html"
            if i == 3:
                (root / report).parent.mkdir(parents=True)
                (root / report).write_text("<!doctype html><title>report</title>")
            record_night(store, name, experiment="nightly_test", baseline="main", runs=runs, checks=checks,
                         compared_with=1 if i else None, saved_as=None if i else 1, report=report, n_errors=0)  # fmt: skip
    return names


def test_many_nights_from_the_store_alone_mark_each_verdict_and_link_only_kept_reports(
    tmp_path: Path, screenshots: Path
) -> None:
    names = _store_nights(tmp_path, 14)
    result = write_history(tmp_path)
    assert result.n_nights == 14
    assert result.regressions[(NIGHTLY_ARM, "tracked_fraction")] == [names[5]]
    assert result.regressions[(NIGHTLY_ARM, "ate_sim3_rmse")] == [names[11]]  # missing counts as a regression
    with open_store(tmp_path / "runs.sqlite") as store:
        history = load_history(store)
    assert [c.verdict for c in history.nights[9].checks] == ["pass", "improved"]
    text = result.html.read_text()
    assert text.count('class="regressed"') == 2  # nights 5 and 11
    assert text.count("<a href=") == 1 and f'href="../{names[3]}/report/report.html"' in text
    assert text.count("<td>not kept</td>") == 13
    check = check_page(result.html, screenshot_dir=screenshots)  # 14 nights still fit both widths
    assert check.n_images == len(result.figures) == 3  # success rate, tracked fraction, ATE
