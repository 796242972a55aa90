"""The CLI's tables fit the output without cutting their key columns, in an 80-column terminal and in a pipe, and
the commands' help and usage errors agree with the commands (the real entry point, in a subprocess)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from harness.catalog.named import CATALOG
from harness.cli.tables import PIPE_WIDTH, Col, fit_widths, print_table
from harness.run.api import RunRecord
from harness.run.store import ResultsStore
from runners.registry import SYSTEMS

STATUSES = ("ok", "not_initialised", "crashed")


def harness(*args: str, columns: int | None, **env: str) -> subprocess.CompletedProcess:
    """The real CLI with its output to a pipe: ``columns`` sets COLUMNS (rich's console width), None leaves the
    width to the pipe rule."""
    full = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")} | env
    if columns is not None:
        full["COLUMNS"] = str(columns)
    return subprocess.run([sys.executable, "-m", "harness.cli.main", *args], capture_output=True, text=True,
                          env=full, timeout=120)  # fmt: skip


def widest(text: str) -> int:
    return max(len(line.rstrip()) for line in text.splitlines())


@pytest.fixture(scope="module")
def store_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("tables")
    with ResultsStore.under(root) as store:
        for i, status in enumerate(STATUSES):
            store.add(RunRecord(
                run_id=f"20261216T10355{i}-1e8d780d-r{i}-f3ce", key=f"1e8d780d{i}", run_dir=root / str(i),
                status=status, system="orbslam3", dataset="synthetic_trail_long", repeat=i, created_at=1000.0 + i, params={},
                metrics={"tracked_fraction": 0.5, "ate_sim3_rmse": 0.0121, "ate_coverage": 0.993, "n_losses": 3,
                         "runtime_s": 1234.5},
            ))  # fmt: skip
    return root


@pytest.mark.parametrize("columns", [80, None])
def test_results_table_never_cuts_run_system_dataset_status(store_root: Path, columns: int | None) -> None:
    r = harness("results", "--out", str(store_root), columns=columns)
    assert r.returncode == 0, r.stderr
    assert widest(r.stdout) <= (columns or PIPE_WIDTH), r.stdout
    for i, status in enumerate(STATUSES):
        (row,) = [line for line in r.stdout.splitlines() if f"1e8d780d-r{i}-f3ce" in line]
        assert row.split()[:4] == [f"1e8d780d-r{i}-f3ce", "orbslam3", "synthetic_trail_long", status], r.stdout
    assert "…" not in r.stdout
    if columns == 80:  # what did not fit is hidden whole and named
        assert "hidden to fit 80 columns: " in r.stdout and "time s" not in r.stdout.splitlines()[2]


@pytest.mark.parametrize("columns", [80, None])
def test_systems_table_never_cuts_name_ready_backends(tmp_path: Path, columns: int | None) -> None:
    r = harness("systems", columns=columns, DOCKER_HOST=f"unix://{tmp_path}/none.sock", PATH="/usr/bin:/bin")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    table = lines[: next(i for i, line in enumerate(lines) if "(" in line)]
    assert widest("\n".join(table)) <= (columns or PIPE_WIDTH), r.stdout
    for name, cls in SYSTEMS.items():
        (row,) = [line for line in table if line.split()[:1] == [name]]
        cells = row.split()
        assert cells[1] in ("yes", "no", "local", "docker") and cells[2] == ",".join(cls.backends), row
    assert "upstream" in table[2] or "hidden to fit" in r.stdout


@pytest.mark.parametrize("columns", [80, None])
def test_datasets_table_fits_and_names_every_entry_whole(tmp_path: Path, columns: int | None) -> None:
    r = harness("datasets", columns=columns, HARNESS_DATA=str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert widest(r.stdout) <= (columns or PIPE_WIDTH), r.stdout
    rows = {line.split()[0] for line in r.stdout.splitlines() if line.strip()}
    assert set(CATALOG) <= rows
    if columns is None:  # a pipe shows every column
        header = next(line for line in r.stdout.splitlines() if line.split()[:2] == ["name", "status"])
        assert header.split() == ["name", "status", "format", "fps", "size", "ground", "truth", "get", "it"]


def _render(cols: list[Col], rows: list[list[str]], width: int) -> tuple[str, list[str]]:
    buf = io.StringIO()
    hidden = print_table(Console(file=buf, width=width), cols, rows)
    return buf.getvalue(), hidden


def test_fit_cuts_shrinkable_columns_first_then_hides_from_the_right() -> None:
    cols = [Col("id", key=True), Col("note", shrink=True, min_width=8), Col("n", justify="right"), Col("extra")]
    rows = [["abcdefghij", "a long free-text note", "12", "zzzzzzzzzz"]]
    assert fit_widths(cols, rows, 200) == ([0, 1, 2, 3], [10, 21, 2, 10])
    shown, widths = fit_widths(cols, rows, 45)  # 11 characters of spacing: the note gives 9
    assert shown == [0, 1, 2, 3] and widths == [10, 12, 2, 10]
    out, hidden = _render(cols, rows, 45)
    assert hidden == [] and "a long free…" in out and widest(out) <= 45
    out, hidden = _render(cols, rows, 40)  # the note at its floor (8) does not make room: "extra" goes, whole
    assert hidden == ["extra"] and "zzz" not in out and "abcdefghij" in out and "a long free-text no…" in out
    assert widest(out.split("hidden")[0]) <= 40 and "hidden to fit 40 columns: extra" in out


def test_key_columns_alone_wider_than_the_output_are_printed_whole() -> None:
    cols = [Col("id", key=True), Col("status", key=True), Col("n")]
    rows = [["x" * 30, "not_initialised", "1"]]
    out, hidden = _render(cols, rows, 20)
    assert hidden == ["n"]
    (row,) = [line for line in out.splitlines() if "xxx" in line]
    assert row.split() == ["x" * 30, "not_initialised"]


def test_markup_is_measured_as_shown() -> None:
    cols = [Col("status", key=True), Col("n")]
    assert fit_widths(cols, [["[yellow]not_initialised[/yellow]", "1"]], 80) == ([0, 1], [15, 1])


def test_appearance_help_and_commands_agree(tmp_path: Path) -> None:
    r = harness("appearance", "--help", columns=100)
    assert r.returncode == 0, r.stderr
    assert "harness appearance run SOURCE..." in r.stdout and "harness appearance compare DIR..." in r.stdout
    assert "`harness appearance SOURCE" not in r.stdout
    r = harness("appearance", str(tmp_path), columns=100)  # a source where the command belongs: one hint
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"harness appearance run {tmp_path}" in r.stderr
    r = harness("appearance", "run", str(tmp_path / "missing"), columns=100)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "missing" in r.stderr


@pytest.mark.parametrize("argv", [["run", "--nosuch"], ["dataset", "--nosuch"], ["appearance", "--nosuch"]])
def test_usage_errors_are_messages_not_tracebacks(argv: list[str]) -> None:
    r = harness(*argv, columns=100)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "--nosuch" in r.stderr, r.stderr
