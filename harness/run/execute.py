"""One run from spec to stored record: prepare, execute, collect, score, write the run directory, store the row."""

from __future__ import annotations

import logging
import os
import secrets
import shutil
import threading
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from harness.calibration import CalibrationSource
from harness.datasets.sequence import Sequence
from harness.errors import HarnessError, RunnerError
from harness.progress import ProgressFn, report
from harness.run.contract import (
    DRIVER_FRAMES,
    Backend,
    BadOutputError,
    ExecOutcome,
    ExecRequest,
    Runner,
    RunStatus,
    SystemOutput,
)
from harness.run.folder import RunFolder
from harness.run.model import InputOptions, RunRecord, RunSpec
from harness.run.resolved import ResolvedInput
from harness.run.rundir import FrameArrays, frame_arrays, harness_info, host_info
from harness.run.schema import (
    WORK,
    DatasetInfo,
    HarnessInfo,
    HostInfo,
    RunConfig,
    RunInfo,
    RunMetrics,
    SystemInfo,
)
from harness.run.status import classify
from harness.traj.run_score import RunScore, score_run

log = logging.getLogger(__name__)


def open_input(spec_dataset: str, options: InputOptions, progress: ProgressFn | None = None) -> Sequence:
    """The dataset (catalog name or path) cut and transformed by ``options`` (``progress``: its generation), with
    ``options.calibration`` over the dataset's own calibration when given."""
    from harness.catalog.named import open_sequence

    chosen: dict[str, Any] = {"camera": options.camera} if options.camera is not None else {}
    if options.calibration is not None:
        chosen["calibration"] = options.calibration
    seq = open_sequence(spec_dataset, progress=progress, **chosen) if progress else open_sequence(spec_dataset,
                                                                                                   **chosen)
    if options.rectify:
        from harness.datasets.rectify import rectified

        seq = rectified(seq)
    if options.skip:
        seq = seq.skip(options.skip)
    if options.start_s is not None or options.end_s is not None:
        seq = seq.time_range(options.start_s, options.end_s)
    if options.fps is not None:
        seq = seq.resample(options.fps)
    if options.head is not None:
        seq = seq.head(options.head)
    if options.crop != "none":
        seq = seq.crop(options.crop)
    if options.resize is not None:
        seq = seq.resize(*options.resize)
    if len(seq) == 0:
        cut = options.model_dump(exclude_defaults=True)
        raise HarnessError(f"dataset '{spec_dataset}' has no frames left after {cut}",
                           field="input")  # fmt: skip
    return seq


def dataset_label(dataset: str) -> str:
    """The run directory's dataset component: the catalog name, or the directory name of a path."""
    p = Path(dataset)
    return p.name if ("/" in dataset or p.exists()) else dataset


def utc_stamp(ts: float) -> str:
    return datetime.fromtimestamp(ts, UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def new_run_id(key: str, repeat: int, now: float) -> str:
    """``<UTC time>-<key prefix>-r<repeat>-<random>``: sortable and unique across concurrent processes."""
    stamp = datetime.fromtimestamp(now, UTC).strftime("%Y%m%dT%H%M%S")
    return f"{stamp}-{key[:8]}-r{repeat}-{secrets.token_hex(2)}"


class _ProgressWatcher:
    """Counts rows of driver_frames.csv while the system runs and reports them as ``task`` (a daemon thread)."""

    def __init__(self, path: Path, total: int, progress: ProgressFn | None, task: str, period_s: float = 0.25):
        self.path, self.total, self.progress, self.period_s = path, total, progress, period_s
        self.task = task
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True) if progress else None

    def _count(self) -> int:
        try:
            with open(self.path, "rb") as fh:
                return max(0, fh.read().count(b"\n") - 1)
        except OSError:
            return 0

    def _loop(self) -> None:
        while not self._stop.wait(self.period_s):
            report(self.progress, self.task, min(self._count(), self.total), self.total)

    def __enter__(self) -> _ProgressWatcher:
        if self._thread:
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join()
            report(self.progress, self.task, min(self._count(), self.total), self.total)


def _appearance(
    seq: Sequence, timestamps_s: np.ndarray
) -> tuple[dict[str, np.ndarray] | None, dict | None, np.ndarray]:
    """The appearance statistics of every fed frame (cached per dataset + settings), joined by timestamp, and the
    timestamps (s) of the table rows they were joined to (NaN where none)."""
    from harness.appearance import (
        STATISTICS,
        AppearanceSettings,
        cache_key,
        cached_statistics,
        join_by_timestamp,
    )

    settings = AppearanceSettings(fps=None, skip=0)
    table = cached_statistics(seq, settings)
    joined = join_by_timestamp(table, timestamps_s)
    info = {"settings": settings.model_dump(mode="json"), "cache_key": cache_key(seq, settings)}
    return {name: joined.values[name] for name in STATISTICS}, info, joined.timestamp_s


def _score(frames: FrameArrays, seq: Sequence) -> RunScore:
    """Tracking, correctness, ATE and scale drift of the fed frames against the sequence's references."""
    return score_run(
        frames.timestamps_s, frames.valid, frames.state, np.where(frames.segment < 0, 0, frames.segment),
        frames.positions, frames.quat_xyzw, ground_truth=seq.ground_truth, gps=seq.gps,
    )  # fmt: skip


def _pacing_notes(pacing: dict[str, Any] | None, seq: Sequence, wall_s: float, load: float | None) -> list[str]:
    """Why a realtime run may have measured the machine: its wall time per frame above the frame interval (the
    feed could not keep the clock), or a load average above the machine's cores while it ran."""
    if not pacing or pacing.get("mode") != "realtime" or len(seq) < 2:
        return []
    notes = []
    speed = float(pacing.get("playback_speed") or 0.0)  # 0: as fast as tracking returns, no clock to keep
    interval = seq.duration_s / (len(seq) - 1) / speed if speed > 0 else None
    per_frame = wall_s / len(seq)
    if interval is not None and per_frame > interval:
        notes.append(f"realtime run short of CPU: {per_frame * 1000:.1f} ms of wall time per frame against a frame "
                     f"interval of {interval * 1000:.1f} ms; the result measures this machine (use pacing: lockstep)")
    cores = os.cpu_count() or 1
    if load is not None and load > cores:
        notes.append(f"realtime run on a loaded machine: load average {load:.2f} above its {cores} cores; the result "
                     f"measures this machine (use pacing: lockstep)")
    return notes


def _metrics(
    score: RunScore,
    frames: FrameArrays,
    output: SystemOutput | None,
    outcome: ExecOutcome | None,
    seq: Sequence,
    status: RunStatus,
    failure: str | None,
    wall_s: float,
    pacing: dict[str, Any] | None,
    load: float | None,
    calibration: CalibrationSource | None = None,
) -> RunMetrics:
    """``metrics.json`` of a run: its score, the system's output and the process's outcome."""
    t = score.tracking
    ms = frames.process_ms[np.isfinite(frames.process_ms)]
    has_gt = seq.ground_truth is not None
    c = score.correctness
    drift = score.to_metrics()
    return RunMetrics(
        status=status,
        failure=failure,
        calibration=calibration,
        n_frames=t.n_frames,
        n_tracked=t.n_tracked,
        tracked_fraction=t.tracked_fraction,
        init_frame=t.init_frame,
        n_losses=t.n_losses,
        longest_tracked_run=t.longest_tracked_run,
        longest_tracked_fraction=t.longest_tracked_fraction,
        n_reinits=t.n_reinits,
        n_relocalisations=t.n_relocalisations,
        n_segments=t.n_segments,
        ate_sim3_rmse=score.ate_sim3_rmse,
        ate_coverage=score.ate_coverage if has_gt else None,
        ate_n_matched=score.ate.n_matched if score.ate else (0 if has_gt else None),
        scale_drift_pct_per_100m=score.scale_drift_pct_per_100m,
        scale_drift_ci95_pct_per_100m=score.scale_drift_ci95_pct_per_100m,
        scale_drift_method=score.scale_drift_method,
        scale_drift_windowed_pct_per_100m=score.scale_drift_windowed_pct_per_100m,
        scale_ratio_last_first=score.scale_ratio_last_first,
        return_outbound_scale_ratio=score.return_outbound_scale_ratio,
        return_outbound_scale_ratio_ci95=score.return_outbound_scale_ratio_ci95,
        return_outbound_scale_ratio_gps=score.return_outbound_scale_ratio_gps,
        return_outbound_scale_ratio_gps_ci95=score.return_outbound_scale_ratio_gps_ci95,
        scale_drift_source=score.scale_drift_source,
        gps_ape_sim3_rmse=score.gps_ape_sim3_rmse,
        n_correct=c.n_correct if c else None,
        correct_fraction=c.correct_fraction if c else None,
        correct_of_tracked=c.correct_of_tracked if c else None,
        correct_reference=c.reference if c else None,
        correct_bound_m=[float(b) for b in c.bounds_m] if c else None,
        scale_drift_gt_pct_per_100m=drift["scale_drift_gt_pct_per_100m"],
        scale_drift_gt_ci95_pct_per_100m=drift["scale_drift_gt_ci95_pct_per_100m"],
        scale_drift_gps_pct_per_100m=drift["scale_drift_gps_pct_per_100m"],
        scale_drift_gps_ci95_pct_per_100m=drift["scale_drift_gps_ci95_pct_per_100m"],
        pacing=pacing,
        cpu_s=outcome.cpu_s if outcome else None,
        load_average=load,
        runtime_s=outcome.wall_s if outcome else wall_s,
        ms_per_frame_median=float(np.median(ms)) if len(ms) else None,
        peak_rss_mb=outcome.peak_rss_mb if outcome else None,
        exit_code=outcome.exit_code if outcome else None,
        signal=outcome.signal if outcome else None,
        n_keyframes=len(output.keyframes) if output and output.keyframes is not None else 0,
        n_map_points=len(output.points) if output and output.points is not None else 0,
        score_notes=[*score.notes, *_pacing_notes(pacing, seq, outcome.wall_s if outcome else wall_s, load)],
        system=dict(output.notes) if output else {},
    )


def _check_first_frame(seq: Sequence) -> None:
    """Decode the first frame the system will see: a calibration that does not match the images, or an
    unreadable first image, is refused before anything runs."""
    for _ in seq:
        return


def _checked_appearance(seq: Sequence) -> tuple[dict[str, np.ndarray] | None, dict | None]:
    """:func:`_appearance`, with a cached table that is unreadable (truncated, corrupt) or lacks some of the frames
    fed (a table cut at a line boundary) dropped from the cache and computed again, once."""
    from harness.appearance import AppearanceSettings
    from harness.appearance.cache import cache_dir

    entry = cache_dir(seq, AppearanceSettings(fps=None, skip=0))
    cached = entry.exists()
    try:
        appearance, info, matched_s = _appearance(seq, seq.timestamps_s)
        if not cached or np.allclose(matched_s, seq.timestamps_s, atol=1e-6, equal_nan=False):
            return appearance, info
        problem: object = "it lacks some of the frames fed"
    except (HarnessError, ValueError, OSError) as exc:
        if not cached:
            raise
        problem = exc
    log.warning("appearance cache entry %s is unusable (%s): computing it again", entry, problem)
    shutil.rmtree(entry, ignore_errors=True)
    appearance, info, _ = _appearance(seq, seq.timestamps_s)
    return appearance, info


def run_once(spec: RunSpec, progress: ProgressFn | None = None) -> RunRecord:
    """See :func:`harness.run.api.execute_run`.

    Everything that can be checked is checked before the system starts: parameters, backend, dataset (its first
    frame against the calibration), output root (takes data), results store (opens, quick_check), the
    appearance statistics (computed now, or a bad cache entry recomputed) and the files the runner reads beyond the
    dataset (its resolved inputs, a default one built now). The run directory is written under a
    hidden temporary name and renamed into place only when complete; on any failure before that the temporary
    directory, and the input frames copied into it, are deleted. A failure to store the row after the rename keeps
    the complete run directory and raises one line naming it, with the command that re-imports it.
    """
    from harness.run.backends import get_backend
    from harness.run.partial import claimed_partial, partial_name, reclaim_partials
    from harness.run.safety import OutputError, output_error, preflight, remove_tree
    from harness.run.store import ResultsStore, StoreError, rebuild_hint
    from harness.run.systems import canonical_system, get_runner

    runner: Runner = get_runner(canonical_system(spec.system))
    params = runner.parse_params(dict(spec.params))
    reason = runner.unavailable_reason(spec.backend)
    if reason:
        raise RunnerError(reason, field="backend" if spec.backend not in runner.backends else "system")
    backend = get_backend(spec.backend)
    preflight(spec.out_root)  # before a synthetic dataset is generated or a runner's input file built
    reclaim_partials(spec.out_root)  # the unfinished folders of runs whose harness was killed
    seq = open_input(spec.dataset, spec.input, progress)
    _check_first_frame(seq)
    appearance, appearance_info = _checked_appearance(seq) if spec.appearance else (None, None)
    resolved = runner.resolved_inputs(params, progress)  # a default input made once, before the system starts
    version = runner.version(spec.backend)
    key = spec.key(version)
    started = time.time()
    run_id = new_run_id(key, spec.repeat, started)
    final_dir = spec.out_root / spec.system / dataset_label(spec.dataset) / run_id
    run_dir = final_dir.with_name(partial_name(run_id))  # renamed to final_dir when complete
    run = _Run(spec, runner, params, seq, run_dir, final_dir, run_id, key, version, started, resolved)
    try:
        with claimed_partial(run_dir):  # held while written: a folder left by a killed harness is told apart
            record = _execute_into(run, backend, appearance, appearance_info, progress)
            os.rename(run_dir, final_dir)
    except OSError as exc:
        remove_tree(run_dir)
        raise output_error(exc, "the run stopped on a file error (its temporary directory was removed)") from None
    except BaseException:
        remove_tree(run_dir)  # no half-written run directory, no copied input frames outlive a failed run
        raise
    try:
        with ResultsStore.under(spec.out_root) as store:
            store.add(record)
    except (StoreError, OSError) as exc:
        detail = exc.message if isinstance(exc, StoreError) else str(exc)
        raise OutputError(
            f"run {run_id} finished ({record.status}) and its directory is complete, but its row was not stored: "
            f"{detail}",
            file=final_dir, hint=rebuild_hint(spec.out_root),
        ) from None
    return record


@dataclass(frozen=True)
class _Run:
    """One run being executed: what runs, on what, under which id and key, written into ``run_dir`` (the hidden
    temporary name) and recorded under ``final_dir`` (where it is renamed to when complete)."""

    spec: RunSpec
    runner: Runner
    params: BaseModel
    seq: Sequence
    run_dir: Path
    final_dir: Path
    run_id: str
    key: str
    version: str
    started: float
    resolved: dict[str, ResolvedInput]

    @property
    def workdir(self) -> Path:
        return self.run_dir / WORK


def _execute_into(
    run: _Run,
    backend: Backend,
    appearance: dict[str, np.ndarray] | None,
    appearance_info: dict | None,
    progress: ProgressFn | None,
) -> RunRecord:
    """Prepare, execute, collect, score and write every file of the run into ``run.run_dir``; the record names
    ``run.final_dir``."""
    spec, seq, run_dir = run.spec, run.seq, run.run_dir
    run.workdir.mkdir(parents=True)
    req, outcome, output, bad = _execute_system(run, backend, progress)
    frames, problem = frame_arrays(seq.source_indices, seq.timestamps_s, output.frames if output else [])
    if output is not None and bad is None:
        n_reported = int((frames.state != "not_processed").sum())
        if problem:
            bad = problem
        elif n_reported < len(seq) and outcome.exit_code == 0 and output.gave_up is None:
            bad = f"the system reported {n_reported} of {len(seq)} frames"
    load = os.getloadavg()[0]
    score = _score(frames, seq)
    correct = score.correctness.correct_of_tracked if score.correctness else None
    status, failure = classify(outcome, bad, int(frames.valid.sum()), len(seq), spec.lost_below, correct,
                               spec.timeout_s, n_losses=score.tracking.n_losses)
    folder = RunFolder(run_dir)
    folder.write_frames(frames, appearance)
    folder.write_outputs(frames, output)
    pacing = run.runner.pacing(run.params)
    source = seq.calibration.source(supplied=spec.input.calibration is not None)
    typed_metrics = _metrics(score, frames, output, outcome, seq, status, failure, time.time() - run.started, pacing,
                             load, source)  # fmt: skip
    folder.write_metrics(typed_metrics)
    metrics = typed_metrics.model_dump(mode="json")
    finished = time.time()
    argv = [str(a).replace(str(run_dir), str(run.final_dir)) for a in req.argv]  # the paths as they will be
    folder.write_config(_run_config(run, req, argv, appearance_info, finished))
    from harness.run.recording import make_recorder

    try:
        make_recorder(spec.rerun, run_dir).record(seq, frames, output, appearance)
    except Exception as exc:
        log.warning("recording.rrd not written: %s", exc)
    folder.write_log(
        [f"run {run.run_id}", f"system {spec.system} {run.version} via {spec.backend}", f"dataset {spec.dataset}",
         f"argv {' '.join(argv)}", f"started {utc_stamp(run.started)}"],
        outcome,
        [f"status {status.value}" + (f": {failure}" if failure else ""),
         f"exit_code {outcome.exit_code} signal {outcome.signal} timed_out {outcome.timed_out} oom {outcome.oom}",
         f"wall {outcome.wall_s:.2f} s, peak rss {outcome.peak_rss_mb} MiB"],
    )  # fmt: skip
    if (run.workdir / "input").exists() and not spec.keep_input:
        shutil.rmtree(run.workdir / "input", ignore_errors=True)
    return RunRecord(
        run_id=run.run_id, key=run.key, run_dir=run.final_dir, status=status.value, metrics=metrics,
        params=run.params.model_dump(mode="json"), system=spec.system, dataset=dataset_label(spec.dataset),
        repeat=spec.repeat, version=run.version, backend=spec.backend, params_hash=spec.params_hash(),
        created_at=finished, input_sha256={name: item.sha256 for name, item in run.resolved.items()},
    )  # fmt: skip


def _execute_system(
    run: _Run, backend: Backend, progress: ProgressFn | None
) -> tuple[ExecRequest, ExecOutcome, SystemOutput | None, str | None]:
    """Prepare the system's input, run it through ``backend`` with the spec's limits and collect its output:
    (request, outcome, output or None, why the output is bad or None)."""
    spec = run.spec
    req = run.runner.prepare(run.seq, run.params, run.workdir)
    req.timeout_s, req.memory_limit_mb = spec.timeout_s, spec.memory_limit_mb
    req.cpus = spec.cpus if spec.cpus is not None else req.cpus
    if req.image is None:
        req.image = run.runner.docker_image
    log.info("%s: %s on %s (%d frames) -> %s", run.run_id, spec.system, spec.dataset, len(run.seq), run.final_dir)
    task = f"{spec.system} on {dataset_label(spec.dataset)} (repeat {spec.repeat})"
    with _ProgressWatcher(run.workdir / DRIVER_FRAMES, len(run.seq), progress, task):
        outcome = backend.execute(req)
    try:
        return req, outcome, run.runner.collect(run.workdir, outcome), None
    except BadOutputError as exc:
        return req, outcome, None, str(exc)
    except (HarnessError, ValueError, OSError, UnicodeDecodeError) as exc:  # unreadable output, not a harness crash
        log.warning("%s: collecting the output failed: %s", run.run_id, exc)
        return req, outcome, None, f"output could not be read: {exc}"


def _run_config(run: _Run, req: ExecRequest, argv: list[str], appearance_info: dict | None,
                finished: float) -> RunConfig:
    """The resolved configuration saved as the run's config.yaml (enough to rerun it as is)."""
    spec, seq = run.spec, run.seq
    return RunConfig(
        run=RunInfo(run_id=run.run_id, key=run.key, repeat=spec.repeat, started_utc=utc_stamp(run.started),
                    finished_utc=utc_stamp(finished)),
        system=SystemInfo(name=spec.system, version=run.version, backend=spec.backend, image=req.image, argv=argv,
                          pacing=run.runner.pacing(run.params)),
        params=run.params.model_dump(mode="json"),
        dataset=DatasetInfo(
            name=dataset_label(spec.dataset), path=str(Path(seq.source.path).resolve()),
            input=spec.input.model_dump(mode="json"), n_frames=len(seq), duration_s=seq.duration_s,
            fps=seq.fps, ground_truth=seq.ground_truth is not None, gps=seq.gps is not None,
            camera=seq.camera, ground_truth_positions_only=bool(seq.ground_truth is not None
                                                                and seq.ground_truth.positions_only),
            materialised=(run.workdir / "input").exists(),
        ),
        calibration=seq.calibration.to_dict(),
        resolved_inputs=dict(run.resolved),
        limits={"timeout_s": spec.timeout_s, "memory_limit_mb": spec.memory_limit_mb, "cpus": req.cpus,
                "lost_below": spec.lost_below},
        appearance=appearance_info,
        harness=HarnessInfo(**harness_info()),
        host=HostInfo(**host_info()),
        spec=spec.model_dump(mode="json"),
    )  # fmt: skip
