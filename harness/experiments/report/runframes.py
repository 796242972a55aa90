"""One finished run as the reports read it (its frames come from :func:`harness.formats.run_frames.read_run_frames`,
frames.csv joined with trajectory.tum): the dataset it read, that dataset's reference trajectory, and its tracked
segments Sim(3)-aligned onto the reference.

Positions are camera-to-world translations in metres; timestamps in seconds.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from harness.datasets.catalog import open_sequence
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.traj.align import Sim3
from harness.traj.gps import to_enu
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


def run_dataset_path(run_dir: Path) -> str | None:
    """The dataset directory a run read (config.yaml ``dataset.path``), or None."""
    from harness.run.schema import CONFIG

    path = run_dir / CONFIG
    if not path.is_file():
        return None
    try:
        from harness.formats.yamlio import load_yaml

        data = load_yaml(path.read_text())
        return str(data["dataset"]["path"])
    except (yaml.YAMLError, KeyError, TypeError):
        return None


def runs_by_dataset(runs: Iterable[FinishedRun]) -> dict[str, list[FinishedRun]]:
    """The runs grouped by the dataset of their plan, in plan order."""
    out: dict[str, list[FinishedRun]] = {}
    for r in runs:
        out.setdefault(r.plan.dataset, []).append(r)
    return out


def dataset_source(dataset: str, runs: Iterable[FinishedRun]) -> str:
    """The dataset directory the runs read (the first run's config.yaml that names one), else ``dataset``."""
    return next((p for r in runs if (p := run_dataset_path(Path(r.record.run_dir)))), dataset)


def load_reference(dataset: str) -> tuple[Trajectory | None, str]:
    """The dataset's ground truth, else its GPS fixes in local ENU metres; (None, 'none') when it has neither."""
    seq = open_sequence(dataset)
    if seq.ground_truth is not None and len(seq.ground_truth):
        return seq.ground_truth, "ground truth"
    if seq.gps is not None and len(seq.gps):
        enu, _ = to_enu(seq.gps)
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(enu), 1))
        return Trajectory(seq.gps.timestamps_s, enu, quat), "GPS (ENU)"
    return None, "none"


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
