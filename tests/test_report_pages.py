"""The report a researcher shares, built from a real sweep: orbslam3 at 150 and 1000 features, 2 repeats each, on
the blackout clip (the test clip with twelve frames covered in flat grey). At 150 features it never initialises;
at 1000 it tracks until the blackout and loses track there. Checked: the summary reads first and says the
verdicts with the numbers of verdicts.csv, each run has its page with its metrics, figures, the frames around its
loss, its log's tail and its files, every link resolves inside the folder (also once it is moved), and the report
and a run page pass the browser check at 1280 and 390 px."""

from __future__ import annotations

import csv
import html
import json
import re
import shutil
from dataclasses import replace
from pathlib import Path
from urllib.parse import unquote

import pytest
from _experiments_fixtures import BLACKOUT_FRAMES, blackout_dataset, write_experiment

from harness.experiments.document import fmt
from harness.experiments.report import summary, thumbs
from harness.experiments.report.build import COST_FILE, COST_FILES, ReportResult, cost_markdown, write_report
from harness.experiments.report.runpage import run_href
from harness.experiments.sweep.sweepdir import finished_runs, load_sweep_runs
from tests._browser import check_page, screenshots  # noqa: F401 - fixture: a test's screenshot folder

pytestmark = pytest.mark.slow

LOW, HIGH = "n_features=150", "n_features=1000"


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ReportResult]:
    from harness.experiments.sweep.run import run_sweep

    root = tmp_path_factory.mktemp("report-pages")
    exp = write_experiment(root / "exp.yaml", "report_pages", blackout_dataset(),
                           grid={"n_features": [150, 1000]}, repeats=2, rerun=True)  # fmt: skip
    result = run_sweep(exp, root / "sweep", workers=2, progress=False)
    assert result.executed == 4 and not result.errors, result.errors
    return root / "sweep", write_report(root / "sweep", root / "report")


def _text(page: Path) -> str:
    """The page's visible text, tags dropped and entities decoded, whitespace collapsed."""
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", page.read_text())))


def _refs(page: Path) -> list[str]:
    return [unquote(m) for m in re.findall(r'(?:href|src)="([^"]+)"', page.read_text())]


def test_summary_reads_first_with_the_verdicts_numbers(report: tuple[Path, ReportResult]) -> None:
    _, result = report
    page = result.html.read_text()
    order = [page.index(f'<h2 id="{h}">') for h in ("verdicts", "outliers_and_failures", "arms",
                                                   "pairwise_comparisons_arms_differing_in_one_factor")]
    assert order == sorted(order)
    text = _text(result.html)
    assert "Compared: 2 arms (1 system(s): orbslam3; varied: n_features) on 1 dataset(s) (trail_blackout80), " \
           "2 repeat(s) each: 4 of 4 planned runs finished." in text
    with result.verdicts.open() as fh:
        rows = {r["metric"]: r for r in csv.DictReader(fh) if r["family"] == "pairwise"}
    for metric in ("success_rate", "tracked_fraction"):
        row = rows[metric]
        said = (f"{metric}, orbslam3 on trail_blackout80: {HIGH} against {LOW}: ")
        assert said in text, metric
        sentence = text[text.index(said):].split(".", 3)
        assert f"p = {fmt(float(row['p']), 3)}" in ".".join(sentence)
    # two runs against two: the exact tests cannot go below 2 / C(4, 2) = 1/3, and the page says so
    assert "with 2 against 2 runs no test can give p below 0.33" in text
    tracked = rows["tracked_fraction"]
    assert tracked["verdict"] in text and float(tracked["p"]) == pytest.approx(1 / 3)


def test_failures_and_the_arms_table_link_every_run(report: tuple[Path, ReportResult]) -> None:
    sweep, result = report
    runs = finished_runs(load_sweep_runs(sweep))
    page = result.html.read_text()
    flags = page[page.index('id="outliers_and_failures"'):page.index('id="arms"')]
    for r in runs:
        href = run_href(r.record.run_id)
        assert (result.html.parent / href).is_file()
        assert f'href="{href}"' in flags, r.record.status  # every run failed here: each is named with its link
        assert page.count(f'href="{href}"') >= 3  # the failures, the arms table, the timeline grid
    statuses = {r.plan.arm_id.rsplit("/", 1)[-1]: r.record.status for r in runs}
    assert statuses == {LOW: "not_initialised", HIGH: "lost"}
    arms = _text(result.html)
    assert "orbslam3/trail_blackout80/n_features=150 r0 r1 not_initialised 2 0 (0, 0)" in arms


def test_disagreeing_repeats_are_flagged_first(report: tuple[Path, ReportResult]) -> None:
    """Two real runs of different outcome put in one arm: the arm is flagged with both values and both links."""
    sweep, result = report
    runs = finished_runs(load_sweep_runs(sweep))
    low = next(r for r in runs if LOW in r.plan.arm_id)
    high = next(r for r in runs if HIGH in r.plan.arm_id)
    assert summary.disagreeing_arms([low, replace(low, plan=replace(low.plan, repeat=1))]) == {}
    mixed = [high, replace(low, plan=replace(low.plan, arm_id=high.plan.arm_id))]
    assert set(summary.disagreeing_arms(mixed)) == {high.plan.arm_id}
    pages = {p.run_id: p for p in result.pages}
    sec = summary.flags_section(mixed, pages)
    flag = sec.html[0]
    assert flag.startswith('<p class="flag"><strong>Repeats disagree:</strong>')
    assert f"tracked {fmt(high.record.metrics['tracked_fraction'], 3)}" in flag and "tracked 0" in flag
    assert f'href="{run_href(high.record.run_id)}"' in flag and f'href="{run_href(low.record.run_id)}"' in flag


def test_run_page_shows_the_loss_its_frames_log_and_files(report: tuple[Path, ReportResult]) -> None:
    sweep, result = report
    run = next(r for r in finished_runs(load_sweep_runs(sweep)) if HIGH in r.plan.arm_id)
    page = result.html.parent / run_href(run.record.run_id)
    text = _text(page)
    m = run.record.metrics
    assert "Status lost" in text and f"{fmt(m['tracked_fraction'])}" in text and m["failure"] in text
    assert m["n_losses"] >= 1
    first_grey = min(BLACKOUT_FRAMES)
    assert f"(frame {first_grey} fed)" in text  # the loss is where the lens was covered
    # the correctness drawn is the run's own: the same count as metrics.json
    assert f"{m['n_correct']} of {m['n_frames']} correct" in text
    assets = page.with_suffix("")
    shots = sorted((assets / "frames").glob("*.jpg"))
    assert [int(p.stem.split("_")[1]) for p in shots] == [first_grey + o for o in thumbs.OFFSETS]
    import cv2

    for p in shots:
        assert p.read_bytes()[:2] == b"\xff\xd8" and cv2.imread(str(p)).shape[1] == thumbs.WIDTH_PX
    grey = cv2.imread(str(assets / "frames" / f"frame_{first_grey:05d}.jpg"))
    assert abs(float(grey.mean()) - 128) < 3  # the covered frame, as the system saw it
    run_dir = Path(run.record.run_dir)
    for name in ("config.yaml", "metrics.json", "recording.rrd"):
        assert (assets / name).read_bytes() == (run_dir / name).read_bytes(), name
    tail = (run_dir / "log.txt").read_text().splitlines()[-40:]
    assert (assets / "log_tail.txt").read_text().splitlines() == tail
    assert f"harness run --config runs/{assets.name}/config.yaml" in text
    assert f"rerun runs/{assets.name}/recording.rrd" in text


def test_folder_stands_on_its_own(report: tuple[Path, ReportResult], tmp_path: Path) -> None:
    """Every link and image of every page is relative and resolves inside the folder, also once it is moved."""
    _, result = report
    moved = tmp_path / "published"
    shutil.copytree(result.html.parent, moved)
    pages = [moved / "report.html", *sorted((moved / "runs").glob("*.html"))]
    assert len(pages) == 5
    for page in pages:
        refs = _refs(page)
        assert refs
        for ref in refs:
            assert not re.match(r"^[a-z]+:", ref) and not ref.startswith("/"), (page.name, ref)
            if ref.startswith("#"):
                assert f'id="{ref[1:]}"' in page.read_text(), ref
                continue
            target = (page.parent / ref).resolve()
            assert target.is_file() and moved.resolve() in target.parents, (page.name, ref)
        assert "<script" not in page.read_text() and "@import" not in page.read_text()
    cost = json.loads((moved / COST_FILE).read_text())
    files = [p for p in moved.rglob("*") if p.is_file() and p.name not in COST_FILES]
    assert cost["bytes"] == result.folder_bytes == sum(p.stat().st_size for p in files)
    assert cost["files"] == len(files) and cost["runs"] == 4 and sum(cost["bytes_by_part"].values()) == cost["bytes"]
    parts = cost["bytes_by_part"]
    assert parts["recordings"] == sum(p.stat().st_size for p in moved.rglob("recording.rrd")) > 0
    assert parts["runs"] + parts["recordings"] == sum(p.stat().st_size for p in (moved / "runs").rglob("*")
                                                      if p.is_file())
    assert (moved / "report_cost.md").read_text() == cost_markdown(cost)
    assert 0 < cost["write_s"] == result.write_s < 600


def test_report_and_run_page_in_the_browser(report: tuple[Path, ReportResult], screenshots: Path) -> None:  # noqa: F811
    sweep, result = report
    run = next(r for r in finished_runs(load_sweep_runs(sweep)) if HIGH in r.plan.arm_id)
    for page in (result.html, result.html.parent / run_href(run.record.run_id)):
        checked = check_page(page, widths=(1280, 390), screenshot_dir=screenshots)
        assert [w.width for w in checked.widths] == [1280, 390]
        assert all(w.scroll_width <= w.client_width for w in checked.widths)
        assert checked.n_images >= 2 and all(s.is_file() for s in checked.screenshots)


def test_the_shipped_report_cost_is_of_the_shipped_experiment(tmp_path: Path) -> None:
    """experiments/results/report_size/ holds the measure of the report of a whole sweep of
    experiments/report_size.yaml as it is now (every planned run in it), and its sentence renders from its numbers
    (the docs quote the sentence; tests/test_docs_results.py checks the copy)."""
    from harness.experiments.config import load_experiment

    repo = Path(__file__).resolve().parents[1]
    results = repo / "experiments" / "results" / "report_size"
    cost = json.loads((results / COST_FILE).read_text())
    exp = load_experiment(repo / "experiments" / "report_size.yaml")
    assert cost["experiment"] == exp.name and cost["runs"] == len(exp.plan(tmp_path)) == 12
    assert sum(cost["bytes_by_part"].values()) == cost["bytes"] > 0 and cost["write_s"] > 0
    assert (results / "report_cost.md").read_text() == cost_markdown(cost)
