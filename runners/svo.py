"""SVO 1.0 (uzh-rpg/rpg_svo + vikit_common + fast + Sophus at the commits ``IMAGE`` pins, no ROS) through our
headless driver.

Camera: the vikit camera parameters (:func:`to_svo_yaml`). The driver sets ``svo::Config``
(max features, grid size, the tracking-quality thresholds, pyramid levels, initial disparity) and reports every
frame's stage and tracking quality; it also writes SVO's benchmark ``traj_estimate.txt`` (frames tracked in
STAGE_DEFAULT_FRAME), which :meth:`collect` can read when the per-frame file is missing.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration, DistortionModel
from harness.formats.svo_camera import svo_camera_text
from harness.run.contract import ExecRequest, FrameRecord
from harness.run.declaration import (
    Capabilities,
    Component,
    Image,
    LogPattern,
    LoopClosureOutput,
    NativeOutputs,
    SystemDeclaration,
)
from runners._classic import ClassicRunner, frames_from_trajectory, read_svo_traj_estimate
from runners._pacing import PacingParams
from runners._settings import radtan_or_none, refuse_k3, relative_intrinsics

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

CAMERA = "svo_camera.yaml"
IMAGE = Image(
    (
        Component("rpg_svo", "https://github.com/uzh-rpg/rpg_svo.git", "d6161063b47f36ce78252ee4c4fedf3f6d8f2898",
                  "SVO"),
        Component("rpg_vikit", "https://github.com/uzh-rpg/rpg_vikit.git", "10871da6d84c8324212053c40f468c6ab4862ee0",
                  "VIKIT"),
        Component("fast", "https://github.com/uzh-rpg/fast.git", "1153981a7d0263909e998789a5b5029412c28f5a", "FAST"),
        Component("Sophus", "https://github.com/strasdat/Sophus.git", "a621ff2e56c56c839a6c40418d42c3c254424b5c",
                  "SOPHUS"),
    ),
    source_sha256=("a0e5cccfc077ce17e7eb3a67859edf6470aa80f2ba7ff112420fbb1caf520599",),
)
# the texts upstream prints, one pattern per event so that each is counted
LOG_PATTERNS = (
    LogPattern("init_selected", r"Init: Selected (first|second) frame", "info"),
    LogPattern("relocalizing", r"Relocalizing frame"),
    LogPattern("relocalized", r"Relocalization successful", "info"),
    LogPattern("not_enough_matches", r"Not enough matched features"),
    LogPattern("lost_features", r"Lost \d+ features"),
    LogPattern("few_features", r"Tracking less than \d+ features"),
    LogPattern("reset", r"RESET"),
)


class SvoParams(PacingParams):
    """SVO parameters (defaults: svo/src/config.cpp)."""

    model_config = ConfigDict(extra="forbid")

    max_features: int = Field(120, ge=10, le=5000, description="max_fts: features tracked per frame.")
    grid_size: int = Field(30, ge=5, le=200, description="grid_size: feature grid cell size, pixels.")
    quality_min_fts: int = Field(50, ge=1, le=5000, description="quality_min_fts: fewer tracked = insufficient.")
    quality_max_drop_fts: int = Field(40, ge=1, le=5000, description="quality_max_drop_fts: larger drop = bad.")
    n_pyr_levels: int = Field(3, ge=1, le=8, description="n_pyr_levels: image pyramid levels.")
    init_min_disparity: float = Field(50.0, gt=0, le=10_000,
                                      description="init_min_disparity: pixels before initialising.")


def to_svo_yaml(cal: Calibration) -> str:
    """SVO 1.0 camera parameters (vikit camera_loader): Pinhole with cam_d0..d3 = k1 k2 p1 p2, or ATAN (FOV)."""
    if cal.distortion == DistortionModel.fov:
        model, (fx, fy, cx, cy), d = "ATAN", relative_intrinsics(cal), [cal.distortion_coeffs[0]]
    else:
        d = radtan_or_none(cal, "SVO 1.0")
        refuse_k3(cal, "SVO 1.0's pinhole model")
        model, (fx, fy, cx, cy), d = "Pinhole", (cal.fx, cal.fy, cal.cx, cal.cy), d[:4]
    values = {"cam_fx": fx, "cam_fy": fy, "cam_cx": cx, "cam_cy": cy} | {f"cam_d{i}": v for i, v in enumerate(d)}
    return svo_camera_text(model, (cal.width, cal.height), values)


class SvoRunner(ClassicRunner[SvoParams]):
    """SVO 1.0 monocular, per-frame stage and tracking quality."""

    name: ClassVar[str] = "svo"
    Params: ClassVar[type[BaseModel]] = SvoParams
    driver: ClassVar[str] = "harness-svo-driver"
    description: ClassVar[str] = f"SVO 1.0 monocular ({IMAGE.short_ref}, no ROS, Debian 12 build), headless C++ driver"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=IMAGE, log_patterns=LOG_PATTERNS, native=NativeOutputs(frames="traj_estimate.txt"),
        capabilities=Capabilities(pacing=("lockstep", "realtime"),
                                  camera_models=(DistortionModel.none, DistortionModel.radtan, DistortionModel.fov)),
        loop_closure=LoopClosureOutput(False, (), "visual odometry: no loop closure in the system"),
    )  # fmt: skip

    def build_request(self, seq: Sequence, params: SvoParams, workdir: Path, input_dir: Path) -> ExecRequest:
        camera = workdir / CAMERA
        camera.write_text(to_svo_yaml(seq.calibration))
        options = {
            "input": input_dir, "camera": camera, "max_fts": params.max_features, "grid_size": params.grid_size,
            "quality_min_fts": params.quality_min_fts, "quality_max_drop_fts": params.quality_max_drop_fts,
            "n_pyr_levels": params.n_pyr_levels, "init_min_disparity": params.init_min_disparity,
            **params.pacing_options(),
        }  # fmt: skip
        return self.request(options, workdir, [input_dir])

    def native_frames(self, workdir: Path) -> list[FrameRecord] | None:
        native = self.declaration.native.frames
        traj = read_svo_traj_estimate(Path(workdir) / native) if native else None
        if traj is None:
            return None
        times = None
        for cand in (Path(workdir) / "input" / "times.txt",):
            if cand.is_file():
                from harness.formats.times import read_times

                times = read_times(cand)
        return frames_from_trajectory(traj, times)

    def read_native_keyframes(self, path: Path) -> None:
        return None
