"""The study's geometry: each dataset's reference (ground truth, else GPS) with its GPS track and turning point,
each run's tracked segments Sim(3)-aligned onto it, its map points moved with them, and the path lengths a run's
ATE and drift are read against (metres, seconds; x east, y north, z up)."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.catalog.named import open_sequence
from harness.errors import HarnessError
from harness.experiments.runframes import align_segments, dataset_source, load_reference, runs_by_dataset
from harness.experiments.study.common import dataset_name, metric
from harness.experiments.sweep.sweepdir import FinishedRun, SweepRun, finished_runs
from harness.run.folder import RunFolder
from harness.traj.align import Sim3
from harness.traj.gps import to_enu
from harness.traj.out_and_back import MIN_LEG_FRACTION, find_turn
from harness.traj.return_leg import GPS_TURN_SMOOTH_S, GT_TURN_SMOOTH_S
from harness.traj.scale_drift import path_distance
from harness.traj.tracking import MIN_SEGMENT_POSES, split_segments
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

MAX_CLOUD_POINTS = 20000


def tracked_path_m(run: FinishedRun, reference: Trajectory | None) -> float:
    """Distance (m) along ``reference`` between the run's first and last tracked frame; NaN without a reference
    or readable frames."""
    if reference is None or len(reference) < 2:
        return math.nan
    try:
        frames = RunFolder(Path(run.record.run_dir)).frames()
    except HarnessError:
        return math.nan
    t = frames.timestamps_s[frames.valid]
    if len(t) < 2:
        return 0.0
    dist = path_distance(reference.positions)
    return float(np.interp(t[-1], reference.timestamps_s, dist) - np.interp(t[0], reference.timestamps_s, dist))


def ate_per_length(run: FinishedRun, reference: Trajectory | None) -> float:
    """The run's Sim(3) ATE over its :func:`aligned_length_m` (a fraction); NaN without either."""
    ate = metric(run, "ate_sim3_rmse")
    if not math.isfinite(ate) or reference is None or len(reference) < 2:
        return math.nan
    try:
        frames = RunFolder(Path(run.record.run_dir)).frames()
    except HarnessError:
        return math.nan
    return ate / aligned_length_m(frames, reference)


def aligned_length_m(frames: FrameTable, reference: Trajectory) -> float:
    """Frame-weighted mean distance (m) along ``reference`` spanned by each of the run's segments that takes part
    in the ATE (at least ``MIN_SEGMENT_POSES`` valid frames). Every segment is Sim(3)-aligned on its own, so its
    error is to be read against the path it spans: a run that starts a new map every few frames aligns short
    pieces and cannot look accurate by dividing by the whole trail. NaN when the segments span no distance."""
    dist = path_distance(reference.positions)
    n_frames, weighted = 0, 0.0
    for idx in split_segments(frames.segment, frames.valid):
        if len(idx) < MIN_SEGMENT_POSES:
            continue
        t = frames.timestamps_s[idx]
        span = float(np.interp(t[-1], reference.timestamps_s, dist) - np.interp(t[0], reference.timestamps_s, dist))
        n_frames += len(idx)
        weighted += len(idx) * span
    return weighted / n_frames if n_frames and weighted > 0 else math.nan


# -- geometry ------------------------------------------------------------------------------------------------


@dataclass
class RunGeometry:
    """One run in the reference frame: aligned tracked segments (timestamps s, positions (M,3) m) and the Sim(3)
    of every aligned segment id."""

    run: FinishedRun
    segments: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    alignments: dict[int, Sim3] = field(default_factory=dict)
    segment_sizes: dict[int, int] = field(default_factory=dict)
    n_tracked: int = 0
    note: str = ""


@dataclass
class DatasetReference:
    """Ground truth (or GPS when there is none) of a dataset, the GPS track in its frame, and the turn time."""

    reference: Trajectory | None
    kind: str
    gps_xyz: np.ndarray | None
    turn_s: float | None
    turn_note: str


def references(runs: Sequence[SweepRun], notes: list[str]) -> dict[str, DatasetReference]:
    """:func:`dataset_reference` of every dataset with finished runs; one that has none is a note."""
    out = {}
    for dataset, group in runs_by_dataset(finished_runs(runs)).items():
        try:
            out[dataset] = dataset_reference(dataset_source(dataset, group))
        except HarnessError as exc:
            notes.append(f"{dataset_name(dataset)}: no reference ({exc.message})")
            out[dataset] = DatasetReference(None, "none", None, None, notes[-1])
    return out


def dataset_reference(dataset: str) -> DatasetReference:
    """The run code's reference of ``dataset`` (:func:`harness.experiments.runframes.load_reference`), its GPS
    fixes in the reference frame (both east-north-up: shifted by their median offset to the ground truth) and the
    turning point of an out-and-back reference."""
    reference, kind = load_reference(dataset)
    gps_xyz = None
    seq = open_sequence(dataset)
    if seq.gps is not None and len(seq.gps):
        enu, _ = to_enu(seq.gps)
        if reference is not None and kind == "ground truth":
            t = seq.gps.timestamps_s
            inside = (t >= reference.timestamps_s[0]) & (t <= reference.timestamps_s[-1])
            if inside.sum() >= 1:
                truth = np.column_stack([np.interp(t[inside], reference.timestamps_s, reference.positions[:, k])
                                         for k in range(3)])
                enu = enu + np.median(truth - enu[inside], axis=0)
        gps_xyz = enu
    turn_s, note = None, "not out-and-back (no turning point found)"
    if reference is not None and len(reference) >= 2:
        smooth = GT_TURN_SMOOTH_S if kind == "ground truth" else GPS_TURN_SMOOTH_S  # the return leg's turn
        turn = find_turn(reference.timestamps_s, reference.positions, smooth)
        if turn is not None:
            turn_s, note = turn.time_s, f"turn at {turn.time_s:.1f} s, {turn.radius_m:.0f} m from the start"
        elif (short := farthest_interior_point(reference.timestamps_s, reference.positions)) is not None:
            turn_s, note = short, f"turn at {short:.1f} s (farthest point from the start)"
    return DatasetReference(reference, kind, gps_xyz, turn_s, note)


def farthest_interior_point(timestamps_s: np.ndarray, positions: np.ndarray) -> float | None:
    """Time (s) of the point farthest (horizontally) from the start when it lies inside the path, each side
    holding at least ``MIN_LEG_FRACTION`` of the path length: the turn of an out-and-back track too short for
    :func:`harness.traj.out_and_back.find_turn` (which wants 10 m); None for a one-way track."""
    xy = np.asarray(positions, dtype=np.float64)[:, :2]
    if len(xy) < 3:
        return None
    dist = path_distance(xy)
    k = int(np.argmax(np.linalg.norm(xy - xy[0], axis=1)))
    if dist[-1] <= 0 or not (MIN_LEG_FRACTION <= dist[k] / dist[-1] <= 1.0 - MIN_LEG_FRACTION):
        return None
    return float(np.asarray(timestamps_s, dtype=np.float64)[k])


def run_geometry(run: FinishedRun, reference: Trajectory | None) -> RunGeometry:
    """The run's frames.csv + trajectory.tum, each tracked segment Sim(3)-aligned on its own onto ``reference``."""
    geo = RunGeometry(run)
    try:
        frames = RunFolder(Path(run.record.run_dir)).frames()
        geo.n_tracked = int(frames.valid.sum())
        aligned = align_segments(frames, reference) if reference is not None else []
    except HarnessError as exc:
        geo.note = f"{run.plan.arm_id} #{run.plan.repeat}: {exc.message}"
        return geo
    for seg in aligned:
        geo.alignments[seg.segment] = seg.alignment
        geo.segment_sizes[seg.segment] = int(seg.mask.sum())
        geo.segments.append((frames.timestamps_s[seg.mask], seg.positions))
    return geo


def aligned_points(geo: RunGeometry) -> np.ndarray | None:
    """The run's points.ply in the reference frame: moved by the Sim(3) of the map segment the points belong to
    (``points_segment`` reported by the driver, else the largest aligned segment); None without points or
    alignment."""
    folder = RunFolder(Path(geo.run.record.run_dir))
    if not folder.points_path.is_file() or not geo.alignments:
        return None
    timing = (geo.run.record.metrics.get("system") or {}).get("driver_timing") or {}
    seg = timing.get("points_segment")
    if not isinstance(seg, int) or seg not in geo.alignments:
        seg = max(geo.segment_sizes, key=lambda k: geo.segment_sizes[k])
    try:
        points, _ = folder.points() or (np.zeros((0, 3)), None)
    except HarnessError as exc:
        log.info("unreadable points of %s: %s", folder.points_path, exc)
        return None
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return None
    if len(points) > MAX_CLOUD_POINTS:
        points = points[np.random.default_rng(0).choice(len(points), MAX_CLOUD_POINTS, replace=False)]
    return geo.alignments[seg].apply_points(points)


