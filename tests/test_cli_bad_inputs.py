"""Every CLI command over a matrix of bad inputs built here: exit code 2, one line naming the file or the field,
never a traceback; and after each failure the store, the earlier run folders and the dataset cache are
byte-identical and nothing half-written is left.

The commands run through the real entry point (``harness.cli.main.main``) in this process so that the oracle
runner (a real child process) can be registered; the refusals happen before any system would run.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from harness.run.api import RunSpec, execute_run
from harness.run.store import STORE_NAME
from runners import registry
from tests._run_fixtures import OracleRunner, write_tiny_sequence
from tests.test_run_safety import cli as invoke
from tests.test_run_safety import full_file_system, read_only_view, tree


@dataclass
class World:
    """What the cases point at: a good tiny dataset, an output root holding one finished run, and scratch space."""

    tiny: Path
    out: Path
    scratch: Path
    cache: Path


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory, harness_cache: Path) -> Iterator[World]:
    # a cache of this module's own, so that "the cache is unchanged" speaks of these commands only (another test
    # worker writes into the session's shared cache meanwhile)
    base = tmp_path_factory.mktemp("bad-inputs")
    cache = base / "cache"
    os.environ["HARNESS_CACHE"] = str(cache)
    registry.SYSTEMS[OracleRunner.name] = OracleRunner
    try:  # the oracle and the session's cache come back even when the set-up fails
        tiny = write_tiny_sequence(base / "tiny", n=20, width=160, height=120)
        out = base / "out"
        rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out))  # appearance cached too
        assert rec.status == "ok"
        yield World(tiny=tiny, out=out, scratch=base / "scratch", cache=cache)
    finally:
        registry.SYSTEMS.pop(OracleRunner.name, None)
        os.environ["HARNESS_CACHE"] = str(harness_cache)


@pytest.fixture(autouse=True)
def _oracle(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)


def fresh(world: World, name: str) -> Path:
    d = world.scratch / name
    d.mkdir(parents=True, exist_ok=False)
    return d


def copy_out(world: World, name: str) -> Path:
    """A copy of the output root with its finished run (for cases that damage it)."""
    import shutil

    dst = world.scratch / name
    shutil.copytree(world.out, dst)
    return dst


def bad_calibration_dataset(world: World, name: str) -> Path:
    """The tiny dataset with a calibration that claims 320x240 for 160x120 images."""
    import shutil

    d = world.scratch / name
    shutil.copytree(world.tiny, d)
    cal = yaml.safe_load((d / "calibration.yaml").read_text())
    cal.update(width=320, height=240, cx=159.5, cy=119.5)
    (d / "calibration.yaml").write_text(yaml.safe_dump(cal))
    return d


def experiment(world: World, name: str, **fields: object) -> Path:
    d = fresh(world, name)
    data = {"name": "bad", "systems": ["orbslam3"], "datasets": [str(world.tiny)], "repeats": 1,
            "appearance": False, **fields}  # fmt: skip
    (d / "exp.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return d / "exp.yaml"


# A case: (name, build(world, stack) -> (argv, fragments the single line must contain), paths that must not exist)
Case = Callable[[World, ExitStack], tuple[list[str], list[str]]]


def _corrupt_store(world: World, name: str, cut: int | None) -> Path:
    out = copy_out(world, name)
    db = out / STORE_NAME
    db.write_bytes(db.read_bytes()[:cut] if cut is not None else b"definitely not sqlite\n" * 300)
    return out


def case_run_unknown_system(w: World, s: ExitStack):
    return ["run", "--system", "orbslam", "--dataset", str(w.tiny), "--out", str(w.out)], ["--system", "did you mean", "orbslam3", "orbslam2"]


def case_run_unknown_param(w: World, s: ExitStack):
    return (["run", "--system", "orbslam3", "--dataset", str(w.tiny), "--set", "n_featurs=5", "--out", str(w.out)],
            ["n_featurs", "did you mean n_features?"])  # fmt: skip


def case_run_param_wrong_type(w: World, s: ExitStack):
    return (["run", "--system", "orbslam3", "--dataset", str(w.tiny), "--set", "n_features=many", "--out", str(w.out)],
            ["n_features", "integer"])  # fmt: skip


def case_run_unknown_input_option(w: World, s: ExitStack):
    return (["run", "--system", "test_oracle", "--dataset", str(w.tiny), "--set", "input.hed=3", "--out", str(w.out)],
            ["input.hed", "did you mean head?"])  # fmt: skip


def case_run_unrelated_config(w: World, s: ExitStack):
    p = fresh(w, "unrelated") / "unrelated.yaml"
    p.write_text("title: my notes\nitems: [1, 2]\n")
    return ["run", "--config", str(p), "--out", str(w.out)], [str(p), "not a run config", "items, title"]


def case_run_config_typo(w: World, s: ExitStack):
    p = fresh(w, "typo") / "spec.yaml"
    p.write_text(f"system: test_oracle\ndatset: {w.tiny}\n")
    return ["run", "--config", str(p), "--out", str(w.out)], [str(p), "datset", "did you mean dataset?"]


def case_run_config_not_yaml(w: World, s: ExitStack):
    p = fresh(w, "notyaml") / "spec.yaml"
    p.write_text("system: [unclosed\n")
    return ["run", "--config", str(p), "--out", str(w.out)], [str(p), "not valid YAML"]


def case_run_unknown_dataset(w: World, s: ExitStack):
    return ["run", "--system", "test_oracle", "--dataset", "synthetic_trial", "--out", str(w.out)], ["dataset", "synthetic_trial"]


def case_run_calibration_mismatch(w: World, s: ExitStack):
    d = bad_calibration_dataset(w, "badcal_run")
    return ["run", "--system", "test_oracle", "--dataset", str(d), "--out", str(w.out)], [str(d), "160x120", "320x240"]


def case_run_corrupt_store(w: World, s: ExitStack):
    out = _corrupt_store(w, "corrupt_run", None)
    return ["run", "--system", "test_oracle", "--dataset", str(w.tiny), "--out", str(out)], [str(out / STORE_NAME), "corrupt", "--rebuild"]


def case_run_truncated_store(w: World, s: ExitStack):
    out = _corrupt_store(w, "truncated_run", 5000)
    return ["run", "--system", "test_oracle", "--dataset", str(w.tiny), "--out", str(out)], [str(out / STORE_NAME), "--rebuild"]


def case_run_read_only_out(w: World, s: ExitStack):
    ro = s.enter_context(read_only_view(copy_out(w, "ro_src")))
    return ["run", "--system", "test_oracle", "--dataset", str(w.tiny), "--out", str(ro)], [str(ro), "EROFS"]


def case_run_full_out(w: World, s: ExitStack):
    full = s.enter_context(full_file_system(w.scratch / "full_run"))
    return ["run", "--system", "test_oracle", "--dataset", str(w.tiny), "--out", str(full / "r")], [str(full / "r"), "ENOSPC"]


def case_results_corrupt(w: World, s: ExitStack):
    out = _corrupt_store(w, "corrupt_results", None)
    return ["results", "--out", str(out)], [str(out / STORE_NAME), "corrupt", "--rebuild"]


def case_results_truncated(w: World, s: ExitStack):
    out = _corrupt_store(w, "truncated_results", 100)
    return ["results", "--out", str(out)], [str(out / STORE_NAME), "--rebuild"]


def case_results_no_store(w: World, s: ExitStack):
    d = fresh(w, "nostore")
    return ["results", "--out", str(d)], [str(d / STORE_NAME), "no results store"]


def case_results_unknown_status(w: World, s: ExitStack):
    return ["results", "--out", str(w.out), "--status", "okay"], ["--status", "not_initialised", "did you mean ok?"]


def case_results_unknown_system(w: World, s: ExitStack):
    return ["results", "--out", str(w.out), "--system", "orbslam"], ["--system", "did you mean", "orbslam3"]


def case_results_rebuild_read_only(w: World, s: ExitStack):
    ro = s.enter_context(read_only_view(copy_out(w, "ro_rebuild_src")))
    return ["results", "--out", str(ro), "--rebuild"], [str(ro), "EROFS"]


def case_params_unknown_system(w: World, s: ExitStack):
    return ["params", "--system", "orbslam"], ["--system", "did you mean", "orbslam3"]


def case_sweep_unknown_grid_param(w: World, s: ExitStack):
    p = experiment(w, "sweep_grid", grid={"n_featurs": [1000, 2000]})
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_grid" / "sweep")], [str(p), "grid.n_featurs", "did you mean n_features?"]


def case_sweep_wrong_type(w: World, s: ExitStack):
    p = experiment(w, "sweep_type", grid={"n_features": [1000, "many"]})
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_type" / "sweep")], [str(p), "grid.n_features", "'many'"]


def case_sweep_unknown_common_param(w: World, s: ExitStack):
    p = experiment(w, "sweep_params", params={"scale_factr": 1.2})
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_params" / "sweep")], [str(p), "params.scale_factr", "did you mean scale_factor?"]


def case_sweep_calibration_mismatch(w: World, s: ExitStack):
    d = bad_calibration_dataset(w, "badcal_sweep")
    p = experiment(w, "sweep_cal", datasets=[str(d)])
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_cal" / "sweep")], [str(p), "datasets", "320x240"]


def case_sweep_unknown_key(w: World, s: ExitStack):
    p = experiment(w, "sweep_key", repaets=3)
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_key" / "sweep")], [str(p), "repaets", "did you mean repeats?"]


def case_sweep_unknown_system(w: World, s: ExitStack):
    p = experiment(w, "sweep_sys", systems=["orbslam"])
    return ["sweep", str(p), "--out", str(w.scratch / "sweep_sys" / "sweep")], [str(p), "systems", "did you mean", "orbslam3"]


def case_sweep_read_only_out(w: World, s: ExitStack):
    p = experiment(w, "sweep_ro", systems=["test_oracle"])
    ro = s.enter_context(read_only_view(fresh(w, "sweep_ro_src")))
    return ["sweep", str(p), "--out", str(ro / "sweep"), "--workers", "0"], [str(ro / "sweep"), "EROFS"]


def case_report_not_a_sweep(w: World, s: ExitStack):
    d = fresh(w, "notsweep")
    return ["report", str(d)], [str(d), "not a sweep directory"]


# -- inputs of the validation area: trajectories, GPS, images, calibrations ------------------------------------


def _broken_copy(world: World, name: str) -> Path:
    import shutil

    d = world.scratch / name
    shutil.copytree(world.tiny, d)
    return d


def case_eval_truncated_trajectory(w: World, s: ExitStack):
    est = fresh(w, "traj_trunc") / "est.tum"
    lines = (w.tiny / "groundtruth.tum").read_text().splitlines()
    est.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 3])
    return ["eval", "traj", str(w.tiny / "groundtruth.tum"), str(est)], [str(est)]


def case_eval_nan_trajectory(w: World, s: ExitStack):
    est = fresh(w, "traj_nan") / "est.tum"
    lines = (w.tiny / "groundtruth.tum").read_text().splitlines()
    parts = lines[3].split()
    parts[1] = "nan"
    lines[3] = " ".join(parts)
    est.write_text("\n".join(lines) + "\n")
    return ["eval", "traj", str(w.tiny / "groundtruth.tum"), str(est)], [str(est)]


def case_eval_bad_gps(w: World, s: ExitStack):
    gps = fresh(w, "gps_bad") / "gps.csv"
    gps.write_text("timestamp,latitude,longitude,altitude\n100.0,ninety,0.0,5.0\n")
    return ["eval", "gps", str(gps), str(w.tiny / "groundtruth.tum")], [str(gps)]


def case_run_corrupt_image(w: World, s: ExitStack):
    d = _broken_copy(w, "img_corrupt_run")
    first = sorted((d / "images").iterdir())[0]
    first.write_bytes(first.read_bytes()[:40])
    return ["run", "--system", "test_oracle", "--dataset", str(d), "--out", str(w.out)], [first.name]


def case_appearance_corrupt_image(w: World, s: ExitStack):
    d = _broken_copy(w, "img_corrupt_app")
    img = sorted((d / "images").iterdir())[5]
    img.write_bytes(b"\x89PNG garbage")
    return ["appearance", "run", str(d), "--skip", "0", "--fps", "0", "--out", str(w.scratch / "img_corrupt_app_out")], [img.name]


def case_dataset_info_bad_calibration(w: World, s: ExitStack):
    d = _broken_copy(w, "cal_bad")
    (d / "calibration.yaml").write_text((d / "calibration.yaml").read_text().replace("fx: 50.0", "fx: -50.0"))
    return ["dataset", "info", str(d)], ["calibration.yaml", "fx"]


CASES: dict[str, Case] = {name[5:]: fn for name, fn in dict(globals()).items() if name.startswith("case_")}

# the sweep cases must refuse before the sweep folder is made
NO_SWEEP_DIR = {"sweep_unknown_grid_param", "sweep_wrong_type", "sweep_unknown_common_param",
                "sweep_calibration_mismatch", "sweep_unknown_key", "sweep_unknown_system"}  # fmt: skip




def snapshot(world: World) -> dict[str, dict[str, bytes]]:
    return {"out": tree(world.out), "cache": tree(world.cache), "dataset": tree(world.tiny)}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_one_line_and_changes_nothing(case: str, world: World, capsys, monkeypatch) -> None:
    with ExitStack() as stack:
        argv, fragments = CASES[case](world, stack)
        before = snapshot(world)
        damaged = {a: tree(Path(a)) for a in argv if "/" in a and Path(a).is_dir() and Path(a) != world.out}
        code, stdout, err = invoke(argv, capsys, monkeypatch)
        lines = [line for line in err.splitlines() if line.strip()]
        assert code == 2, (case, code, err, stdout)
        assert "Traceback" not in err + stdout
        assert len(lines) == 1, err
        for fragment in fragments:
            assert fragment in lines[0], (fragment, lines[0])
        # nothing changed: the store and the earlier run folder, the dataset cache, the dataset, damaged copies
        assert snapshot(world) == before
        for path, content in damaged.items():
            assert tree(Path(path)) == content, path
        for root in [world.out, world.scratch, world.cache]:
            half = [p for p in root.rglob("*") if p.name.endswith(".partial") or p.name.startswith(".write-probe")]
            assert half == [], half
        if case in NO_SWEEP_DIR:
            assert not Path(argv[argv.index("--out") + 1]).exists()


def test_the_matrix_covers_every_command() -> None:
    commands = {case.split("_")[0] for case in CASES}
    assert commands >= {"run", "results", "params", "sweep", "report"}


def test_case_insensitive_system_and_compact_tables(world: World, capsys, monkeypatch) -> None:
    """``ORBSLAM3`` is orbslam3; the results and systems tables fit 100 columns; --wide shows the full run id."""
    code, stdout, err = invoke(["params", "--system", "ORBSLAM3"], capsys, monkeypatch)
    assert code == 0 and "n_features" in stdout, err
    monkeypatch.setenv("COLUMNS", "100")
    code, stdout, err = invoke(["results", "--out", str(world.out)], capsys, monkeypatch)
    assert code == 0, err
    assert max(len(line) for line in stdout.splitlines()) <= 100, stdout
    (row,) = [line for line in stdout.splitlines() if "test_oracle" in line]
    assert "ok" in row and "0.9" in row
    run_id = json.loads(invoke(["results", "--out", str(world.out), "--json"], capsys, monkeypatch)[1])[0]["run_id"]
    assert run_id not in stdout and run_id.split("-", 1)[1] in stdout
    monkeypatch.setenv("COLUMNS", "220")
    code, stdout, err = invoke(["results", "--out", str(world.out), "--wide"], capsys, monkeypatch)
    assert code == 0 and run_id in stdout and "rss MiB" in stdout, err
    monkeypatch.setenv("COLUMNS", "100")
    code, stdout, err = invoke(["systems"], capsys, monkeypatch)
    assert code == 0, err
    lines = stdout.splitlines()
    assert max(len(line) for line in lines) <= 100, stdout
    from runners.registry import SYSTEMS

    for name in [n for n in SYSTEMS if not n.startswith("test_")]:  # one line per system: its row starts with its name, none wraps onto a second line
        rows = [line for line in lines if line.split()[:1] == [name] and not line.split()[1].startswith("(")]
        assert len(rows) == 1 and ("ready" in rows[0] or "no driver" in rows[0] or "-" in rows[0]), (name, stdout)
    assert os.environ["COLUMNS"] == "100"
