"""ORB-SLAM3 (monocular) from the pyorbslam3 wheel, run headless in a child process (``runners.orbslam3_child``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel

from harness.calibration import Calibration, DistortionModel
from harness.formats.driver_args import long_option_args
from harness.formats.opencv_yaml import Entry, opencv_yaml_text
from harness.run.contract import ExecOutcome, ExecRequest, Runner, SystemOutput, collect_driver_output
from harness.run.declaration import Capabilities, Image, LoopClosureOutput, SystemDeclaration
from runners._orb import (
    ORB_INPUTS,
    OrbParams,
    OrbVocabularyMixin,
    orb_entries,
    orb_from_settings_keys,
    settings_comment,
)
from runners._pacing import PacedRunnerMixin
from runners._settings import radtan_or_none, require_fps

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

SETTINGS = "orbslam3_settings.yaml"


class OrbSlam3Params(OrbParams):
    """ORB-SLAM3 monocular parameters (defaults are those of the EuRoC monocular example)."""


def to_orbslam3_settings(
    cal: Calibration, orb: dict | OrbParams | None = None, new_size: tuple[int, int] | None = None
) -> str:
    """ORB-SLAM3 v1.0 monocular settings (``File.version: "1.0"``); PinHole (+radtan) or KannalaBrandt8; ``orb``
    is OrbParams or a dict in the file's keys (``nFeatures`` ..., ``rgb``).

    ``new_size`` (width, height) makes ORB-SLAM3 resize the images itself (Camera.newWidth/newHeight).
    """
    p, rgb = orb_from_settings_keys(orb)
    names: tuple[str, ...]
    if cal.distortion == DistortionModel.equidistant:
        cam_type, names, d = "KannalaBrandt8", ("k1", "k2", "k3", "k4"), list(cal.distortion_coeffs)
    else:
        d = radtan_or_none(cal, "ORB-SLAM3")
        cam_type, names = "PinHole", ("k1", "k2", "p1", "p2", "k3")[: len(d)]
    k = {"fx": cal.fx, "fy": cal.fy, "cx": cal.cx, "cy": cal.cy}
    entries: list[Entry] = [
        ("File.version", "1.0"), None, ("Camera.type", cam_type), None,
        *((f"Camera1.{n}", v) for n, v in k.items()), None,
        *((f"Camera1.{n}", v) for n, v in zip(names, d, strict=True)), None,
        ("Camera.width", cal.width), ("Camera.height", cal.height),
    ]  # fmt: skip
    if new_size is not None:
        entries += [("Camera.newWidth", int(new_size[0])), ("Camera.newHeight", int(new_size[1]))]
    entries += [None, ("Camera.fps", int(round(require_fps(cal, "ORB-SLAM3")))), ("Camera.RGB", int(rgb)), None]
    return opencv_yaml_text(entries + orb_entries(p), [settings_comment(cal)])


class OrbSlam3Runner(OrbVocabularyMixin, PacedRunnerMixin, Runner[OrbSlam3Params]):
    """ORB-SLAM3 v1.0 monocular (pyorbslam3 wheel), headless."""

    name: ClassVar[str] = "orbslam3"
    Params: ClassVar[type[BaseModel]] = OrbSlam3Params
    backends: ClassVar[tuple[str, ...]] = ("local", "docker")
    description: ClassVar[str] = "ORB-SLAM3 v1.0 monocular (pyorbslam3 wheel), headless child process"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=Image(needs_harness=True, build_args={"PYORBSLAM3_VERSION": "0.1.1"}),
        capabilities=Capabilities(pacing=("lockstep", "realtime"), camera_models=(
            DistortionModel.none, DistortionModel.radtan, DistortionModel.equidistant)),
        loop_closure=LoopClosureOutput(True, (r"\*Loop detected", r"\*Merge detected"),
                                       "prints '*Loop detected' or '*Merge detected' (LoopClosing::Run)"),
        inputs=ORB_INPUTS,
    )  # fmt: skip

    def local_version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return f"pyorbslam3-{version('pyorbslam3')}"
        except PackageNotFoundError:
            return "pyorbslam3-missing"

    def unavailable_reason(self, backend: str = "local") -> str | None:
        reason = super().unavailable_reason(backend)
        if reason or backend == "docker":
            return reason
        from importlib.util import find_spec

        if find_spec("pyorbslam3") is None:
            return "pyorbslam3 is not installed (pip install 'forest-slam-harness[orbslam3]')"
        return None

    def build_request(self, seq: Sequence, params: OrbSlam3Params, workdir: Path, input_dir: Path) -> ExecRequest:
        vocab = self.vocabulary(params)
        cal = seq.calibration.model_copy(update={"fps": float(seq.fps)}) if seq.fps else seq.calibration
        settings = workdir / SETTINGS
        settings.write_text(to_orbslam3_settings(cal, params))
        # the settings by name, relative to the work dir the process runs in: OpenCV's FileStorage cannot open a
        # path holding a newline, and reads a '?' in it as the start of its own options
        argv = [sys.executable, "-u", "-m", "runners.orbslam3_child", *long_option_args({
            "input": input_dir, "settings": settings.name, "vocab": vocab, "out": workdir,
            "pacing": params.pacing.value, "speed": params.playback_speed, "idle-ratio": params.idle_ratio,
        })]  # fmt: skip
        return ExecRequest(argv=argv, workdir=workdir, ro_paths=[input_dir, vocab], env={"OMP_NUM_THREADS": "1"})

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        out = collect_driver_output(Path(workdir))
        timing = Path(workdir) / "driver_timing.json"
        if timing.is_file():
            try:
                out.notes["driver_timing"] = json.loads(timing.read_text())
            except json.JSONDecodeError:
                pass
        return out
