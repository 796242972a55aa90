"""Rerun recordings of a run (``recording.rrd``), with a null recorder when recording is off.

The recording holds, on the timelines ``frame`` (position in the fed stream) and ``time`` (seconds from the first
frame): the input image (JPEG-compressed) under ``camera/image`` with the camera's aligned pose and pinhole, the
per-frame state as a text log, the tracked flag, tracked points, process time and the appearance statistics as
scalar time series under ``stats/``; and, static, the estimated path (each segment Sim(3)-aligned to the ground
truth, or to the GPS ENU track when there is no ground truth) beside the reference path, and the map points
(aligned with the segment they belong to when its alignment is known).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Protocol

import numpy as np

from harness.datasets.sequence import Sequence
from harness.run.contract import SystemOutput
from harness.run.rundir import FrameArrays
from harness.run.schema import RECORDING
from harness.traj.align import Sim3

log = logging.getLogger(__name__)

SEGMENT_COLOURS = np.array([[230, 80, 60], [60, 140, 230], [240, 180, 40], [150, 90, 210], [60, 200, 120]], np.uint8)


class Recorder(Protocol):
    """Where a run's visual record goes."""

    def record(
        self, seq: Sequence, frames: FrameArrays, output: SystemOutput | None, appearance: dict[str, np.ndarray] | None
    ) -> None: ...


class NullRecorder:
    """Records nothing (recording off)."""

    def record(
        self, seq: Sequence, frames: FrameArrays, output: SystemOutput | None, appearance: dict[str, np.ndarray] | None
    ) -> None:
        return None


def make_recorder(enabled: bool, run_dir: Path) -> Recorder:
    return RerunRecorder(Path(run_dir) / RECORDING) if enabled else NullRecorder()


def aligned_segments(frames: FrameArrays, seq: Sequence) -> tuple[np.ndarray, np.ndarray | None, dict[int, Sim3]]:
    """Estimated positions aligned for display ((N,3), NaN without pose), the reference path ((M,3) or None) and
    the Sim(3) of each aligned segment id. Segments that cannot be aligned keep their own frame."""
    from harness.traj.tracking import segmented_ate

    pos = frames.positions.copy()
    valid = frames.valid
    seg = np.where(frames.segment < 0, 0, frames.segment)
    transforms: dict[int, Sim3] = {}
    reference = None
    if seq.ground_truth is not None and valid.any():
        reference = seq.ground_truth.positions
        ate = segmented_ate(seq.ground_truth, frames.timestamps_s, frames.positions, frames.quat_xyzw, seg, valid,
                            len(frames.timestamps_s))  # fmt: skip
        transforms = {s.segment: s.alignment for s in ate.segments if s.alignment is not None}
    elif seq.gps is not None and valid.any():
        from harness.errors import TrajectoryError
        from harness.traj.api import evaluate_gps, gps_reference
        from harness.types.trajectory import Trajectory

        main = int(np.bincount(seg[valid]).argmax())
        idx = np.flatnonzero(valid & (seg == main))
        try:
            reference = gps_reference(seq.gps)[0].positions
            est = Trajectory(frames.timestamps_s[idx], frames.positions[idx], frames.quat_xyzw[idx])
            transforms = {main: evaluate_gps(seq.gps, est).alignment}
        except TrajectoryError as exc:
            log.info("no GPS alignment for the recording: %s", exc)
    for sid, tf in transforms.items():
        m = valid & (seg == sid)
        pos[m] = tf.apply_points(frames.positions[m])
    return pos, reference, transforms


class RerunRecorder:
    """Writes ``path`` with the rerun SDK (offline, no viewer)."""

    def __init__(self, path: Path, jpeg_quality: int = 75):
        self.path = Path(path)
        self.jpeg_quality = jpeg_quality

    def record(
        self, seq: Sequence, frames: FrameArrays, output: SystemOutput | None, appearance: dict[str, np.ndarray] | None
    ) -> None:
        import rerun as rr

        rec = rr.RecordingStream("forest-slam-harness", recording_id=self.path.parent.name)
        rec.save(self.path)
        pos, reference, transforms = aligned_segments(frames, seq)
        valid = frames.valid
        seg = np.where(frames.segment < 0, 0, frames.segment)
        if reference is not None:
            rec.log("world/reference", rr.LineStrips3D([reference], colors=[[200, 200, 200]]), static=True)
        strips, colours = [], []
        for sid in np.unique(seg[valid]):
            strips.append(pos[valid & (seg == sid)])
            colours.append(SEGMENT_COLOURS[int(sid) % len(SEGMENT_COLOURS)])
        if strips:
            rec.log("world/estimate", rr.LineStrips3D(strips, colors=colours), static=True)
        if output is not None and output.points is not None and len(output.points):
            pts = output.points
            main = int(np.bincount(seg[valid]).argmax()) if valid.any() else 0
            if main in transforms:
                pts = transforms[main].apply_points(pts)
            rec.log("world/points", rr.Points3D(pts, colors=output.colours, radii=0.02), static=True)
        cal = seq.calibration
        rec.log("world/camera/image", rr.Pinhole(image_from_camera=cal.K, resolution=[cal.width, cal.height]),
                static=True)  # fmt: skip
        t0 = float(frames.timestamps_s[0])
        for i, frame in enumerate(seq):
            rec.set_time("frame", sequence=i)
            rec.set_time("time", duration=float(frames.timestamps_s[i]) - t0)
            rec.log("world/camera/image", rr.Image(frame.image).compress(jpeg_quality=self.jpeg_quality))
            if valid[i]:
                q = frames.quat_xyzw[i]
                rot = transforms.get(int(seg[i]))
                if rot is not None:
                    from scipy.spatial.transform import Rotation

                    q = Rotation.from_matrix(rot.rotation @ Rotation.from_quat(q).as_matrix()).as_quat()
                rec.log("world/camera", rr.Transform3D(translation=pos[i], quaternion=rr.Quaternion(xyzw=q)))
            rec.log("state", rr.TextLog(str(frames.state[i])))
            rec.log("stats/tracked", rr.Scalars(float(valid[i])))
            rec.log("stats/n_tracked_points", rr.Scalars(float(frames.n_tracked_points[i])))
            if np.isfinite(frames.process_ms[i]):
                rec.log("stats/process_ms", rr.Scalars(float(frames.process_ms[i])))
            for name, values in (appearance or {}).items():
                if np.isfinite(values[i]):
                    rec.log(f"stats/{name}", rr.Scalars(float(values[i])))
        rec.flush()
        rec.disconnect()
