"""DSO (JakobEngel/dso at the commit ``IMAGE`` pins) through our headless driver in the ``dso`` image.

Calibration: DSO ``camera.txt`` (:func:`to_dso_camera`); no photometric calibration (mode 1:
affine brightness optimised, or mode 2: perfect images). The point densities are options of our driver that set
DSO's ``setting_desiredPointDensity`` / ``setting_desiredImmatureDensity`` after the preset, not compile-time
constants. Tracking and mapping run in lock-step (``linearizeOperation``, no real-time pacing).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration, DistortionModel
from harness.formats.driver_args import ArgValue
from harness.formats.dso_camera import dso_camera_text
from harness.run.contract import ExecOutcome, ExecRequest, SystemOutput
from harness.run.declaration import (
    Capabilities,
    Component,
    Image,
    LogPattern,
    LoopClosureOutput,
    NativeOutputs,
    SystemDeclaration,
)
from runners._classic import ClassicRunner, read_dso_result
from runners._pacing import PacingParams
from runners._settings import crop_line, refuse_k3

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence
    from harness.types.trajectory import Trajectory

CAMERA = "dso_camera.txt"
IMAGE = Image(
    (Component("dso", "https://github.com/JakobEngel/dso.git", "7b0c99f01d238f801c625beaff90240bcb007198", "DSO"),),
    source_sha256=("2108b629bf37e678dc58414bdf95e140b569c5b4a1bba1ae8e96c9ea09166244",),
)
# the texts upstream prints, one pattern per event so that each is counted
LOG_PATTERNS = (
    LogPattern("init_failed", r"INITIALIZATINO FAILED"),
    LogPattern("resetting", r"RESETTING!"),
    LogPattern("initial_tracking_lost", r"Initial Tracking failed: LOST!"),
    LogPattern("lost", r"^LOST!!"),
    LogPattern("tracking_failed_entirely", r"BIG ERROR! tracking failed entirely"),
    LogPattern("initialized", r"INITIALIZE FROM INITIALIZER", "info"),
    LogPattern("skipframe", r"SKIPFRAME"),
)


class DsoParams(PacingParams):
    """DSO parameters (defaults: upstream preset 0, mode 1)."""

    model_config = ConfigDict(extra="forbid")

    preset: int = Field(
        0, ge=0, le=3, description="DSO preset: 0/1 2000 points, 5-7 KFs; 2/3 800 points at 424x320 (the real-time "
        "playback of presets 1 and 3 is pacing: realtime here)."
    )  # fmt: skip
    photometric_mode: int = Field(1, ge=1, le=2, description="1: no photometric calibration (affine brightness "
                                  "optimised); 2: perfect images (affine fixed).")  # fmt: skip
    desired_point_density: float | None = Field(
        None, gt=0, description="setting_desiredPointDensity (active points); None keeps the preset's (2000 or 800)."
    )
    desired_immature_density: float | None = Field(
        None, gt=0, description="setting_desiredImmatureDensity; None keeps the preset's (1500 or 600)."
    )
    single_threaded: bool = Field(False, description="nomt: single-threaded reductions (closer to repeatable).")


def to_dso_camera(cal: Calibration, out_size: tuple[int, int] | None = None) -> str:
    """DSO ``camera.txt`` with absolute pixel intrinsics; line 3 ``crop`` (undistort and crop) or ``none``.

    DSO's RadTan has no k3: a non-zero k3 is refused. ``out_size`` defaults to the input size.
    """
    k, c = [cal.fx, cal.fy, cal.cx, cal.cy], list(cal.distortion_coeffs)
    if cal.distortion == DistortionModel.none:
        model, values = "Pinhole", [*k, 0]
    elif cal.distortion == DistortionModel.fov:
        model, values = "FOV", [*k, c[0]]
    elif cal.distortion == DistortionModel.equidistant:
        model, values = "EquiDistant", k + c
    else:
        refuse_k3(cal, "DSO's RadTan model")
        model, values = "RadTan", k + c[:4]
    ow, oh = out_size or (cal.width, cal.height)
    return dso_camera_text(model, values, (cal.width, cal.height), crop_line(cal, (ow, oh)), (ow, oh))


class DsoRunner(ClassicRunner[DsoParams]):
    """DSO monocular, no viewer, per-frame poses from an Output3DWrapper."""

    name: ClassVar[str] = "dso"
    Params: ClassVar[type[BaseModel]] = DsoParams
    driver: ClassVar[str] = "harness-dso-driver"
    description: ClassVar[str] = f"DSO monocular ({IMAGE.short_ref}, Debian 12 build), headless C++ driver"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=IMAGE, log_patterns=LOG_PATTERNS, native=NativeOutputs(keyframes="result.txt"),
        capabilities=Capabilities(pacing=("lockstep", "realtime"), camera_models=tuple(DistortionModel)),
        loop_closure=LoopClosureOutput(False, (), "visual odometry: no loop closure in the system"),
    )

    def build_request(self, seq: Sequence, params: DsoParams, workdir: Path, input_dir: Path) -> ExecRequest:
        camera = workdir / CAMERA
        camera.write_text(to_dso_camera(seq.calibration))
        options: dict[str, ArgValue] = {
            "input": input_dir, "calib": camera, "preset": params.preset, "mode": params.photometric_mode,
            "nomt": params.single_threaded, **params.pacing_options(),
        }  # fmt: skip
        if params.desired_point_density is not None:
            options["point_density"] = params.desired_point_density
        if params.desired_immature_density is not None:
            options["immature_density"] = params.desired_immature_density
        return self.request(options, workdir, [input_dir])

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        out = super().collect(workdir, outcome)
        events = out.notes.get("log_events")
        if isinstance(events, dict) and "lost" in events:
            out.gave_up = "DSO declared itself lost (LOST!!) and stopped, as its own example does"
            out.notes["gave_up"] = out.gave_up
        return out

    def read_native_keyframes(self, path: Path) -> Trajectory | None:
        return read_dso_result(path)
