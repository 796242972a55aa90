"""Shared machinery of the four classic systems run through our C++ drivers (ORB-SLAM2, DSO, LSD-SLAM, SVO).

Each system's image (``docker/<system>/``) installs a driver ``harness-<system>-driver`` on PATH that takes
``key=value`` arguments, reads the canonical layout (``input=DIR``: ``images/`` + ``times.txt``) and the system's
own settings file, runs headless as fast as possible, and writes the driver output contract (``driver_frames.csv``
per frame, flushed; ``keyframes.tum``; ``points.ply``) into the work directory, plus the system's own native output
where it has one (ORB-SLAM2 ``KeyFrameTrajectory.txt``, DSO ``result.txt``, SVO ``traj_estimate.txt``).
The same driver built natively and put on PATH makes the ``local`` backend available.

:func:`harness.run.declaration.match_log_patterns` counts each system's known failure and progress messages (the
lines its upstream code prints on initialisation failure, loss, reset, relocalisation: the ``log_patterns`` of its
declaration) in the run's stdout/stderr; its native keyframe and per-frame files are the ``native`` outputs of its
declaration.
"""

from __future__ import annotations

import logging
import math
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import ClassVar, TypeVar

import numpy as np

from harness.errors import SettingsError
from harness.formats.driver_args import ArgValue, key_value_args
from harness.run.contract import (
    DRIVER_FRAMES,
    KEYFRAMES,
    BadOutputError,
    ExecOutcome,
    ExecRequest,
    FrameRecord,
    FrameState,
    Runner,
    SystemOutput,
    collect_driver_output,
    read_native_tum,
)
from harness.run.declaration import LogPattern as LogPattern  # the pattern type the declarations use
from harness.run.declaration import match_log_patterns
from harness.types.trajectory import Trajectory
from runners._pacing import PacedRunnerMixin, PacingParams

log = logging.getLogger(__name__)


def read_logs(outcome: ExecOutcome | None, workdir: Path) -> str:
    """stdout + stderr of the run (the backend's files, else the work directory's ``*.log``)."""
    paths = [outcome.stdout_path, outcome.stderr_path] if outcome is not None else sorted(workdir.glob("std*.log"))
    parts = []
    for p in paths:
        try:
            parts.append(Path(p).read_text(errors="replace"))
        except OSError:
            continue
    return "\n".join(parts)


# -- native output formats ---------------------------------------------------------------------------------------


def read_orbslam2_keyframes(path: Path) -> Trajectory | None:
    """ORB-SLAM2 ``KeyFrameTrajectory.txt`` (SaveKeyFrameTrajectoryTUM): keyframes, TUM, camera-to-world."""
    return read_native_tum(path, "ORB-SLAM2 KeyFrameTrajectory.txt")


def read_dso_result(path: Path) -> Trajectory | None:
    """DSO ``result.txt`` (printResult): marginalised keyframes, ``t tx ty tz qx qy qz qw`` camToWorld."""
    return read_native_tum(path, "DSO result.txt")


def read_svo_traj_estimate(path: Path) -> Trajectory | None:
    """SVO ``traj_estimate.txt``: ``t tx ty tz qx qy qz qw`` (T_w_f, camera-to-world) for every frame tracked in
    STAGE_DEFAULT_FRAME (SVO 1.0 benchmark node), or with a leading frame id ``id t tx ... qw`` (SVO Pro)."""
    return read_native_tum(path, frame_id=True)


def frames_from_trajectory(traj: Trajectory, timestamps_s: np.ndarray | None = None) -> list[FrameRecord]:
    """Per-frame records from a native per-frame trajectory (every pose is a tracked frame); with the sequence's
    ``timestamps_s`` the frames without a pose are reported as lost (after the first pose) or not initialised."""
    poses = traj.matrices()
    by_time = {round(float(t), 6): p for t, p in zip(traj.timestamps_s, poses)}
    if timestamps_s is None:
        return [
            FrameRecord(i, float(t), FrameState.ok, p, 0, math.nan)
            for i, (t, p) in enumerate(zip(traj.timestamps_s, poses))
        ]
    out, started = [], False
    for i, t in enumerate(timestamps_s):
        p = by_time.get(round(float(t), 6))
        started = started or p is not None
        state = FrameState.ok if p is not None else (FrameState.lost if started else FrameState.not_initialised)
        out.append(FrameRecord(i, float(t), state, p, 0, math.nan))
    return out


# -- the runner base ---------------------------------------------------------------------------------------------


P = TypeVar("P", bound=PacingParams)


class ClassicRunner(PacedRunnerMixin, Runner[P]):
    """Base of the four driver-based runners: backends docker (the image) and local (the driver on PATH)."""

    backends: ClassVar[tuple[str, ...]] = ("docker", "local")
    driver: ClassVar[str]  # executable name, on PATH in the image

    def local_version(self) -> str:
        return f"{self.name}-driver-local" if shutil.which(self.driver) else f"{self.name}-unbuilt"

    def unavailable_reason(self, backend: str = "docker") -> str | None:
        reason = super().unavailable_reason(backend)
        if reason:
            return reason
        if backend == "local" and shutil.which(self.driver) is None:
            return (
                f"the {self.driver} driver is not on PATH (build docker/{self.name} natively, or use "
                f"--backend docker after `harness build --system {self.name} --source PATH`)"
            )
        return None

    def request(self, options: Mapping[str, ArgValue], workdir: Path, ro_paths: list[Path],
                timeout_s: float = 3600.0) -> ExecRequest:
        """The driver's command line: ``options`` then ``out=workdir``, as ``key=value`` words written by
        :func:`harness.formats.driver_args.key_value_args` (a value it cannot pass is a SettingsError)."""
        if "out" in options:
            raise SettingsError("is set by the runner", field="out", expected="options without 'out'")
        return ExecRequest(
            argv=[self.driver, *key_value_args({**options, "out": workdir})],
            workdir=workdir,
            ro_paths=ro_paths,
            env={"OMP_NUM_THREADS": "1"},
            image=self.docker_image,
            timeout_s=timeout_s,
        )

    def native_frames(self, workdir: Path) -> list[FrameRecord] | None:
        """Per-frame records from the system's own per-frame output when the driver's are missing (SVO)."""
        return None

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        workdir = Path(workdir)
        if (workdir / DRIVER_FRAMES).is_file():
            out = collect_driver_output(workdir)
        else:
            frames = self.native_frames(workdir)
            if frames is None:
                raise BadOutputError("the driver wrote no per-frame output", file=workdir / DRIVER_FRAMES)
            out = SystemOutput(frames=frames)
            out.notes["frames_from"] = "native"
        native_keyframes = self.declaration.native.keyframes
        if native_keyframes:
            native = self.read_native_keyframes(workdir / native_keyframes)
            if native is not None:
                out.notes["native_keyframes"] = len(native.timestamps_s)
                if out.keyframes is None or not (workdir / KEYFRAMES).is_file():
                    out.keyframes = native
        events = match_log_patterns(self.declaration.log_patterns, read_logs(outcome, workdir))
        if events:
            out.notes["log_events"] = events
        return out

    def read_native_keyframes(self, path: Path) -> Trajectory | None:
        return read_native_tum(path, self.declaration.native.keyframes or path.name)

