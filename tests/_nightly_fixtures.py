"""Three real nights of the nightly regression, run once per test session and shared by the nightly tests
(tests/test_experiments_nightly.py, tests/test_nightly_history.py): orbslam3 on the 70-frame trail clip, 3
repeats a night; a baseline at 1000 ORB features, a rerun of the same configuration (with JUnit XML), and a
degraded change (150 features, the injected regression) through the CLI, with JUnit XML."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from harness.experiments.nightly.run import NightlyResult

#: A clip on which 150 ORB features per image lose track that 1000 features keep (measured, see docs).
NIGHTLY_FRAMES = 70
NIGHTLY_REPEATS = 3
NIGHTLY_ARM = "orbslam3/trail_clip80/default"


@dataclass(frozen=True)
class ThreeNights:
    """The nights' results under ``root`` (the nightly root), their experiment files and JUnit files in ``tmp``."""

    tmp: Path
    root: Path
    created: NightlyResult  # the baseline night
    rerun: NightlyResult  # the unchanged rerun
    degraded: subprocess.CompletedProcess[str]  # `harness nightly` on the 150-feature suite


@pytest.fixture(scope="session")
def three_nights(tmp_path_factory: pytest.TempPathFactory) -> ThreeNights:
    from _experiments_fixtures import clip_dataset, harness_env, write_experiment

    from harness.experiments.nightly.run import run_nightly

    tmp = tmp_path_factory.mktemp("three-nights")
    dataset, root = clip_dataset(), tmp / "nightly"
    good = write_experiment(tmp / "nightly.yaml", "nightly_test", dataset, params={"n_features": 1000},
                            repeats=NIGHTLY_REPEATS, frames=NIGHTLY_FRAMES)  # fmt: skip
    created = run_nightly(good, "main", root=root, update_baseline=True, workers=2)
    rerun = run_nightly(good, "main", root=root, workers=2, junit_path=tmp / "pass.xml")
    degraded = write_experiment(tmp / "nightly150.yaml", "nightly_test", dataset, params={"n_features": 150},
                                repeats=NIGHTLY_REPEATS, frames=NIGHTLY_FRAMES)  # fmt: skip
    cmd = [sys.executable, "-m", "harness", "nightly", str(degraded), "--baseline", "main", "--root", str(root),
           "--junit", str(tmp / "fail.xml"), "--workers", "2", "-q"]  # fmt: skip
    proc = subprocess.run(cmd, env=harness_env(), capture_output=True, text=True, timeout=600, check=False)
    return ThreeNights(tmp, root, created, rerun, proc)


#: The scenes of the generated nightly of tests/test_nightly_scenes.py: each with its own level of tracking (the
#: baseline's tracked fraction there), as the seeds of a synthetic preset differ.
SCENE_LEVELS = {"seed0": 0.55, "seed1": 0.7, "seed2": 0.8, "seed3": 0.9, "seed4": 0.95}
SCENE_ARM = "orbslam3/synthetic_forest/default"


def scene_runs(prefix: str, levels: dict[str, float], *, repeats: int = 2, arm: str = SCENE_ARM) -> list:
    """Generated runs of one arm on the scenes of ``levels``: ``repeats`` runs a scene at tracked fraction
    level +- 0.01 (status ok above 0.5, else lost) and an ATE that grows as tracking falls."""
    from harness.experiments.nightly.baselines import NightlyRun

    out = []
    for scene, level in levels.items():
        for repeat in range(repeats):
            tracked = round(level + (0.01 if repeat % 2 else -0.01), 4)
            metrics = {"tracked_fraction": tracked, "ate_sim3_rmse": round(0.05 + 0.2 * (1.0 - tracked), 4)}
            out.append(NightlyRun(arm, repeat, f"{prefix}-{scene}-{repeat}", "ok" if tracked > 0.5 else "lost",
                                  metrics, scene))  # fmt: skip
    return out
