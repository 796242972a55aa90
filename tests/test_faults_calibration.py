"""Fault matrix, calibrations: a run on a placeholder calibration (a dataset without one) says so in the run table,
metrics.json, config.yaml, the results store (migrated from an older database), runs.csv and its markdown;
`harness run --calibration FILE` replaces any dataset's calibration; an experiment refuses placeholders unless told
otherwise. On the tiny sequence with the oracle runner (a real child process)."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from harness.calibration import Calibration, CalibrationSource
from harness.cli.main import app
from harness.datasets._common import placeholder_calibration
from harness.datasets.canonical import CALIBRATION
from harness.errors import ExperimentError
from harness.experiments.config import parse_experiment
from harness.experiments.sweep.run import plan_sweep
from harness.formats.calibration_yaml import read_calibration_yaml, write_calibration_yaml
from harness.formats.run_table import RUN_TABLE_COLUMNS, read_run_table, run_row, run_table_markdown, write_run_table
from harness.run.api import InputOptions, RunSpec
from harness.run.execute import open_input
from harness.run.store import RUNS_MIGRATIONS, ResultsStore
from runners import registry
from tests._run_fixtures import OracleRunner, store_at_version, write_tiny_sequence
from tests.test_run_safety import cli, one_line_error

W, H = 160, 120


@pytest.fixture(scope="module")
def guessed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A canonical sequence whose calibration.yaml is the placeholder (as `harness dataset prepare` writes one for
    an image folder without a calibration)."""
    path = write_tiny_sequence(tmp_path_factory.mktemp("guessed") / "park", n=20, width=W, height=H)
    write_calibration_yaml(path / CALIBRATION, placeholder_calibration(W, H, path, fps=10.0))
    return path


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)


def _own_calibration(path: Path, width: int = W, fx: float = 120.0) -> Path:
    cal = Calibration(name="my camera", width=width, height=H, fx=fx, fy=fx, cx=width / 2 - 0.5, cy=H / 2 - 0.5)
    return write_calibration_yaml(path, cal)


def _run(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, ["run", "--system", "test_oracle", "--no-appearance", *args])
    return res.exit_code, res.output


def test_a_run_on_a_placeholder_says_so_everywhere(guessed: Path, tmp_path: Path) -> None:
    code, out = _run("--dataset", str(guessed), "--out", str(tmp_path))
    assert code == 0, out
    assert " ok* " in out and "* placeholder calibration:" in out and "Rerun with --calibration FILE" in out
    assert "hidden to fit" not in out  # the mark keeps the table within 100 columns
    (run_dir,) = tmp_path.glob("test_oracle/park/*")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["calibration"] == "placeholder"
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["calibration"]["placeholder"] is True and config["calibration"]["user_supplied"] is False
    with sqlite3.connect(tmp_path / "runs.sqlite") as conn:
        assert conn.execute("SELECT calibration FROM runs").fetchall() == [("placeholder",)]
    res = CliRunner().invoke(app, ["results", "--out", str(tmp_path)])
    assert " ok* " in res.output and "--calibration FILE" in res.output


def test_calibration_option_replaces_the_dataset_calibration(guessed: Path, tmp_path: Path) -> None:
    mine = _own_calibration(tmp_path / "mine.yaml")
    code, out = _run("--dataset", str(guessed), "--out", str(tmp_path / "runs"), "--calibration", str(mine))
    assert code == 0, out
    assert "placeholder" not in out and " ok " in out
    (run_dir,) = (tmp_path / "runs").glob("test_oracle/park/*")
    assert json.loads((run_dir / "metrics.json").read_text())["calibration"] == "supplied"
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["spec"]["input"]["calibration"] == str(mine.resolve())
    assert config["calibration"]["name"] == "my camera" and config["calibration"]["fx"] == 120.0
    assert "placeholder" not in config["calibration"]
    # the saved config reruns on the same calibration; --set input.calibration= is the same option
    code, out = _run("--config", str(run_dir / "config.yaml"), "--json")
    assert code == 0 and json.loads(out)["metrics"]["calibration"] == "supplied"
    code, out = _run("--dataset", str(guessed), "--out", str(tmp_path / "runs"), "--set",
                     f"input.calibration={mine}", "--json")
    assert code == 0 and json.loads(out)["metrics"]["calibration"] == "supplied"


def test_the_calibration_content_is_part_of_the_run_key(guessed: Path, tmp_path: Path) -> None:
    mine = _own_calibration(tmp_path / "mine.yaml")
    spec = RunSpec(system="test_oracle", dataset=str(guessed), input=InputOptions(calibration=mine), out_root=tmp_path)
    before = spec.key("v")
    assert RunSpec(system="test_oracle", dataset=str(guessed), out_root=tmp_path).key("v") != before
    _own_calibration(mine, fx=130.0)  # the file edited in place: another run
    assert spec.key("v") != before


def test_a_calibration_for_other_images_is_refused_in_one_line(guessed: Path, tmp_path: Path, capsys,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    wrong = _own_calibration(tmp_path / "wide.yaml", width=2 * W)
    base = ["run", "--system", "test_oracle", "--no-appearance", "--dataset", str(guessed), "--out", str(tmp_path)]
    code, _, err = cli([*base, "--calibration", str(wrong)], capsys, monkeypatch)
    assert code == 2 and f"image is {W}x{H} but the calibration is for {2 * W}x{H}" in one_line_error(err)
    code, _, err = cli([*base, "--calibration", str(tmp_path / "none.yaml")], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and "calibration file not found" in line and "none.yaml" in line
    assert not (tmp_path / "test_oracle").exists()  # refused before any run directory


def test_calibration_option_on_a_catalog_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from harness.catalog.prepare import prepare_dataset
    from tests._datasets_fixtures import write_euroc

    monkeypatch.setenv("HARNESS_DATA", str(tmp_path / "data"))
    src = write_euroc(tmp_path / "dl" / "V1_01_easy", n=6)
    prepare_dataset("euroc", src)
    own = open_input("euroc", InputOptions()).calibration
    assert own.source(supplied=False) is CalibrationSource.dataset
    mine = _own_calibration(tmp_path / "mine.yaml", width=own.width)
    mine = write_calibration_yaml(mine, read_calibration_yaml(mine).model_copy(update={"height": own.height,
                                                                                       "cy": own.height / 2 - 0.5}))
    seq = open_input("euroc", InputOptions(calibration=mine, head=3))
    assert seq.calibration.name == "my camera" and len(seq) == 3


def test_a_placeholder_of_an_older_harness_reads_as_one(tmp_path: Path) -> None:
    """Before the placeholder flag a guess was written as ``user_supplied: true`` with its name: it is read as a
    placeholder (not as a template whose intrinsics were filled in)."""
    old = tmp_path / "calibration.yaml"
    old.write_text("name: placeholder for park (no calibration given)\nwidth: 160\nheight: 120\nfx: 160.0\n"
                   "fy: 160.0\ncx: 79.5\ncy: 59.5\nuser_supplied: true\n")
    cal = read_calibration_yaml(old)
    assert cal.placeholder and not cal.user_supplied and cal.source(False) is CalibrationSource.placeholder
    template = Calibration(name="sfu template", width=W, height=H, fx=1.0, fy=1.0, cx=1.0, cy=1.0, user_supplied=True)
    assert template.source(False) is CalibrationSource.template and not template.placeholder
    assert "placeholder" not in read_calibration_yaml(_own_calibration(tmp_path / "mine.yaml")).to_dict()


def test_an_older_store_gains_the_calibration_column(tmp_path: Path) -> None:
    """A database of the schema before migration 6: the new column is filled from each row's metrics.json, NULL
    where an older run did not record it."""
    path = tmp_path / "runs.sqlite"
    conn = store_at_version(path, 5, tmp_path)
    columns = "run_id, key, system, version, dataset, backend, repeat, params_hash, params_json, status, " \
              "metrics_json, run_dir, created_at"
    for run_id, metrics in (("guess", {"calibration": "placeholder"}), ("old", {"tracked_fraction": 0.5})):
        conn.execute(f"INSERT INTO runs ({columns}) VALUES (?, ?, 'dso', 'v', 'park', 'local', 0, 'h', '{{}}', 'ok', "
                     "?, ?, 1000.0)", (run_id, f"key-{run_id}", json.dumps(metrics), f"dso/park/{run_id}"))
    conn.close()
    with ResultsStore(path) as store:
        assert store.schema_version("runs") == len(RUNS_MIGRATIONS) == 6
        assert store.get("guess") is not None
    rows = dict(sqlite3.connect(path).execute("SELECT run_id, calibration FROM runs").fetchall())
    assert rows == {"guess": "placeholder", "old": None}


def test_runs_csv_and_its_markdown_mark_a_placeholder(tmp_path: Path) -> None:
    rows = [run_row("a", "dso", "park", 0, {}, "ok", {"tracked_fraction": 0.9, "calibration": "placeholder"}),
            run_row("a", "dso", "euroc", 0, {}, "ok", {"tracked_fraction": 0.8, "calibration": "dataset"})]
    back = read_run_table(write_run_table(tmp_path / "runs.csv", rows))
    assert [r.calibration for r in back] == ["placeholder", "dataset"]
    md = run_table_markdown(back).splitlines()
    assert md[2] == ("| dso | ok (placeholder calibration), tracked 0.900, correct -, ATE - | ok, tracked 0.800, "
                     "correct -, ATE - |")
    older = tmp_path / "older.csv"  # a table written before the calibration column: read with it empty
    lines = (tmp_path / "runs.csv").read_text().splitlines()
    older.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    assert lines[0].endswith(",calibration") and RUN_TABLE_COLUMNS[-1] == "calibration"
    assert [r.calibration for r in read_run_table(older)] == ["", ""]


def test_an_experiment_refuses_placeholders_unless_allowed(guessed: Path, tmp_path: Path) -> None:
    base = {"name": "guess", "systems": ["test_oracle"], "datasets": [str(guessed)], "appearance": False}
    with pytest.raises(ExperimentError) as err:
        plan_sweep(parse_experiment(base), tmp_path / "s1")
    assert err.value.field == "allow_placeholder_calibration" and "input.calibration" in str(err.value.hint)
    assert len(plan_sweep(parse_experiment({**base, "allow_placeholder_calibration": True}), tmp_path / "s2")) == 1
    mine = _own_calibration(tmp_path / "mine.yaml")
    given = parse_experiment({**base, "input": {"calibration": str(mine)}})
    (run,) = plan_sweep(given, tmp_path / "s3")
    assert run.spec.input.calibration == mine.resolve()


def test_an_experiment_file_names_its_calibration_relative_to_itself(guessed: Path, tmp_path: Path) -> None:
    from harness.experiments.config import load_experiment

    folder = tmp_path / "exp"
    folder.mkdir()
    _own_calibration(folder / "cam.yaml")
    shutil.copytree(guessed, folder / "park")
    (folder / "e.yaml").write_text("name: e\nsystems: [test_oracle]\ndatasets: [./park]\n"
                                   "input: {calibration: cam.yaml}\n")
    assert load_experiment(folder / "e.yaml").input.calibration == (folder / "cam.yaml").resolve()


def test_dataset_info_names_the_option_for_a_placeholder(guessed: Path) -> None:
    res = CliRunner().invoke(app, ["dataset", "info", str(guessed)])
    assert res.exit_code == 0, res.output
    (line,) = [x for x in res.output.splitlines() if x.startswith("calibration:")]
    assert line.endswith("[PLACEHOLDER: pass --calibration FILE]") and "TEMPLATE" not in line
