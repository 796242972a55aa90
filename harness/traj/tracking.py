"""Tracking statistics from per-frame records, and per-segment Sim(3) ATE with its coverage.

Definitions (all over the frames *fed* to the system, valid pose = finite position and quaternion):

- ``tracked_fraction`` = frames with a valid pose / frames fed.
- ``init_frame`` = index (0-based position in the fed stream) of the first frame with a valid pose, or None.
- ``longest_tracked_run`` = the longest run of consecutive frames with a valid pose *in one segment*;
  ``longest_tracked_fraction`` = that run / frames fed.
- ``n_losses`` = times tracking stopped: a valid frame followed by an invalid one, or by a valid frame of a
  different segment (a reset without a visible gap).
- ``n_reinits`` = times a valid frame starts a new segment (a new map, i.e. a new monocular scale) after the first
  initialisation; ``n_relocalisations`` = recoveries after a loss that kept the segment.

A monocular reset starts a new scale, so each segment is Sim(3)-aligned on its own; the pooled ATE is always
reported with ``ate_coverage`` = frames that took part in the ATE / frames fed, so that a system lost on most of a
run cannot win on ATE.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from harness.errors import TrajectoryError
from harness.traj.align import Sim3, align
from harness.traj.metrics import Stats, ape_translation, stats
from harness.traj.modes import AlignMode
from harness.traj.scale_drift import smoothed_path_distance
from harness.traj.sync import associate
from harness.types.trajectory import Trajectory

MIN_SEGMENT_POSES = 3
#: Seconds over which a ground truth is smoothed before a segment's path length is taken: the distance travelled,
#: not a hand-held camera's bob.
PATH_SMOOTH_S = 1.0


@dataclass(frozen=True)
class TrackingStats:
    n_frames: int
    n_tracked: int
    tracked_fraction: float
    init_frame: int | None
    longest_tracked_run: int
    longest_tracked_fraction: float
    n_losses: int
    n_reinits: int
    n_relocalisations: int
    n_segments: int

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def tracking_stats(valid: np.ndarray, segment: np.ndarray | None = None) -> TrackingStats:
    """Tracking statistics (module docstring) from (N,) pose validity and optional (N,) segment ids."""
    v = np.asarray(valid, dtype=bool).reshape(-1)
    n = len(v)
    seg = np.zeros(n, dtype=np.int64) if segment is None else np.asarray(segment, dtype=np.int64).reshape(-1)
    if len(seg) != n:
        raise TrajectoryError(f"{n} validity flags but {len(seg)} segment ids")
    n_tracked = int(v.sum())
    if n_tracked == 0:
        return TrackingStats(n, 0, 0.0, None, 0, 0.0, 0, 0, 0, 0)
    # runs of valid frames that stay in one segment: break at invalid frames and at segment changes
    change = np.concatenate(([False], seg[1:] != seg[:-1]))
    run_start = v & (np.concatenate(([True], ~v[:-1])) | change)
    run_id = np.cumsum(run_start) * v
    lengths = np.bincount(run_id[v])[1:]
    vi = np.flatnonzero(v)
    # consecutive valid frames (in valid-frame order): gap if not adjacent, new segment if id changed
    gap = np.diff(vi) > 1
    new_seg = seg[vi[1:]] != seg[vi[:-1]]
    n_reinits = int(new_seg.sum())
    n_reloc = int((gap & ~new_seg).sum())
    trailing_loss = int(vi[-1] < n - 1)
    n_losses = int((gap | new_seg).sum()) + trailing_loss
    longest = int(lengths.max())
    return TrackingStats(
        n_frames=n,
        n_tracked=n_tracked,
        tracked_fraction=n_tracked / n if n else 0.0,
        init_frame=int(vi[0]),
        longest_tracked_run=longest,
        longest_tracked_fraction=longest / n if n else 0.0,
        n_losses=n_losses,
        n_reinits=n_reinits,
        n_relocalisations=n_reloc,
        n_segments=int(n_reinits + 1),
    )


def split_segments(segment: np.ndarray, valid: np.ndarray) -> list[np.ndarray]:
    """Frame indices of each segment (valid frames only), in order of first appearance."""
    seg = np.asarray(segment, dtype=np.int64).reshape(-1)
    v = np.asarray(valid, dtype=bool).reshape(-1)
    vi = np.flatnonzero(v)
    if not len(vi):
        return []
    # a segment id that reappears after another one is still one map (e.g. ORB-SLAM3 atlas merge): keep by id
    ids, first = np.unique(seg[vi], return_index=True)
    order = ids[np.argsort(first)]
    return [vi[seg[vi] == s] for s in order]


@dataclass(frozen=True)
class SegmentAte:
    """One segment's alignment: ``frame_index`` (M,) positions in the fed stream of its matched poses, with their
    aligned translation errors ``errors_m`` (M,) and the reference's path length over them ``ref_length_m`` (m);
    empty when the segment could not be aligned."""

    segment: int
    n_frames: int
    n_matched: int
    alignment: Sim3 | None
    ape: Stats | None
    note: str = ""
    frame_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    errors_m: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    ref_length_m: float = 0.0


@dataclass(frozen=True)
class SegmentedAte:
    """Pooled ATE over the aligned segments and the fraction of fed frames it covers: ``coverage`` = tracked frames
    of the segments that could be aligned / frames fed; ``n_matched`` = pose pairs in the pooled errors."""

    rmse_m: float | None
    ape: Stats | None
    n_matched: int
    coverage: float
    segments: tuple[SegmentAte, ...]


def segmented_ate(
    ref: Trajectory,
    table_t: np.ndarray,
    positions: np.ndarray,
    quat_xyzw: np.ndarray,
    segment: np.ndarray,
    valid: np.ndarray,
    n_fed: int,
    *,
    mode: AlignMode = AlignMode.sim3,
    t_max_diff: float = 0.01,
    t_offset_s: float = 0.0,
) -> SegmentedAte:
    """Align each segment on its own (``mode``, Sim(3) by default) to ``ref`` and pool the translation errors.

    Segments with fewer than 3 matched poses (or a degenerate alignment) are left out and do not count in the
    coverage. ``n_fed`` is the number of frames fed to the system (the coverage denominator).
    """
    results: list[SegmentAte] = []
    errors: list[np.ndarray] = []
    t = np.asarray(table_t, dtype=np.float64)
    for idx in split_segments(segment, valid):
        est = Trajectory(t[idx], positions[idx], quat_xyzw[idx])
        sid = int(np.asarray(segment)[idx[0]])
        try:
            assoc = associate(ref, est, t_max_diff, t_offset_s)
        except TrajectoryError:
            results.append(SegmentAte(sid, len(idx), 0, None, None, "no time overlap with the reference"))
            continue
        if len(assoc) < MIN_SEGMENT_POSES:
            results.append(SegmentAte(sid, len(idx), len(assoc), None, None, "fewer than 3 matched poses"))
            continue
        r, e = ref.subset(assoc.ref_index), est.subset(assoc.est_index)
        try:
            tf = align(r, e, mode)
        except TrajectoryError as exc:
            results.append(SegmentAte(sid, len(idx), len(assoc), None, None, exc.message))
            continue
        err = ape_translation(r, tf.apply(e))
        errors.append(err)
        length = float(smoothed_path_distance(r.positions, r.timestamps_s, PATH_SMOOTH_S)[-1])
        results.append(SegmentAte(sid, len(idx), len(assoc), tf, stats(err), "", idx[assoc.est_index], err, length))
    if not errors:
        return SegmentedAte(None, None, 0, 0.0, tuple(results))
    pooled = np.concatenate(errors)
    st = stats(pooled)
    covered = sum(r.n_frames for r in results if r.ape is not None)
    return SegmentedAte(st.rmse, st, len(pooled), covered / n_fed if n_fed else 0.0, tuple(results))
