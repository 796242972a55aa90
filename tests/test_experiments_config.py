"""Experiment files: validation errors naming file and field, grid expansion, stable keys."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.catalog.named import looks_like_path
from harness.errors import ConfigError
from harness.experiments.config import Direction, load_experiment, parse_experiment
from harness.experiments.scenes import family_name
from harness.settings import names_a_path

REPO = Path(__file__).resolve().parents[1]

BASE = """
name: demo
systems: [orbslam3]
datasets: [synthetic_forest, synthetic_trail]
grid:
  n_features: [1000, 3000]
  scale_factor: [1.2, 1.3]
repeats: 2
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    return path


def test_cartesian_expansion_and_stable_keys(tmp_path: Path) -> None:
    exp = load_experiment(write(tmp_path, BASE))
    arms = exp.arms()
    assert len(arms) == 2 * 4
    assert arms[0].arm_id == "orbslam3/synthetic_forest/n_features=1000,scale_factor=1.2"
    plan = exp.plan(tmp_path / "out")
    assert len(plan) == 16
    keys = [p.key for p in plan]
    assert len(set(keys)) == 16
    assert keys == [p.key for p in load_experiment(write(tmp_path, BASE)).plan(tmp_path / "out")]
    assert [p.repeat for p in plan[:4]] == [0, 1, 0, 1]
    assert plan[0].spec.params == {"n_features": 1000, "scale_factor": 1.2}


def test_zipped_mode_and_common_params(tmp_path: Path) -> None:
    text = BASE.replace("repeats: 2", "repeats: 1\nmode: zipped\nparams: {n_levels: 6}")
    exp = load_experiment(write(tmp_path, text))
    points = exp.grid_points()
    assert points == [
        {"n_levels": 6, "n_features": 1000, "scale_factor": 1.2},
        {"n_levels": 6, "n_features": 3000, "scale_factor": 1.3},
    ]


def test_relative_dataset_paths_resolve_against_the_file(tmp_path: Path) -> None:
    text = BASE.replace("[synthetic_forest, synthetic_trail]", "[./clips/a, synthetic_trail]")
    path = write(tmp_path, text)
    plan = load_experiment(path).plan(tmp_path / "out", base_dir=path.parent)
    assert plan[0].spec.dataset == str((tmp_path / "clips" / "a").resolve())
    assert plan[-1].spec.dataset == "synthetic_trail"


@pytest.mark.parametrize(
    ("entry", "is_path"),
    [("synthetic_forest", False), ("euroc:MH_01", False), ("./a", True), ("../a", True), ("~/a", True),
     ("clips/a", True), ("clips\\a", True), (Path("a"), True)],
)
def test_one_rule_tells_a_path_from_a_name(tmp_path: Path, entry: str | Path, is_path: bool) -> None:
    """The experiment file and the dataset catalog use the same rule; the catalog also takes a bare name that
    exists as a file here."""
    assert names_a_path(entry) is is_path
    assert looks_like_path(entry) is is_path
    (tmp_path / "clip.mp4").touch()
    assert not names_a_path("clip.mp4")
    assert looks_like_path(str(tmp_path / "clip.mp4"))


def test_home_relative_dataset_paths_expand(tmp_path: Path) -> None:
    text = BASE.replace("[synthetic_forest, synthetic_trail]", "[~/clips/b]")
    plan = load_experiment(write(tmp_path, text)).plan(tmp_path / "out", base_dir=tmp_path)
    assert plan[0].spec.dataset == str(Path.home() / "clips" / "b")


@pytest.mark.parametrize(
    ("edit", "field", "fragment"),
    [
        (("repeats: 2", "repeats: 2\nrepaets: 3"), "repaets", "unknown key"),
        (("repeats: 2", "repeats: 0"), "repeats", "greater than or equal to 1"),
        (("name: demo", "name: 'bad name'"), "name", "pattern"),
        (("systems: [orbslam3]", "systems: []"), "systems", "at least 1"),
        (("[1.2, 1.3]", "[1.2, 1.3, 1.4]\nmode: zipped"), None, "one length"),
        (("repeats: 2", "repeats: 2\ninput: {hed: 3}"), "input.hed", "unknown key"),
        (("repeats: 2", "repeats: 2\nregression: {k: -1}"), "regression.k", "greater than 0"),
        (("repeats: 2", "repeats: 2\nparams: {n_features: 5}"), None, "both in 'params' and in 'grid'"),
        (("repeats: 2", "repeats: 2\nbackend: slurm"), "backend", "'local' or 'docker'"),
    ],
)
def test_errors_name_file_and_field(tmp_path: Path, edit: tuple[str, str], field: str | None, fragment: str) -> None:
    path = write(tmp_path, BASE.replace(*edit))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    err = info.value
    assert err.file == str(path)
    assert err.field == field
    assert fragment in str(err)


def test_unknown_key_lists_valid_keys(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_experiment(write(tmp_path, BASE + "timeout: 3\n"))
    assert "timeout_s" in str(info.value) and "field 'timeout'" in str(info.value)


def test_bad_yaml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not valid YAML at line 3"):
        load_experiment(write(tmp_path, "name: x\nsystems: [a\nb: {\n"))
    with pytest.raises(ConfigError, match="not found"):
        load_experiment(tmp_path / "absent.yaml")
    with pytest.raises(ConfigError, match="mapping"):
        parse_experiment([1, 2], source="list.yaml")


def test_directions() -> None:
    exp = parse_experiment({"name": "d", "systems": ["orbslam3"], "datasets": ["x"], "directions": {"foo": "higher"}})
    assert exp.direction("tracked_fraction") is Direction.higher
    assert exp.direction("ate_sim3_rmse") is Direction.lower
    assert exp.direction("n_losses") is Direction.lower
    assert exp.direction("foo") is Direction.higher
    assert exp.direction("mystery") is None


@pytest.mark.parametrize("name", ["feature_count", "feature_count_synthetic", "nightly"])
def test_shipped_experiments_validate(name: str, tmp_path: Path) -> None:
    exp = load_experiment(REPO / "experiments" / f"{name}.yaml")
    assert exp.name == name
    assert "n_features" in exp.grid or "n_features" in exp.params
    if name != "feature_count":  # the stand-ins run here: on the synthetic presets
        assert exp.systems == (["orbslam2", "orbslam3"] if name == "feature_count_synthetic" else ["orbslam3"])
        assert {family_name(d) for d in exp.datasets} == {"synthetic_forest", "synthetic_trail"}
        assert all(p.key for p in exp.plan(tmp_path))
    if name == "feature_count_synthetic":
        assert exp.repeats == 5 and exp.grid["n_features"] == [1000, 3000]
        backends = {p.spec.system: p.spec.backend for p in exp.plan(tmp_path)}
        assert backends == {"orbslam2": "docker", "orbslam3": "local"}  # each system's default backend


def test_inputs_relative_to_file_and_arm_clash(tmp_path: Path) -> None:
    """``inputs: {NAME: PATH}`` sets the declared input of every arm whose system declares it (the path relative to
    the file); an input no system declares, or a declared input at the top level, is refused naming it."""
    path = write(tmp_path, BASE.replace("[orbslam3]", "[orbslam3, dso]") + "inputs: {vocab: voc/ORBvoc.txt}\n")
    plan = load_experiment(path).plan(tmp_path / "out", base_dir=tmp_path)
    by_system = {p.spec.system: p.spec.params for p in plan}
    assert by_system["orbslam3"]["vocab"] == str((tmp_path / "voc" / "ORBvoc.txt").resolve())
    assert "vocab" not in by_system["dso"]
    with pytest.raises(ConfigError, match="no system of the experiment declares the input 'vocabulary'") as info:
        load_experiment(write(tmp_path, BASE + "inputs: {vocabulary: v.txt}\n"))
    assert info.value.field == "inputs.vocabulary" and "orbslam3: vocab" in info.value.message
    with pytest.raises(ConfigError, match="is a system input: write it under inputs") as info:
        load_experiment(write(tmp_path, BASE + "vocab: v.txt\n"))
    assert info.value.field == "vocab"
    clash = write(tmp_path, BASE.replace("[synthetic_forest, synthetic_trail]", "[./a/clip, ./b/clip]"))
    with pytest.raises(ConfigError, match="same arm"):
        load_experiment(clash).plan(tmp_path / "out", base_dir=tmp_path)


def test_unknown_system_is_refused_before_running(tmp_path: Path) -> None:
    from harness.errors import ExperimentError
    from harness.experiments.sweep.run import run_sweep

    path = write(tmp_path, BASE.replace("[orbslam3]", "[orbslam9]"))
    with pytest.raises(ExperimentError) as info:
        run_sweep(path, tmp_path / "out")
    assert info.value.file == str(path) and info.value.field == "systems" and "orbslam3" in str(info.value)
    assert not (tmp_path / "out" / "plan.json").exists()


def test_unknown_dataset_is_refused_before_running(tmp_path: Path) -> None:
    from harness.errors import ExperimentError
    from harness.experiments.sweep.run import run_sweep

    for datasets, fragment in (("[synthetic_forst]", "unknown dataset 'synthetic_forst'"),
                               ("[./missing/clip]", "does not exist")):
        path = write(tmp_path, BASE.replace("[synthetic_forest, synthetic_trail]", datasets))
        with pytest.raises(ExperimentError, match=fragment) as info:
            run_sweep(path, tmp_path / "out")
        assert info.value.file == str(path) and info.value.field == "datasets"
    assert not (tmp_path / "out").exists()
