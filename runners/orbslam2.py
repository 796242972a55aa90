"""ORB-SLAM2 (monocular, raulmur/ORB_SLAM2 f2e6f51) through our headless driver in the ``orbslam2`` image.

Settings: the ORB-SLAM2 ``%YAML:1.0`` file (camera, fps, ``ORBextractor.*``) written by
:func:`harness.calibration_io.to_orbslam2_settings`. Vocabulary: the same handling as ORB-SLAM3 (the harness's
built DBoW2 text vocabulary by default, the official ``ORBvoc.txt`` when given).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel

from harness.calibration import Calibration
from runners._classic import ClassicRunner, read_orbslam2_keyframes
from runners.base import ExecRequest, OrbParams, OrbVocabularyMixin, image_tag
from runners.inputs import materialise_canonical

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence
    from harness.traj.trajectory import Trajectory

SETTINGS = "orbslam2_settings.yaml"


class OrbSlam2Params(OrbParams):
    """ORB-SLAM2 monocular parameters (defaults: the TUM monocular examples)."""


def orbslam2_settings_text(cal: Calibration, params: OrbSlam2Params, fps: float | None) -> str:
    """The ORB-SLAM2 monocular settings for ``cal`` and ``params``; ``fps`` (Hz) fills in a calibration without
    a frame rate."""
    from harness.calibration_io import to_orbslam2_settings

    if cal.fps is None and fps:
        cal = cal.model_copy(update={"fps": float(fps)})
    return to_orbslam2_settings(cal, params.orb_settings())


class OrbSlam2Runner(OrbVocabularyMixin, ClassicRunner):
    """ORB-SLAM2 monocular, viewer compiled out, per-frame TrackMonocular + GetTrackingState."""

    name: ClassVar[str] = "orbslam2"
    Params: ClassVar[type[BaseModel]] = OrbSlam2Params
    docker_image: ClassVar[str | None] = image_tag("orbslam2")
    driver: ClassVar[str] = "harness-orbslam2-driver"
    native_keyframes: ClassVar[str | None] = "KeyFrameTrajectory.txt"
    description: ClassVar[str] = "ORB-SLAM2 monocular (f2e6f51, Debian 12 build), headless C++ driver"

    def prepare(self, seq: Sequence, params: BaseModel, workdir: Path) -> ExecRequest:
        assert isinstance(params, OrbSlam2Params)
        workdir = Path(workdir).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        vocab = self.vocabulary(params)
        input_dir = materialise_canonical(seq, workdir)
        settings = workdir / SETTINGS
        settings.write_text(orbslam2_settings_text(seq.calibration, params, seq.fps))
        return self.request(
            [f"vocab={vocab}", f"settings={settings}", f"input={input_dir}", f"speed={params.playback_speed:g}",
             f"idle_ratio={params.idle_ratio:g}"],
            workdir,
            [input_dir, vocab],
        )

    def read_native_keyframes(self, path: Path) -> Trajectory | None:
        return read_orbslam2_keyframes(path)
