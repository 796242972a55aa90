"""A small fabricated-but-realistic paper sweep for the study's findings: real generator ground truth of a short
out-and-back walk (the trail_long preset, 12 m out and back, camera at 1.4 m), and run folders written by the
harness's own writers (frames.csv, trajectory.tum, points.ply, log.txt, metrics.json, config.yaml) with what the
systems really print, stored in a real runs.sqlite.

Each run's estimate is the ground truth in its own map frame (scale 0.3, shifted and turned about z); its map
points are ground points (z = 0) and tree points (z 1.5-6 m) along the path, moved into the same map frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from harness.run.contract import ExecOutcome, SystemOutput
from harness.run.folder import RunFolder
from harness.run.rundir import harness_info, host_info
from harness.run.schema import DatasetInfo, HarnessInfo, HostInfo, RunConfig, RunInfo, RunMetrics, SystemInfo
from harness.synth.presets import SynthParams
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

CLIP_NAME = "findings_out_back90"
MAP_SCALE = 0.3


def generated_clip(params: SynthParams, name: str) -> str:
    """The sequence of ``params`` under the data root as ``name`` (generated once per session)."""
    from harness.settings import data_root
    from harness.synth.embedded import ensure_generated

    return str(ensure_generated(params, data_root() / name, progress=False, workers=1))


def out_and_back_clip() -> str:
    """90 frames at 5 Hz, 160x120, of the trail_long preset walking 12 m out and back."""
    from harness.synth.presets import make_params

    return generated_clip(make_params("trail_long", frames=90, fps=5.0, seed=0, camera={"width": 160, "height": 120},
                                      motion={"length_m": 12.0}), CLIP_NAME)


@dataclass
class FakeRun:
    """What one fabricated run does: which frames it tracks, its status, its map (ground and tree points),
    its return/outbound ratio with interval, and the lines its system prints."""

    system: str
    params: dict
    repeat: int
    status: str
    tracked: slice | None
    n_ground: int = 0
    n_trees: int = 0
    ratio: tuple[float, float, float] | None = None
    stdout: list[str] = field(default_factory=list)
    scene: int = 0  # the scene of its family (write_fake_sweep with a family)
    family: str = ""  # the scene family it runs on ("": the clip itself)
    return_scale: float = 1.0  # the estimate's return-leg steps scaled by this (its return/outbound ratio)


def _map_frame(p: np.ndarray) -> np.ndarray:
    """World (ground-truth) points into a run's map frame: turned 30 deg about z, scaled, shifted."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return MAP_SCALE * p @ rot.T + np.array([1.0, -2.0, 0.5])


def _map_points(gt: Trajectory, run: FakeRun, rng: np.random.Generator) -> np.ndarray:
    k = rng.integers(0, len(gt), run.n_ground + run.n_trees)
    side = rng.choice([-1.0, 1.0], len(k)) * rng.uniform(0.3, 3.0, len(k))
    xy = gt.positions[k, :2] + np.column_stack([side, rng.uniform(-0.5, 0.5, len(k))])
    z = np.concatenate([rng.uniform(-0.1, 0.1, run.n_ground), rng.uniform(1.5, 6.0, run.n_trees)])
    return _map_frame(np.column_stack([xy, z]))


def _legs_scaled(p: np.ndarray, return_scale: float) -> np.ndarray:
    """Positions (N,3) whose steps after the farthest point from the start (the turn) are scaled by
    ``return_scale``."""
    k = int(np.argmax(np.linalg.norm(p[:, :2] - p[0, :2], axis=1)))
    steps = np.diff(p, axis=0)
    steps[k:] *= return_scale
    return np.vstack((p[:1], p[0] + np.cumsum(steps, axis=0)))


def write_fake_run(run_dir: Path, clip: str, gt: Trajectory, run: FakeRun, rng: np.random.Generator) -> dict:
    """The run folder; returns its metrics."""
    run_dir.mkdir(parents=True)
    n = len(gt)
    tracked = np.zeros(n, bool)
    if run.tracked is not None:
        tracked[run.tracked] = True
    positions = np.where(tracked[:, None], _map_frame(_legs_scaled(gt.positions, run.return_scale)), np.nan)
    quat = np.where(tracked[:, None], gt.quat_xyzw, np.nan)
    state = np.where(tracked, "ok", "lost" if run.tracked is not None else "not_initialised").astype(object)
    frames = FrameTable(index=np.arange(n), timestamps_s=gt.timestamps_s, state=state,
                        segment=np.where(tracked, 0, -1), positions=positions, quat_xyzw=quat,
                        n_tracked_points=np.where(tracked, 150, 0), process_ms=np.full(n, 20.0))
    folder = RunFolder(run_dir)
    folder.write_frames(frames, None)
    points = _map_points(gt, run, rng) if run.n_ground + run.n_trees else None
    folder.write_outputs(frames, SystemOutput(frames=[], points=points))
    work = run_dir / "work"
    work.mkdir()
    (work / "stdout.log").write_text("\n".join(run.stdout) + "\n")
    (work / "stderr.log").write_text("")
    outcome = ExecOutcome(0, None, False, False, 10.0, 100.0, work / "stdout.log", work / "stderr.log")
    folder.write_log([f"harness: {run.system} on {clip}"], outcome, [f"status: {run.status}"])
    folder.write_config(_config(run_dir.name, clip, run, n, gt))
    metrics = {"status": run.status, "n_frames": n, "n_tracked": int(tracked.sum()),
               "tracked_fraction": float(tracked.mean()), "n_map_points": run.n_ground + run.n_trees}
    if run.ratio is not None:
        metrics.update(return_outbound_scale_ratio=run.ratio[0], return_outbound_scale_ratio_ci95=list(run.ratio[1:]),
                       scale_drift_source="ground truth")
    zero = dict.fromkeys(("n_losses", "longest_tracked_run", "n_reinits", "n_relocalisations", "n_segments"), 0)
    folder.write_metrics(RunMetrics(**zero, longest_tracked_fraction=0.0, runtime_s=10.0, **metrics))
    return metrics


def _config(run_id: str, clip: str, run: FakeRun, n: int, gt: Trajectory) -> RunConfig:
    """The run's config.yaml: the dataset it read (``clip``) and what ran, the rest as a run records it."""
    stamp = "2026-01-01T00:00:00.000000Z"
    return RunConfig(
        run=RunInfo(run_id=run_id, key=run_id, repeat=run.repeat, started_utc=stamp, finished_utc=stamp),
        system=SystemInfo(name=run.system, version="fabricated", backend="local", argv=[]),
        params=dict(run.params),
        dataset=DatasetInfo(name=Path(clip).name, path=clip, input={}, n_frames=n,
                            duration_s=float(gt.timestamps_s[-1] - gt.timestamps_s[0]), fps=5.0, ground_truth=True,
                            gps=False, materialised=False),
        calibration={}, limits={}, appearance=None, harness=HarnessInfo(**harness_info()),
        host=HostInfo(**host_info()), spec={"system": run.system, "dataset": clip, "params": dict(run.params)},
    )  # fmt: skip


PAPER_YAML = Path(__file__).resolve().parent.parent / "experiments" / "paper.yaml"
RETURN_YAML = PAPER_YAML.with_name("paper_return.yaml")
CLAIM_KEYS = ("names", "analogues", "claims", "return_leg", "loop_closure", "density", "ground", "families")


def paper_claim_fields() -> dict:
    """The claims of the shipped experiments/paper.yaml (its ``study:`` keys that state the paper's claims), with
    the return-leg claims of experiments/paper_return.yaml (the experiment that goes out and back)."""
    study = yaml.safe_load(PAPER_YAML.read_text())["study"]
    out = {k: study[k] for k in CLAIM_KEYS if k in study}
    out["return_leg"] = yaml.safe_load(RETURN_YAML.read_text())["study"]["return_leg"]
    return out


def paper_study():
    """The ``study:`` of the shipped experiments/paper.yaml, validated."""
    from harness.experiments.config import load_experiment

    return load_experiment(PAPER_YAML).study


def scene_path(root: Path, clip: str, family: str, scene: int) -> str:
    """Scene ``scene`` of ``family``: a folder under ``root/scenes`` linked to the generated ``clip`` (every
    scene shares its frames; the runs on it differ)."""
    path = root / "scenes" / f"{family}_seed{scene}"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.symlink_to(Path(clip), target_is_directory=True)
    return str(path)


def write_fake_sweep(root: Path, clip: str, runs: list[FakeRun]) -> Path:
    """experiment.yaml, plan.json, runs.sqlite and a run folder per run of ``runs``, under ``root/sweep``; a run
    with a ``family`` runs on its scene of that family (:func:`scene_path`), recorded in plan.json."""
    from harness.formats.tum import read_tum
    from harness.run.api import RunRecord
    from harness.run.store import ResultsStore

    sweep = root / "sweep"
    sweep.mkdir(parents=True)
    gt = read_tum(Path(clip) / "groundtruth.tum")
    systems = list(dict.fromkeys(r.system for r in runs))
    exp = {"name": "findings", "systems": systems, "datasets": [clip], "repeats": max(r.repeat for r in runs) + 1,
           "system_grid": {"orbslam2": {"n_features": [1000, 3000]}},
           "study": {"compare": "n_features", "appearance_datasets": [], **paper_claim_fields()}}
    (sweep / "experiment.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    rng = np.random.default_rng(0)
    plan = []
    with ResultsStore(sweep / "runs.sqlite") as store:
        for k, run in enumerate(runs):
            label = ",".join(f"{a}={b}" for a, b in run.params.items()) or "default"
            arm = f"{run.system}/{run.family or CLIP_NAME}/{label}"
            key = f"key{k:03d}"
            run_dir = sweep / "runs" / f"run{k:03d}"
            dataset = scene_path(root, clip, run.family, run.scene) if run.family else clip
            metrics = write_fake_run(run_dir, dataset, gt, run, rng)
            entry = {"key": key, "arm_id": arm, "repeat": run.repeat, "system": run.system, "dataset": dataset,
                     "params": run.params, "varied": list(run.params)}
            if run.family:
                entry.update(family=run.family, scene=f"seed{run.scene}")
            plan.append(entry)
            store.add(RunRecord(run_id=f"run{k:03d}", key=key, run_dir=run_dir, status=run.status, metrics=metrics,
                                params=run.params, system=run.system, dataset=dataset, repeat=run.repeat))
    (sweep / "plan.json").write_text(json.dumps({"runs": plan}, indent=1))
    return sweep
