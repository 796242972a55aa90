"""ORB-SLAM2, DSO, LSD-SLAM and SVO for real, in their images, through the whole run pipeline.

Each system's positive control: a sequence it is known to handle, so that a failure in the forest can be told
apart from a broken adapter. DSO and ORB-SLAM2 (3000 features) on the synthetic trail; SVO and LSD-SLAM on the
synthetic nadir survey (a drone looking straight down at the forest floor: the sequences SVO was designed for).
The images are built by ``.ci/run`` from the pinned upstream archives (or here, on first use).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.run.api import InputOptions, RunSpec, execute_run

pytestmark = [pytest.mark.docker, pytest.mark.slow]

# system, dataset, params, minimum tracked fraction, minimum correct fraction, maximum Sim(3) ATE RMSE (m); every
# run at the default lockstep pacing, so the verdict does not depend on what else the machine is doing
CONTROLS = [
    ("dso", "synthetic_trail", {}, 0.9, 0.9, 0.05),
    ("orbslam2", "synthetic_trail", {"n_features": 3000}, 0.8, 0.8, 0.05),  # its first 75 frames (HEAD)
    ("svo", "synthetic_survey", {}, 0.8, 0.8, 0.05),
    ("lsd_slam", "synthetic_survey", {}, 0.8, 0.8, 0.05),
    ("lsd_slam", "synthetic_sideways", {}, 0.8, 0.8, 0.1),  # a 7.6 m walk: 1.3 % of it
]

#: frames of the control a system runs on (all when absent): ORB-SLAM2 at 3000 features does every local bundle
#: adjustment to the end in lockstep, about 2 s of CPU a frame here, so its control is the trail's first quarter (1.5 m)
HEAD = {"orbslam2": 75}


@pytest.mark.parametrize("system,dataset,params,min_tracked,min_correct,max_ate", CONTROLS,
                         ids=[f"{c[0]}-{c[1]}" for c in CONTROLS])  # fmt: skip
def test_positive_control(
    classic_image, tmp_path: Path, system: str, dataset: str, params: dict, min_tracked: float, min_correct: float,
    max_ate: float,
) -> None:
    classic_image(system)
    spec = RunSpec(system=system, dataset=dataset, params=params, backend="docker", out_root=tmp_path / "runs",
                   timeout_s=1200.0, appearance=False, input=InputOptions(head=HEAD.get(system)))  # fmt: skip
    record = execute_run(spec)
    m = record.metrics
    summary = (f"{system} on {dataset}: {record.status}, tracked {m.get('tracked_fraction')}, correct "
               f"{m.get('correct_fraction')}, ATE {m.get('ate_sim3_rmse')}")
    assert record.status == "ok", summary
    assert m["tracked_fraction"] >= min_tracked, summary
    assert m["correct_fraction"] >= min_correct and m["correct_reference"] == "ground_truth", summary
    assert m["ate_sim3_rmse"] is not None and m["ate_sim3_rmse"] < max_ate, summary
    assert m["pacing"] == {"mode": "lockstep"} and m["cpu_s"] is not None and m["cpu_s"] > 0, summary
    run_dir = Path(record.run_dir)
    assert (run_dir / "trajectory.tum").stat().st_size > 0 and (run_dir / "points.ply").is_file()
    assert "harness: pacing lockstep" in (run_dir / "log.txt").read_text()  # the driver says how it fed the frames


def test_lsd_slam_claims_the_trail_but_diverges(classic_image, tmp_path: Path) -> None:
    """LSD-SLAM reports a pose for almost every frame of the forward-moving trail while its estimate is metres off;
    with its two positive controls passing (the survey and the sideways sequence above), that is a finding about
    LSD-SLAM, and the status must say so rather than take the system's word."""
    classic_image("lsd_slam")
    spec = RunSpec(system="lsd_slam", dataset="synthetic_trail", backend="docker", out_root=tmp_path / "runs",
                   timeout_s=1200.0, appearance=False)  # fmt: skip
    record = execute_run(spec)
    m = record.metrics
    summary = f"{record.status}, tracked {m.get('tracked_fraction')}, correct {m.get('correct_fraction')}"
    assert record.status == "diverged", summary
    assert m["correct_fraction"] < 0.5 and m["tracked_fraction"] > m["correct_fraction"], summary


def test_every_system_is_ready_on_its_default_backend_once_the_images_exist(classic_image, built_image) -> None:
    """What `.ci/run` leaves behind: `harness systems` says all seven systems are ready, the classic four on docker."""
    import os
    import subprocess
    import sys

    from harness.images.build import system_statuses

    for system in ("orbslam2", "dso", "lsd_slam", "svo"):
        classic_image(system)
    for system in ("orbslam3", "colmap"):
        built_image(system)
    rows = {row.system: row for row in system_statuses()}
    assert {name: (row.local, row.docker) for name, row in rows.items() if not row.ready} == {}
    assert all(rows[s].usable_backends[0] == "docker" for s in ("orbslam2", "dso", "lsd_slam", "svo"))
    out = subprocess.run([sys.executable, "-m", "harness", "systems"], capture_output=True, text=True, check=True,
                         env={**os.environ, "COLUMNS": "120"}).stdout  # fmt: skip
    for name in rows:
        line = next(line for line in out.splitlines() if line.split()[:1] == [name])
        assert line.split()[1] == "yes", line
