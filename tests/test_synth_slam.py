"""The point of the synthetic forest: ORB-SLAM3 at default settings tracks the catalog's
`synthetic_trail`, and tracks measurably less of `synthetic_forest`, where lighting change and wind are turned up
(and the motion is a drone's). Real runs of the real system on the real catalog datasets."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.run.api import RunSpec, execute_run
from harness.vocab import default_vocabulary

pytestmark = pytest.mark.slow


def _tracked(dataset: str, out: Path, vocab: Path) -> float:
    rec = execute_run(RunSpec(system="orbslam3", dataset=dataset, out_root=out, params={"vocab": str(vocab.resolve())}, appearance=False,
                              timeout_s=600))  # fmt: skip
    assert rec.status in {"ok", "lost", "not_initialised"}, rec.metrics.get("failure")
    return float(rec.metrics["tracked_fraction"] or 0.0)


def test_orbslam3_tracks_the_trail_and_loses_the_windy_dappled_forest(tmp_path: Path) -> None:
    vocab = default_vocabulary()
    # ORB-SLAM3's threads make runs differ: the trail must reach 90 % in one of two runs (measured: 99.3 % in
    # 3 of 3 paced runs on a quiet machine), while the forest stays well below it
    trail = _tracked("synthetic_trail", tmp_path, vocab)
    if trail < 0.9:
        trail = max(trail, _tracked("synthetic_trail", tmp_path, vocab))
    forest = _tracked("synthetic_forest", tmp_path, vocab)
    assert trail >= 0.9, f"synthetic_trail tracked {trail:.1%}"
    assert forest < trail - 0.2, f"synthetic_forest tracked {forest:.1%} against the trail's {trail:.1%}"
