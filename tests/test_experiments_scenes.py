"""Scene families: an experiment's replicates are scenes (seeded synthetic worlds or several real sequences),
each generated once, every arm on every scene; reruns only on the scenes asked for."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from harness.errors import ConfigError
from harness.experiments.config import load_experiment, parse_experiment
from harness.experiments.sweep.run import plan_sweep
from harness.experiments.sweep.sweepdir import read_plan, read_sweep_experiment, write_sweep_files
from harness.synth.embedded import catalog_params

FAMILY = """
name: scenes
systems: [orbslam3]
datasets:
  - {name: synthetic_forest, scenes: 3, repeat_scenes: 1, synth: {frames: 4, motion: {length_m: 1.0},
     camera: {width: 64, height: 48}}}
  - synthetic_trail
grid:
  n_features: [1000, 3000]
repeats: 2
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    return path


def test_every_arm_runs_on_every_scene_and_reruns_only_where_asked(tmp_path: Path) -> None:
    exp = load_experiment(_write(tmp_path, FAMILY))
    plan = exp.plan(tmp_path / "out")
    forest = [r for r in plan if r.arm.dataset == "synthetic_forest"]
    assert {r.arm.arm_id for r in forest} == {"orbslam3/synthetic_forest/n_features=1000",
                                              "orbslam3/synthetic_forest/n_features=3000"}
    per_arm = Counter((r.arm.arm_id, r.scene) for r in forest)
    assert per_arm == {(a, s): (2 if s == "seed0" else 1) for a in {r.arm.arm_id for r in forest}
                       for s in ("seed0", "seed1", "seed2")}
    # one folder per scene, the same for every arm, and the same plan from the same file
    paths = {r.scene: r.spec.dataset for r in forest}
    assert len(set(paths.values())) == 3 and all("scenes" in Path(p).parts for p in paths.values())
    assert [r.key for r in plan] == [r.key for r in load_experiment(_write(tmp_path, FAMILY)).plan(tmp_path / "out")]
    trail = [r for r in plan if r.arm.dataset == "synthetic_trail"]
    assert {(r.scene, r.spec.dataset) for r in trail} == {("synthetic_trail", "synthetic_trail")}
    scenes = exp.scenes()["synthetic_forest"]
    assert [s.params.seed for s in scenes] == [0, 1, 2]
    expected = catalog_params("synthetic_forest", {"frames": 4, "motion": {"length_m": 1.0},
                                                   "camera": {"width": 64, "height": 48}, "seed": 2})
    assert scenes[2].params == expected
    assert scenes[2].params.lighting == catalog_params("synthetic_forest").lighting  # the preset's statistics


def test_a_costly_system_runs_on_the_first_scenes_only(tmp_path: Path) -> None:
    text = FAMILY.replace("systems: [orbslam3]", "systems: [orbslam3, orbslam2]\nsystem_scenes: {ORBSLAM2: 2}")
    plan = load_experiment(_write(tmp_path, text)).plan(tmp_path / "out")
    scenes = {s: sorted({r.scene for r in plan if r.arm.system == s and r.arm.dataset == "synthetic_forest"})
              for s in ("orbslam3", "orbslam2")}
    assert scenes == {"orbslam3": ["seed0", "seed1", "seed2"], "orbslam2": ["seed0", "seed1"]}
    with pytest.raises(ConfigError, match="system_scenes names"):
        load_experiment(_write(tmp_path, FAMILY + "system_scenes: {dso: 1}\n"))


@pytest.mark.parametrize(("entry", "words"), [
    ("{name: synthetic_forest, scenes: 0}", "scenes must be 1..200"),
    ("{name: my_forest, scenes: 3}", "needs a synthetic catalog name"),
    ("{name: synthetic_forest, scenes: 3, synth: {seed: 4}}", "synth.seed is the scene's"),
    ("{name: synthetic_forest, scenes: 3, synth: {framez: 4}}", "framez"),
    ("{name: synthetic_forest, scenes: 3, synth: {frames: 1}}", "frames"),
    ("{name: sfu, scenes: [a, b], synth: {frames: 4}}", "synth applies to a synthetic family"),
    ("{name: sfu, scenes: [a, a]}", "lists 'a' twice"),
    ("{name: sfu, scenes: []}", "lists no dataset"),
    ("{name: synthetic_forest, scenes: 2, sceens: 3}", "unknown key"),
])
def test_a_bad_family_is_refused_naming_the_field(entry: str, words: str) -> None:
    data = {"name": "x", "systems": ["orbslam3"], "datasets": [entry]}
    import yaml

    data["datasets"] = [yaml.safe_load(entry)]
    with pytest.raises(ConfigError) as err:
        parse_experiment(data, source="exp.yaml")
    text = str(err.value)
    assert words in text and "exp.yaml" in text and "datasets.0" in text


def test_two_entries_of_one_family_name_are_refused() -> None:
    data = {"name": "x", "systems": ["orbslam3"],
            "datasets": ["synthetic_forest", {"name": "synthetic_forest", "scenes": 2}]}
    with pytest.raises(ConfigError, match="duplicate entries"):
        parse_experiment(data, source="exp.yaml")


def test_a_real_family_is_its_sequences_relative_to_the_file(tmp_path: Path) -> None:
    text = FAMILY.replace("  - synthetic_trail\n", "  - {name: sfu_forest, scenes: [./seq/dry, ./seq/wet]}\n")
    path = _write(tmp_path, text)
    plan = load_experiment(path).plan(tmp_path / "out", base_dir=path.parent)
    real = {(r.scene, r.spec.dataset) for r in plan if r.arm.dataset == "sfu_forest"}
    assert real == {("dry", str(tmp_path / "seq" / "dry")), ("wet", str(tmp_path / "seq" / "wet"))}


def test_scenes_are_generated_once_and_the_plan_records_family_and_scene(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_DATA", str(tmp_path / "data"))
    text = FAMILY.replace("  - synthetic_trail\n", "").replace("n_features: [1000, 3000]", "n_features: [1000]")
    path = _write(tmp_path, text)
    exp = load_experiment(path)
    plan = plan_sweep(exp, tmp_path / "sweep" / "runs", path.parent)
    folders = sorted(f for f in (tmp_path / "data" / "scenes").iterdir() if f.is_dir())
    assert [f.name.split("_")[2] for f in folders] == ["seed0", "seed1", "seed2"]
    assert all(len(list((f / "images").glob("*.png"))) == 4 for f in folders)
    stamps = [(f / "manifest.json").stat().st_mtime_ns for f in folders]
    plan_sweep(exp, tmp_path / "sweep" / "runs", path.parent)  # reused, not generated again
    assert [(f / "manifest.json").stat().st_mtime_ns for f in folders] == stamps
    write_sweep_files(tmp_path / "sweep", exp, plan)
    entries = read_plan(tmp_path / "sweep")
    assert {(e.family, e.scene) for e in entries} == {("synthetic_forest", f"seed{k}") for k in range(3)}
    again = read_sweep_experiment(tmp_path / "sweep").plan(tmp_path / "sweep" / "runs")
    assert [r.key for r in again] == [r.key for r in plan]  # the resolved experiment.yaml plans the same runs


def test_a_plan_written_before_scene_families_reads_one_scene_a_dataset(tmp_path: Path) -> None:
    runs = [{"key": "k", "arm_id": "orbslam3/clip/default", "repeat": 0, "system": "orbslam3",
             "dataset": "/data/clip", "params": {}, "varied": []}]
    (tmp_path / "plan.json").write_text(json.dumps({"runs": runs}))
    (entry,) = read_plan(tmp_path)
    assert (entry.family, entry.scene) == ("/data/clip", "clip")
