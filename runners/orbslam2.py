"""ORB-SLAM2 (monocular, raulmur/ORB_SLAM2 at the commit ``IMAGE`` pins) through our headless driver in its image.

Settings: the ORB-SLAM2 ``%YAML:1.0`` file (camera, fps, ``ORBextractor.*``) written by
:func:`to_orbslam2_settings`. Vocabulary: the same handling as ORB-SLAM3 (the harness's built DBoW2 text
vocabulary by default, the official ``ORBvoc.txt`` when given).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel

from harness.calibration import Calibration, DistortionModel
from harness.formats.opencv_yaml import Entry, opencv_yaml_text
from harness.run.contract import ExecRequest
from harness.run.declaration import (
    Capabilities,
    Component,
    Image,
    LogPattern,
    LoopClosureOutput,
    NativeOutputs,
    SystemDeclaration,
)
from runners._classic import ClassicRunner, read_orbslam2_keyframes
from runners._orb import (
    ORB_INPUTS,
    OrbParams,
    OrbVocabularyMixin,
    orb_entries,
    orb_from_settings_keys,
    settings_comment,
)
from runners._settings import radtan_or_none, require_fps

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence
    from harness.types.trajectory import Trajectory

SETTINGS = "orbslam2_settings.yaml"
IMAGE = Image(
    (Component("ORB_SLAM2", "https://github.com/raulmur/ORB_SLAM2.git", "f2e6f51cdc8d067655d90a78c06261378e07e8f3",
               "ORBSLAM2"),),
    source_sha256=("e276cfdc5fe0b5be560cd98d01da43906bd8506747a5462b827a8724527433f4",),
)
# the texts upstream prints, one pattern per event so that each is counted
LOG_PATTERNS = (
    LogPattern("wrong_initialization", r"Wrong initialization, reseting"),
    LogPattern("lost_after_init", r"Track lost soon after initialisation"),
    LogPattern("system_reset", r"System Reseting"),
    LogPattern("new_map", r"New [Mm]ap created with (\d+) points", "info"),
    LogPattern("loop_detected", r"Loop detected!", "info"),
)


class OrbSlam2Params(OrbParams):
    """ORB-SLAM2 monocular parameters (defaults: the TUM monocular examples)."""


def to_orbslam2_settings(cal: Calibration, orb: dict | OrbParams | None = None) -> str:
    """ORB-SLAM2 monocular settings (``%YAML:1.0``): Camera.fx..k3, fps, RGB, ORBextractor.*, Viewer.*; ``orb`` is
    OrbParams or a dict in the file's keys (``nFeatures`` ..., ``rgb``)."""
    p, rgb = orb_from_settings_keys(orb)
    d = radtan_or_none(cal, "ORB-SLAM2")
    k = {"fx": cal.fx, "fy": cal.fy, "cx": cal.cx, "cy": cal.cy}
    entries: list[Entry] = [
        *((f"Camera.{n}", v) for n, v in k.items()), None,
        *((f"Camera.{n}", v) for n, v in zip(("k1", "k2", "p1", "p2", "k3"), d)), None,
        ("Camera.fps", float(require_fps(cal, "ORB-SLAM2"))), ("Camera.RGB", int(rgb)), None,
    ]  # fmt: skip
    return opencv_yaml_text(entries + orb_entries(p), [settings_comment(cal)])


class OrbSlam2Runner(OrbVocabularyMixin, ClassicRunner[OrbSlam2Params]):
    """ORB-SLAM2 monocular, viewer compiled out, per-frame TrackMonocular + GetTrackingState."""

    name: ClassVar[str] = "orbslam2"
    Params: ClassVar[type[BaseModel]] = OrbSlam2Params
    driver: ClassVar[str] = "harness-orbslam2-driver"
    description: ClassVar[str] = f"ORB-SLAM2 monocular ({IMAGE.short_ref}, Debian 12 build), headless C++ driver"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=IMAGE, log_patterns=LOG_PATTERNS, native=NativeOutputs(keyframes="KeyFrameTrajectory.txt"),
        capabilities=Capabilities(pacing=("lockstep", "realtime"),
                                  camera_models=(DistortionModel.none, DistortionModel.radtan)),
        loop_closure=LoopClosureOutput(
            True, (r"Loop detected!",), "prints 'Loop detected!' (LoopClosing::CorrectLoop)"),
        inputs=ORB_INPUTS,
    )  # fmt: skip

    def build_request(self, seq: Sequence, params: OrbSlam2Params, workdir: Path, input_dir: Path) -> ExecRequest:
        vocab = self.vocabulary(params)
        cal = seq.calibration
        if cal.fps is None and seq.fps:
            cal = cal.model_copy(update={"fps": float(seq.fps)})
        settings = workdir / SETTINGS
        settings.write_text(to_orbslam2_settings(cal, params))
        # the settings by name, relative to the work dir the driver runs in: OpenCV's FileStorage cannot open a
        # path holding a newline, and reads a '?' in it as the start of its own options
        options = {"vocab": vocab, "settings": settings.name, "input": input_dir, **params.pacing_options()}
        return self.request(options, workdir, [input_dir, vocab])

    def read_native_keyframes(self, path: Path) -> Trajectory | None:
        return read_orbslam2_keyframes(path)
