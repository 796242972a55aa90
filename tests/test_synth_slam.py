"""The point of the synthetic forest: ORB-SLAM3 at default settings tracks the trail and loses the forest flight,
where lighting change and wind are turned up and the motion is a drone's. Both are scene 0 of the paper study's
families (`experiments/paper.yaml`: 100 frames over 5 m, 5 cm a frame), where the study measured the trail ok in 3
of 3 runs (98 % tracked) and the flight lost in 3 of 3 (16 % tracked). Real runs of the real system, judged
against the scene's ground truth."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.experiments.scenes import SceneFamily, ensure_scenes, entry_scenes
from harness.run.api import RunSpec, execute_run
from harness.vocab import default_vocabulary

pytestmark = pytest.mark.slow

#: The generator overrides of the paper study's families.
STUDY_CLIP = {"frames": 100, "motion": {"length_m": 5.0}}


def _run(family: str, out: Path, vocab: Path) -> tuple[str, float]:
    scene = entry_scenes(SceneFamily(name=family, scenes=1, synth=STUDY_CLIP), None)[0]
    ensure_scenes([scene])
    rec = execute_run(RunSpec(system="orbslam3", dataset=scene.dataset, out_root=out,
                              params={"vocab": str(vocab.resolve())}, appearance=False, timeout_s=600))
    assert rec.status in {"ok", "lost", "not_initialised"}, rec.metrics.get("failure")
    return rec.status, float(rec.metrics["tracked_fraction"] or 0.0)


def test_orbslam3_tracks_the_trail_and_loses_the_windy_dappled_forest(tmp_path: Path) -> None:
    vocab = default_vocabulary()
    # ORB-SLAM3's threads make runs differ: the trail must be ok in one of two runs
    trail_status, trail = _run("synthetic_trail", tmp_path, vocab)
    if trail_status != "ok":
        trail_status, trail = _run("synthetic_trail", tmp_path, vocab)
    forest_status, forest = _run("synthetic_forest", tmp_path, vocab)
    assert trail_status == "ok" and trail >= 0.9, f"synthetic_trail: {trail_status}, tracked {trail:.1%}"
    assert forest_status != "ok", f"synthetic_forest: ok, tracked {forest:.1%}"
    assert forest < trail - 0.2, f"synthetic_forest tracked {forest:.1%} against the trail's {trail:.1%}"
