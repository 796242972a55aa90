"""Which tracked frames are correct: the check behind ``correct_fraction`` and the status ``diverged``.

After OpenLORIS-Scene's correct rate (a pose counts when its error after alignment is below a threshold), with a
bound that scales with the distance travelled, because a monocular estimate's aligned error grows with the path
it spans: a frame is *correct* when it is tracked, lies in a segment that could be aligned to the reference
(each segment Sim(3)-aligned on its own, as for the ATE), and its aligned position error is below

    bound = max(floor, CORRECT_REL x L)

where ``L`` is the distance the reference travels over that segment's matched poses (metres, measured on the
reference smoothed over 1 s, a GPS track over 5 s, so that a camera's bob or GPS noise does not lengthen it).
``CORRECT_REL`` = 5 per cent of that distance: large enough for the scale drift a working monocular system gathers
along a long trail, small enough that an estimate a tenth of the path off is not correct. ``floor`` keeps very short
segments judgeable: 5 cm against ground truth, and three times the GPS's reported 1-sigma error (10 m when the
receiver reports none) against GPS, whose own error would otherwise count as the system's. On a 10 m clip the bound
is 0.5 m; on a 600 m out-and-back trail it is 30 m, so drift of a few per cent stays correct there.

``correct_fraction`` = correct frames / frames fed (beside ``tracked_fraction``); a run whose tracked frames are
mostly not correct (``correct_of_tracked`` below :data:`DIVERGED_BELOW`) has diverged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.errors import TrajectoryError
from harness.traj.align import Sim3, umeyama
from harness.traj.metrics import stats
from harness.traj.scale_drift import smoothed_path_distance
from harness.traj.sync import interpolate
from harness.traj.tracking import SegmentAte, SegmentedAte, split_segments
from harness.types.trajectory import Trajectory

CORRECT_REL = 0.05
GT_FLOOR_M = 0.05
GPS_FLOOR_SIGMAS = 3.0
GPS_DEFAULT_FLOOR_M = 10.0
#: Seconds over which a GPS track is smoothed before its path length is taken (its noise would lengthen it).
GPS_SMOOTH_S = 5.0
#: A run whose tracked frames are correct less often than this has diverged.
DIVERGED_BELOW = 0.5


@dataclass(frozen=True)
class Correctness:
    """Per-frame correctness of a run (module docstring). ``correct`` (N,) bool over the frames fed; ``reference``
    ``ground_truth`` or ``gps``; ``floor_m`` the bound's floor; ``bounds_m`` the bound of each aligned segment."""

    correct: np.ndarray
    n_tracked: int
    reference: str
    floor_m: float
    bounds_m: tuple[float, ...]

    @property
    def n_correct(self) -> int:
        return int(self.correct.sum())

    @property
    def correct_fraction(self) -> float:
        """Correct frames / frames fed."""
        return self.n_correct / len(self.correct) if len(self.correct) else 0.0

    @property
    def correct_of_tracked(self) -> float | None:
        """Correct frames / tracked frames (None when nothing was tracked)."""
        return self.n_correct / self.n_tracked if self.n_tracked else None

    def to_metrics(self) -> dict[str, object]:
        return {
            "n_correct": self.n_correct,
            "correct_fraction": self.correct_fraction,
            "correct_of_tracked": self.correct_of_tracked,
            "correct_reference": self.reference,
            "correct_bound_m": [float(b) for b in self.bounds_m],
        }


def correct_frames(
    segments: tuple[SegmentAte, ...], n_fed: int, n_tracked: int, *, reference: str, floor_m: float,
    rel: float = CORRECT_REL,
) -> Correctness:
    """Correctness of the ``n_fed`` frames from aligned segments (their fed positions, errors, reference length)."""
    correct = np.zeros(n_fed, dtype=bool)
    bounds: list[float] = []
    for s in segments:
        if s.ape is None or not len(s.frame_index):
            continue
        bound = max(floor_m, rel * s.ref_length_m)
        bounds.append(bound)
        correct[s.frame_index[s.errors_m < bound]] = True
    return Correctness(correct, n_tracked, reference, floor_m, tuple(bounds))


def gt_correctness(ate: SegmentedAte, n_fed: int, n_tracked: int) -> Correctness:
    """Correctness against ground truth, from the per-segment ATE alignment."""
    return correct_frames(ate.segments, n_fed, n_tracked, reference="ground_truth", floor_m=GT_FLOOR_M)


def gps_correctness(
    ref_t: np.ndarray, ref_enu: np.ndarray, accuracy_m: np.ndarray, timestamps_s: np.ndarray,
    positions: np.ndarray, segment: np.ndarray, valid: np.ndarray, *, max_gap_s: float = 2.0,
) -> Correctness:
    """Correctness against a GPS ENU track (``ref_t`` (K,) s, ``ref_enu`` (K,3) m, the fixes' 1-sigma horizontal
    accuracy (K,) m, NaN unknown): each segment Sim(3)-aligned to the track interpolated at its frame times; the
    path length is that of the track smoothed over :data:`GPS_SMOOTH_S`."""
    track = Trajectory.from_positions(ref_t, ref_enu)
    finite = np.isfinite(accuracy_m)
    floor = GPS_FLOOR_SIGMAS * float(np.sqrt(np.mean(accuracy_m[finite] ** 2))) if finite.any() else \
        GPS_DEFAULT_FLOOR_M
    t = np.asarray(timestamps_s, dtype=np.float64)
    segs: list[SegmentAte] = []
    for idx in split_segments(segment, valid):
        sid = int(np.asarray(segment)[idx[0]])
        sampled, ok = interpolate(track, t[idx], max_gap_s=max_gap_s)
        if ok.sum() < 3:
            continue
        ref_xyz, est_xyz = sampled.positions, positions[idx][ok]
        try:
            r, tr, sc = umeyama(est_xyz, ref_xyz, True)
        except TrajectoryError:
            continue
        err = np.linalg.norm(Sim3(r, tr, sc).apply_points(est_xyz) - ref_xyz, axis=1)
        length = float(smoothed_path_distance(ref_xyz, sampled.timestamps_s, GPS_SMOOTH_S)[-1])
        segs.append(SegmentAte(sid, len(idx), int(ok.sum()), Sim3(r, tr, sc), stats(err), "", idx[ok], err, length))
    return correct_frames(tuple(segs), len(t), int(np.asarray(valid).sum()), reference="gps", floor_m=floor)

