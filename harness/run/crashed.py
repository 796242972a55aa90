"""The run folder and record of a run that never finished: the process running it died (a sweep's pool worker
killed), so there is no system output, only why. Written by :class:`~harness.run.folder.RunFolder` like any
other run, it reads back through the same typed readers and passes the same schema (no frames, no poses)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from harness.run.contract import RunStatus
from harness.run.execute import dataset_label, new_run_id, utc_stamp
from harness.run.folder import RunFolder
from harness.run.model import RunRecord, RunSpec
from harness.run.rundir import frame_arrays, harness_info, host_info
from harness.run.schema import DatasetInfo, HarnessInfo, HostInfo, RunConfig, RunInfo, RunMetrics, SystemInfo
from harness.run.systems import get_runner


def write_crashed_run(spec: RunSpec, key: str, repeat: int, reason: str) -> RunRecord:
    """The ``crashed`` record of the run of ``spec`` (under ``key``, repeat ``repeat``), with its run folder
    under ``spec.out_root``: config.yaml, metrics.json (status crashed, ``failure`` = ``reason``), an empty
    frames.csv and trajectory.tum, and a log.txt that says why."""
    now = time.time()
    version = get_runner(spec.system).version(spec.backend)
    run_id = new_run_id(key, repeat, now)
    folder = RunFolder(Path(spec.out_root) / spec.system / dataset_label(spec.dataset) / run_id)
    metrics = RunMetrics(status=RunStatus.crashed, failure=reason, n_frames=0, n_tracked=0, tracked_fraction=0.0,
                         n_losses=0, longest_tracked_run=0, longest_tracked_fraction=0.0, n_reinits=0,
                         n_relocalisations=0, n_segments=0, runtime_s=0.0)  # fmt: skip
    stamp = utc_stamp(now)
    config = RunConfig(
        run=RunInfo(run_id=run_id, key=key, repeat=repeat, started_utc=stamp, finished_utc=stamp),
        system=SystemInfo(name=spec.system, version=version, backend=spec.backend, image=None, argv=[]),
        params=dict(spec.params),
        dataset=DatasetInfo(name=dataset_label(spec.dataset), path=str(spec.dataset),
                            input=spec.input.model_dump(mode="json"), n_frames=0, duration_s=0.0, fps=None,
                            ground_truth=False, gps=False, materialised=False),
        calibration={}, resolved_inputs={}, appearance=None,
        limits={"timeout_s": spec.timeout_s, "memory_limit_mb": spec.memory_limit_mb, "cpus": spec.cpus,
                "lost_below": spec.lost_below},
        harness=HarnessInfo(**harness_info()), host=HostInfo(**host_info()), spec=spec.model_dump(mode="json"),
    )  # fmt: skip
    folder.path.mkdir(parents=True)
    frames, _ = frame_arrays(np.zeros(0, dtype=np.int64), np.zeros(0), [])
    folder.write_frames(frames, None)
    folder.write_outputs(frames, None)
    folder.write_metrics(metrics)
    folder.write_config(config)
    folder.write_log([f"run {run_id}", f"system {spec.system} on {spec.dataset}"], None,
                     [f"status crashed: {reason}"])  # fmt: skip
    return RunRecord(run_id=run_id, key=key, run_dir=folder.path, status=RunStatus.crashed.value,
                     metrics=metrics.model_dump(mode="json"), params=dict(spec.params), system=spec.system,
                     dataset=dataset_label(spec.dataset), repeat=repeat, version=version, backend=spec.backend,
                     params_hash=spec.params_hash(), created_at=now)  # fmt: skip
