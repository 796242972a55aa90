"""LSD-SLAM (tum-vision/lsd_slam at the commit ``IMAGE`` pins, core built without ROS) through our headless driver in
its image.

LSD-SLAM needs output images whose width and height are multiples of 16. Without distortion, :meth:`adapt_sequence`
crops (centred; default) or resizes the sequence to the largest such size and updates the calibration; with
distortion, LSD-SLAM's own undistorter maps the input to that size (cfg line 3 ``crop``). Calibration:
:func:`to_lsd_cfg`. Timestamps come from ``times.txt`` (upstream's ``dataset_slam`` invents
0.03 s steps); frames are tracked with ``blockUntilMapped`` (``_hz:=0`` behaviour: no real-time pacing).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError
from harness.formats.dso_camera import dso_camera_text
from harness.run.contract import ExecRequest
from harness.run.declaration import Capabilities, Component, Image, LogPattern, LoopClosureOutput, SystemDeclaration
from runners._classic import ClassicRunner
from runners._pacing import PacingParams
from runners._settings import FISHEYE_HINT, crop_line, refuse_k3, relative_intrinsics

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

CALIB = "lsd_calib.cfg"
IMAGE = Image(
    (
        Component("lsd_slam", "https://github.com/tum-vision/lsd_slam.git", "d1e6f0e1a027889985d2e6b4c0fe7a90b0c75067",
                  "LSD"),
        Component("g2o", "https://github.com/RainerKuemmerle/g2o.git", "21b7ce45c9c129879f800a7047d3e4be7251444f",
                  "G2O"),
    ),
    source_sha256=("ff6178c3a24bffa57f34325edf79d5a066b43320ca1aae587d703cc6c59e8859",),
)
# the texts upstream prints, one pattern per event so that each is counted
LOG_PATTERNS = (
    LogPattern("tracking_lost", r"TRACKING LOST for frame (\d+)"),
    LogPattern("relocalized", r"RELOCALIZED! frame (\d+)", "info"),
    LogPattern("relocalization_failed", r"RELOCALIZATION FAILED BADLY"),
    LogPattern("full_reset", r"FULL RESET!"),
    LogPattern("graph_finalized", r"Done Finalizing Graph", "info"),
    LogPattern("bad_size", r"image dimensions must be multiples of 16"),
)


class LsdSlamParams(PacingParams):
    """LSD-SLAM parameters (defaults: upstream settings.cpp)."""

    model_config = ConfigDict(extra="forbid")

    kf_usage_weight: float = Field(3.0, ge=0, le=100, description="KFUsageWeight: new keyframe by pixel usage.")
    kf_dist_weight: float = Field(4.0, ge=0, le=100, description="KFDistWeight: new keyframe by distance.")
    min_use_grad: float = Field(5.0, ge=0, le=255, description="minUseGrad: minimum image gradient for a pixel.")
    multithreading: bool = Field(True, description="multiThreading (False reduces run-to-run variance).")
    fit_16: Literal["crop", "resize"] = Field(
        "crop", description="How an undistorted sequence is brought to multiples of 16: centred crop or resize."
    )


def size_16(width: int, height: int) -> tuple[int, int]:
    """The largest width x height, both multiples of 16, not larger than the input."""
    return width // 16 * 16, height // 16 * 16


def fit_to_16(seq: Sequence, how: str) -> Sequence:
    """``seq`` cropped (centred) or resized to multiples of 16 when it has no distortion and is not already;
    the Sequence operations update the calibration."""
    cal = seq.calibration
    w16, h16 = size_16(cal.width, cal.height)
    if (w16, h16) == (cal.width, cal.height) or cal.distortion != DistortionModel.none:
        return seq
    if how == "resize":
        return seq.resize(w16, h16)
    return seq.crop(((cal.width - w16) // 2, (cal.height - h16) // 2, w16, h16))


def to_lsd_cfg(cal: Calibration, out_size: tuple[int, int] | None = None) -> str:
    """LSD-SLAM calib cfg: FOV/ATAN relative intrinsics (pinhole = omega 0) or OpenCV ``fx fy cx cy k1 k2 p1 p2``;
    ``out_size`` defaults to the input size rounded down to multiples of 16."""
    ow, oh = out_size or size_16(cal.width, cal.height)
    if ow % 16 or oh % 16:
        raise CalibrationError(
            f"LSD-SLAM output size {ow}x{oh} is not a multiple of 16",
            field="out_size",
            expected="width and height divisible by 16",
        )
    if cal.distortion in (DistortionModel.none, DistortionModel.fov):
        omega = cal.distortion_coeffs[0] if cal.distortion == DistortionModel.fov else 0.0
        values: tuple[float, ...] = (*relative_intrinsics(cal), omega)
    elif cal.distortion == DistortionModel.radtan:
        refuse_k3(cal, "LSD-SLAM's OpenCV model")
        values = (cal.fx, cal.fy, cal.cx, cal.cy, *cal.distortion_coeffs[:4])
    else:
        raise CalibrationError(
            "LSD-SLAM has no equidistant (fisheye) model", field="distortion", expected="none, fov or radtan",
            hint=FISHEYE_HINT,
        )
    return dso_camera_text(None, values, (cal.width, cal.height), crop_line(cal, (ow, oh)), (ow, oh))


class LsdSlamRunner(ClassicRunner[LsdSlamParams]):
    """LSD-SLAM monocular, displays off, per-frame poses from an Output3DWrapper."""

    name: ClassVar[str] = "lsd_slam"
    Params: ClassVar[type[BaseModel]] = LsdSlamParams
    driver: ClassVar[str] = "harness-lsd_slam-driver"
    description: ClassVar[str] = (f"LSD-SLAM monocular ({IMAGE.short_ref} core, no ROS, Debian 12 build), headless "
                                  "C++ driver")  # fmt: skip
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=IMAGE, log_patterns=LOG_PATTERNS,
        capabilities=Capabilities(pacing=("lockstep", "realtime"),
                                  camera_models=(DistortionModel.none, DistortionModel.fov, DistortionModel.radtan)),
        loop_closure=LoopClosureOutput(
            None, (), "loop constraints are not printed one by one and no keyframe graph is written"),
    )  # fmt: skip

    def adapt_sequence(self, seq: Sequence, params: LsdSlamParams) -> Sequence:
        return fit_to_16(seq, params.fit_16)

    def build_request(self, seq: Sequence, params: LsdSlamParams, workdir: Path, input_dir: Path) -> ExecRequest:
        calib = workdir / CALIB
        cal = seq.calibration
        calib.write_text(to_lsd_cfg(cal, size_16(cal.width, cal.height)))
        options = {
            "input": input_dir, "calib": calib, "kf_usage_weight": params.kf_usage_weight,
            "kf_dist_weight": params.kf_dist_weight, "min_use_grad": params.min_use_grad,
            "multithreading": params.multithreading, **params.pacing_options(),
        }  # fmt: skip
        return self.request(options, workdir, [input_dir])
