"""One finished run as the reports read it (its run folder through :class:`harness.run.folder.RunFolder`, its
frames being frames.csv joined with trajectory.tum): the dataset it read, that dataset's reference trajectory,
and its tracked segments Sim(3)-aligned onto the reference.

Positions are camera-to-world translations in metres; timestamps in seconds.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.catalog.named import open_sequence
from harness.datasets.sequence import Sequence
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.run.folder import RunFolder
from harness.traj.align import Sim3
from harness.traj.gps import to_enu
from harness.traj.run_score import score_run
from harness.traj.tracking import segmented_ate
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class AlignedSegment:
    """One tracked segment of a run, Sim(3)-aligned on its own onto the reference."""

    segment: int
    mask: np.ndarray  # (N,) bool over the run's frames
    alignment: Sim3
    positions: np.ndarray  # (M, 3) aligned positions in the reference frame, metres


def runs_by_dataset(runs: Iterable[FinishedRun]) -> dict[str, list[FinishedRun]]:
    """The runs grouped by the dataset of their plan, in plan order."""
    out: dict[str, list[FinishedRun]] = {}
    for r in runs:
        out.setdefault(r.plan.dataset, []).append(r)
    return out


def dataset_source(dataset: str, runs: Iterable[FinishedRun]) -> str:
    """The dataset directory the runs read (the first run's config.yaml that names one), else ``dataset``."""
    return next((p for r in runs if (p := RunFolder(Path(r.record.run_dir)).dataset_path())), dataset)


def load_reference(dataset: str) -> tuple[Trajectory | None, str]:
    """The dataset's ground truth, else its GPS fixes in local ENU metres; (None, 'none') when it has neither."""
    return sequence_reference(open_sequence(dataset))


def sequence_reference(seq: Sequence) -> tuple[Trajectory | None, str]:
    """:func:`load_reference` of an open sequence."""
    if seq.ground_truth is not None and len(seq.ground_truth):
        return seq.ground_truth, "ground truth"
    if seq.gps is not None and len(seq.gps):
        enu, _ = to_enu(seq.gps)
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(enu), 1))
        return Trajectory(seq.gps.timestamps_s, enu, quat), "GPS (ENU)"
    return None, "none"


def frame_correctness(frames: FrameTable, seq: Sequence) -> np.ndarray | None:
    """(N,) bool: which fed frames are correct (:mod:`harness.traj.correct`), scored against the sequence's
    ground truth or GPS as the run itself was (:func:`harness.traj.run_score.score_run`); None without either."""
    seg = np.asarray(frames.segment)
    score = score_run(frames.timestamps_s, frames.valid, frames.state, np.where(seg < 0, 0, seg), frames.positions,
                      frames.quat_xyzw, ground_truth=seq.ground_truth, gps=seq.gps)
    return None if score.correctness is None else score.correctness.correct


def align_segments(frames: FrameTable, reference: Trajectory) -> list[AlignedSegment]:
    """Every tracked segment of the run that aligns onto ``reference`` (Sim(3) per segment, as
    :func:`harness.traj.tracking.segmented_ate`; frames matched within 0.02 s). HarnessError when it cannot."""
    t = frames
    valid = t.valid
    if not valid.any():
        return []
    res = segmented_ate(reference, t.timestamps_s, t.positions, t.quat_xyzw, t.segment, valid, len(t),
                        t_max_diff=0.02)
    segment_ids = np.asarray(t.segment)
    out = []
    for seg in res.segments:
        if seg.alignment is None:
            continue
        mask = valid & (segment_ids == seg.segment)
        out.append(AlignedSegment(seg.segment, mask, seg.alignment, seg.alignment.apply_points(t.positions[mask])))
    return out
