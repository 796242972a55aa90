"""The CLI (`harness run`, `results`, `params`, `vocab build`) in-process, the appearance join and Rerun
recordings, on the tiny sequence with the oracle runner (a real child process)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harness.cli.main import app
from harness.run.api import RunSpec, execute_run
from harness.run.folder import validate_run_dir
from runners import registry
from tests._run_fixtures import OracleRunner, write_tiny_sequence


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=30, width=160, height=120)


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)


def test_run_json_rerun_and_results(tiny: Path, tmp_path: Path) -> None:
    cli = CliRunner()
    res = cli.invoke(app, ["run", "--system", "test_oracle", "--dataset", str(tiny), "--set", "scale=0.25",
                           "--set", "input.skip=2", "--out", str(tmp_path), "--rerun", "--repeat", "2",
                           "--no-appearance", "--json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    runs = json.loads(res.stdout)
    assert len(runs) == 2 and all(r["metrics"]["status"] == "ok" for r in runs)
    run_dir = Path(runs[0]["run_dir"])
    config, metrics = validate_run_dir(run_dir)
    assert config.params["scale"] == 0.25 and config.dataset.input["skip"] == 2 and metrics.n_frames == 28
    rrd = run_dir / "recording.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000  # images, paths and time series
    data = rrd.read_bytes()
    assert data.startswith(b"RRF2")  # the rerun file magic
    for entity in (b"world/camera/image", b"world/estimate", b"world/reference", b"stats/tracked", b"state"):
        assert entity in data

    res = cli.invoke(app, ["results", "--out", str(tmp_path), "--csv"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(res.stdout)))
    assert len(rows) == 2 and {r["repeat"] for r in rows} == {"0", "1"}
    assert rows[0]["status"] == "ok" and float(rows[0]["tracked_fraction"]) == pytest.approx(0.9, abs=0.05)
    res = cli.invoke(app, ["results", "--out", str(tmp_path), "--system", "orbslam3", "--json"])  # none stored
    assert res.exit_code == 0 and json.loads(res.stdout) == []
    res = cli.invoke(app, ["results", "--out", str(tmp_path)])
    assert "test_oracle" in res.stdout and "ok" in res.stdout

    # the config.yaml of a run reruns it as is
    res = cli.invoke(app, ["run", "--config", str(run_dir / "config.yaml"), "--json"])
    assert res.exit_code == 0, res.output
    again = json.loads(res.stdout)
    assert again["metrics"]["n_frames"] == 28 and Path(again["run_dir"]).parent == run_dir.parent


def test_cli_errors_are_one_line(tiny: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "harness", "run", "--system", "orbslam3", "--dataset", str(tiny),
                           "--set", "n_featurs=5", "--out", str(tmp_path)], capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2 and "n_featurs" in proc.stderr and "Traceback" not in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "harness", "params", "--system", "orbslam3"], capture_output=True,
                          text=True)  # fmt: skip
    assert proc.returncode == 0 and "n_features" in proc.stdout and "1000" in proc.stdout


def test_appearance_joined_and_computed_once(tiny: Path, tmp_path: Path, harness_cache: Path) -> None:
    from harness.appearance import STATISTICS

    recs = [execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp_path, repeat=i))
            for i in range(2)]  # fmt: skip
    with open(recs[0].run_dir / "frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 30 and all(name in rows[0] for name in STATISTICS)
    assert all(r["luminance"] for r in rows) and rows[0]["luminance_change"] == "" and rows[1]["luminance_change"] != ""
    key = validate_run_dir(recs[0].run_dir)[0].appearance["cache_key"]
    table = harness_cache / "appearance" / key / "appearance.csv"
    assert table.is_file()
    assert validate_run_dir(recs[1].run_dir)[0].appearance["cache_key"] == key  # the second run reused the table


def test_vocab_build_cli(tmp_path: Path, tiny: Path) -> None:
    res = CliRunner().invoke(app, ["vocab", "build", "--images", str(tiny), "--out", str(tmp_path / "v.txt"),
                                   "--max-images", "10", "--features", "300"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "k=10 L=5" in res.stdout and (tmp_path / "v.txt").read_text().startswith("10 5 0 0")
