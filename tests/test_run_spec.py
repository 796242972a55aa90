"""harness.run.spec.resolve_run_spec: a run spec from a config file, a params file, ``--set`` items and flags.

Precedence (config < params file < --set for parameters; config < flags for everything else), the config forms
(a run directory's config.yaml, a RunSpec mapping; YAML and JSON), the YAML/JSON params files and the ``--set``
value forms, and every refusal naming the file (or option) and the field. Real files, the real registry with the
oracle runner registered; nothing runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from harness.errors import ConfigError, HarnessError, RunnerError
from harness.run.api import InputOptions, RunSpec
from harness.run.spec import (
    config_spec,
    declared_inputs,
    load_mapping,
    parse_input_items,
    parse_sets,
    resolve_run_spec,
    with_inputs,
)
from runners import registry
from tests._run_fixtures import OracleRunner

SYSTEM = OracleRunner.name  # parameters: tracked_from, tracked_until, scale


@pytest.fixture(autouse=True)
def _oracle(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)


def write(path: Path, data: object, as_json: bool = False) -> Path:
    path.write_text(json.dumps(data) if as_json else yaml.safe_dump(data, sort_keys=False))
    return path


def refused(exc: pytest.ExceptionInfo[HarnessError]) -> tuple[str | None, str | None, str]:
    return exc.value.file, exc.value.field, str(exc.value)


# -- what comes out ---------------------------------------------------------------------------------------------


def test_flags_only_give_the_defaults(tmp_path: Path) -> None:
    spec = resolve_run_spec(system=SYSTEM, dataset="synthetic_trail", out_root=tmp_path)
    assert isinstance(spec, RunSpec)
    assert (spec.system, spec.dataset, spec.params, spec.repeat) == (SYSTEM, "synthetic_trail", {}, 0)
    assert spec.input == InputOptions() and spec.backend == OracleRunner.backends[0] == "local"
    assert spec.out_root == tmp_path.resolve() and spec.appearance and not spec.rerun
    assert spec.timeout_s == RunSpec.model_fields["timeout_s"].default


def test_system_name_any_case() -> None:
    assert resolve_run_spec(system="TEST_Oracle", dataset="d").system == SYSTEM


def test_precedence_config_then_params_file_then_set_then_flags(tmp_path: Path) -> None:
    config = write(tmp_path / "spec.yaml", {
        "system": SYSTEM, "dataset": "from_config", "params": {"tracked_from": 0.2, "scale": 0.7},
        "input": {"head": 10, "skip": 1}, "timeout_s": 100.0, "memory_limit_mb": 1000, "lost_below": 0.3,
    })  # fmt: skip
    params = write(tmp_path / "params.yaml", {"tracked_from": 0.3, "tracked_until": 0.9})
    spec = resolve_run_spec(config=config, params_file=params, sets=["tracked_until=0.8", "input.skip=2"],
                            dataset="from_flag", timeout_s=50.0, repeat=3)  # fmt: skip
    assert spec.dataset == "from_flag"  # flag over config
    assert spec.params == {"tracked_from": 0.3, "scale": 0.7, "tracked_until": 0.8}  # config < file < --set
    assert spec.input == InputOptions(head=10, skip=2)  # config's input updated by input.KEY
    assert (spec.timeout_s, spec.memory_limit_mb, spec.lost_below) == (50.0, 1000, 0.3)  # flag over config
    assert spec.repeat == 3


def test_flags_switch_rerun_and_appearance(tmp_path: Path) -> None:
    config = write(tmp_path / "spec.yaml", {"system": SYSTEM, "dataset": "d", "rerun": False, "appearance": True,
                                            "backend": "local"})  # fmt: skip
    spec = resolve_run_spec(config=config, rerun=True, appearance=False)
    assert spec.rerun and not spec.appearance
    same = resolve_run_spec(config=config)  # the flags' defaults change nothing
    assert not same.rerun and same.appearance


def test_a_run_directory_config_reruns_its_spec_with_a_new_repeat(tmp_path: Path) -> None:
    original = RunSpec(system=SYSTEM, dataset="d", params={"scale": 0.9}, input=InputOptions(head=5), repeat=4,
                       out_root=tmp_path / "runs", timeout_s=12.0)  # fmt: skip
    config = write(tmp_path / "config.yaml", {"run": {"run_id": "x", "repeat": 4}, "system": {"name": SYSTEM},
                                              "spec": original.model_dump(mode="json")})  # fmt: skip
    assert "repeat" not in config_spec(config)
    again = resolve_run_spec(config=config)
    assert again.model_dump(exclude={"repeat"}) == original.model_dump(exclude={"repeat"}) and again.repeat == 0
    assert again.key("v") != original.key("v")
    assert resolve_run_spec(config=config, repeat=4).key("v") == original.key("v")  # the same run's key


@pytest.mark.parametrize("as_json", [False, True], ids=["yaml", "json"])
def test_config_and_params_files_in_yaml_or_json(tmp_path: Path, as_json: bool) -> None:
    config = write(tmp_path / "spec.cfg", {"system": SYSTEM, "dataset": "d", "params": {"scale": 0.25}}, as_json)
    params = write(tmp_path / "params.cfg", {"tracked_from": 0.5, "tracked_until": 1.0}, as_json)
    spec = resolve_run_spec(config=config, params_file=params)
    assert spec.params == {"scale": 0.25, "tracked_from": 0.5, "tracked_until": 1.0}
    assert isinstance(spec.params["tracked_until"], float)


def test_set_values_are_yaml_scalars() -> None:
    params, inputs = parse_sets(["a=3000", "b=1.5", "c=true", "d=[320, 240]", "e=", "f=text with spaces",
                                 "g=[unclosed", "h=a=b", " input.head = 7", "input.resize=[32,24]"])  # fmt: skip
    assert params == {"a": 3000, "b": 1.5, "c": True, "d": [320, 240], "e": None, "f": "text with spaces",
                      "g": "[unclosed", "h": "a=b"}  # fmt: skip
    assert inputs == {"head": 7, "resize": [32, 24]}
    spec = resolve_run_spec(system=SYSTEM, dataset="d", sets=["scale=2", "input.resize=[32,24]"])
    assert spec.params == {"scale": 2} and spec.input.resize == (32, 24)


# -- refusals: each names the file (or the option) and the field ------------------------------------------------


def test_missing_system_or_dataset(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(dataset="d")
    assert refused(exc)[:2] == (None, "--system") and "--system and --dataset are required" in str(exc.value)
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(system=SYSTEM)
    assert refused(exc)[1] == "--dataset"
    config = write(tmp_path / "spec.yaml", {"system": SYSTEM, "params": {}})
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(config=config)
    assert refused(exc)[:2] == (str(config), "dataset") and "names no dataset" in str(exc.value)
    assert resolve_run_spec(config=config, dataset="d").dataset == "d"  # the flag fills it in


def test_unknown_system_from_the_flag_or_the_config(tmp_path: Path) -> None:
    with pytest.raises(RunnerError) as exc:
        resolve_run_spec(system="test_oracel", dataset="d")
    file, field, text = refused(exc)
    assert (file, field) == (None, "--system") and "did you mean test_oracle?" in text
    config = write(tmp_path / "spec.yaml", {"system": "test_oracel", "dataset": "d"})
    with pytest.raises(RunnerError) as exc:
        resolve_run_spec(config=config)
    file, field, text = refused(exc)
    assert (file, field) == (str(config), "system") and "did you mean test_oracle?" in text


@pytest.mark.parametrize(
    ("content", "fragment"),
    [(None, "config file not found"), ("system: [unclosed\n", "not valid YAML/JSON at line 2"),
     ("- a\n- b\n", "expected a mapping"), ("just text\n", "expected a mapping")],
    ids=["missing", "not-yaml", "a-list", "a-scalar"],
)  # fmt: skip
def test_unreadable_config(tmp_path: Path, content: str | None, fragment: str) -> None:
    path = tmp_path / "spec.yaml"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(config=path)
    assert exc.value.file == str(path) and fragment in str(exc.value), str(exc.value)


def test_config_of_something_else(tmp_path: Path) -> None:
    path = write(tmp_path / "notes.yaml", {"title": "my notes", "items": [1, 2]})
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(config=path)
    assert exc.value.file == str(path) and "not a run config" in str(exc.value) and "items, title" in str(exc.value)


@pytest.mark.parametrize(
    ("data", "field", "fragment"),
    [({"system": SYSTEM, "datset": "d"}, "datset", "did you mean dataset?"),
     ({"spec": {"system": SYSTEM, "dataset": "d", "timeout": 3}}, "spec.timeout", "did you mean timeout_s?"),
     ({"spec": ["not", "a", "mapping"]}, "spec", "'spec' is not a mapping"),
     ({"system": SYSTEM, "dataset": "d", "params": [1, 2]}, "params", "'params' is not a mapping"),
     ({"system": SYSTEM, "dataset": "d", "params": {"scael": 1}}, "params.scael", "did you mean scale?"),
     ({"spec": {"system": SYSTEM, "dataset": "d", "params": {"scael": 1}}}, "spec.params.scael", "did you mean"),
     ({"system": SYSTEM, "dataset": "d", "input": {"hed": 3}}, "input.hed", "did you mean head?"),
     ({"system": SYSTEM, "dataset": "d", "timeout_s": "soon"}, "timeout_s", "number"),
     ({"system": SYSTEM, "dataset": "d", "backend": "cloud"}, "backend", "'local' or 'docker'")],
    ids=["key", "spec-key", "spec-not-mapping", "params-not-mapping", "param", "spec-param", "input", "type",
         "backend"],
)  # fmt: skip
def test_bad_config_fields(tmp_path: Path, data: dict, field: str, fragment: str) -> None:
    path = write(tmp_path / "spec.yaml", data)
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(config=path)
    assert (exc.value.file, exc.value.field) == (str(path), field), str(exc.value)
    assert fragment in str(exc.value), str(exc.value)


def test_a_flag_replaces_a_bad_config_value(tmp_path: Path) -> None:
    path = write(tmp_path / "spec.yaml", {"system": SYSTEM, "dataset": "d", "timeout_s": -1, "backend": "cloud"})
    spec = resolve_run_spec(config=path, timeout_s=5.0, backend="local")
    assert (spec.timeout_s, spec.backend) == (5.0, "local")


@pytest.mark.parametrize(
    ("content", "fragment"),
    [(None, "params file not found"), ("{scale: [", "not valid YAML/JSON"), ("[1, 2]", "expected a mapping"),
     ('{"scael": 1}', "did you mean scale?")],
    ids=["missing", "not-yaml", "a-list", "unknown-param"],
)  # fmt: skip
def test_bad_params_file(tmp_path: Path, content: str | None, fragment: str) -> None:
    path = tmp_path / "params.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(system=SYSTEM, dataset="d", params_file=path)
    assert exc.value.file == str(path) and fragment in str(exc.value), str(exc.value)
    if content and "scael" in content:
        assert exc.value.field == "scael"


@pytest.mark.parametrize(
    ("item", "field", "fragment"),
    [("scale", "--set", "is not key=value"), ("=3", "--set", "is not key=value"),
     ("scael=1", "--set scael", "did you mean scale?"), ("input.hed=3", "input.hed", "did you mean head?"),
     ("input.resize=[0,240]", "input.resize", "impossible")],
    ids=["no-equals", "no-key", "unknown-param", "unknown-input", "bad-input"],
)  # fmt: skip
def test_bad_set_items(tmp_path: Path, item: str, field: str, fragment: str) -> None:
    config = write(tmp_path / "spec.yaml", {"system": SYSTEM, "dataset": "d", "input": {"head": 3}})
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(config=config, sets=[item])
    assert (exc.value.file, exc.value.field) == (None, field), str(exc.value)  # the option, not the config file
    assert fragment in str(exc.value), str(exc.value)


def test_bad_flag_values_name_the_field() -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(system=SYSTEM, dataset="d", backend="cloud")
    assert (exc.value.file, exc.value.field) == (None, "backend")
    with pytest.raises(ConfigError) as exc:
        resolve_run_spec(system=SYSTEM, dataset="d", memory_limit_mb=0)
    assert (exc.value.file, exc.value.field) == (None, "memory_limit_mb")


def test_load_mapping_is_the_one_reader(tmp_path: Path) -> None:
    assert load_mapping(write(tmp_path / "a.json", {"x": 1}, as_json=True), "params") == {"x": 1}
    with pytest.raises(ConfigError, match="is a directory"):
        load_mapping(tmp_path, "params")


def test_a_spec_of_an_earlier_version_keeps_its_key(tmp_path: Path) -> None:
    """A spec with the vocabulary at its top level (as earlier versions wrote it into config.yaml) reads with the
    vocabulary as the system's parameter, and has the key the earlier version gave it: the keys below were computed
    by that version (a run with a vocabulary, one without, and a system without one)."""
    earlier = {"system": "orbslam3", "dataset": "synthetic_trail", "params": {"n_features": 2000},
               "vocab": "/data/ORBvoc.txt", "backend": "local", "repeat": 2}  # fmt: skip
    spec = RunSpec.model_validate(earlier)
    assert spec.params == {"n_features": 2000, "vocab": "/data/ORBvoc.txt"}
    assert spec.key("v1") == "4dac10244c2413e492c8af77" and spec.params_hash() == "9fcfae019e5901f6"
    now = RunSpec(system="orbslam3", dataset="synthetic_trail", params={"n_features": 2000, "vocab": "/data/ORBvoc.txt"},
                  backend="local", repeat=2)  # fmt: skip
    assert now == spec
    without = RunSpec.model_validate({**earlier, "vocab": None})
    assert without.params == {"n_features": 2000} and without.key("v1") == "232bc901d5084276f23f81f4"
    assert RunSpec(system="dso", dataset="synthetic_trail", backend="docker").key("v1") == "8b6007e7fe8f6c1fb0362246"
    config = write(tmp_path / "config.yaml", {"run": {"run_id": "x"}, "spec": earlier})
    assert resolve_run_spec(config=config, repeat=2).key("v1") == spec.key("v1")  # rerun of an earlier run directory


def test_input_option_sets_a_declared_input_and_refuses_another(tmp_path: Path) -> None:
    """``--input NAME=PATH`` sets the parameter of an input the system declares, the path made absolute, over a
    value from --set; an undeclared name is refused naming the option and the declared inputs, a system without
    inputs says it has none, and an item without a path is refused."""
    spec = resolve_run_spec(system="orbslam3", dataset="d", sets=["vocab=elsewhere.txt"])
    assert with_inputs(spec, {}) == spec
    given = with_inputs(spec, parse_input_items([f"vocab={tmp_path / 'sub' / '..' / 'v.txt'}"]))
    assert given.params["vocab"] == str((tmp_path / "v.txt").resolve())
    with pytest.raises(ConfigError, match="orbslam3 has no input 'vocabulary'") as info:
        with_inputs(spec, parse_input_items(["vocabulary=v.txt"]))
    assert info.value.field == "--input vocabulary" and info.value.expected == "one of: vocab"
    assert info.value.hint == "did you mean vocab?"
    with pytest.raises(ConfigError, match=f"{SYSTEM} has no input 'vocab'") as info:
        with_inputs(resolve_run_spec(system=SYSTEM, dataset="d"), {"vocab": tmp_path / "v.txt"})
    assert info.value.expected == f"none: {SYSTEM} declares no inputs"
    for item in ("vocab", "vocab=", "=v.txt"):
        with pytest.raises(ConfigError, match="is not NAME=PATH") as info:
            parse_input_items([item])
        assert info.value.field == "--input"


def test_declared_inputs_are_file_parameters_of_their_system() -> None:
    """Every input a registered system declares is one of its parameters, a path with a default (None: the
    system's own); the ORB systems declare their vocabulary, the others nothing."""
    from harness.run.systems import get_runner, system_names

    for name in system_names():
        runner = get_runner(name)
        for declared in declared_inputs(name):
            field = runner.Params.model_fields[declared]
            assert "Path" in str(field.annotation) and field.default is None, (name, declared)
    assert {n: declared_inputs(n) for n in system_names() if declared_inputs(n)} == {
        "orbslam2": ("vocab",), "orbslam3": ("vocab",)}
