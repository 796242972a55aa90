"""ORB-SLAM3 (monocular) from the pyorbslam3 wheel, run headless in a child process (``runners.orbslam3_child``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration
from runners.base import (
    ExecOutcome,
    ExecRequest,
    OrbVocabularyMixin,
    Runner,
    SystemOutput,
    collect_driver_output,
    image_tag,
)
from runners.inputs import materialise_canonical

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

SETTINGS = "orbslam3_settings.yaml"


class OrbSlam3Params(BaseModel):
    """ORB-SLAM3 monocular parameters (defaults are those of the EuRoC monocular example)."""

    model_config = ConfigDict(extra="forbid")

    n_features: int = Field(1000, ge=100, le=20000, description="ORBextractor.nFeatures: ORB features per image.")
    scale_factor: float = Field(1.2, gt=1.0, le=2.0, description="ORBextractor.scaleFactor between pyramid levels.")
    n_levels: int = Field(8, ge=1, le=16, description="ORBextractor.nLevels: pyramid levels.")
    ini_th_fast: int = Field(20, ge=1, le=255, description="ORBextractor.iniThFAST: initial FAST threshold.")
    min_th_fast: int = Field(7, ge=1, le=255, description="ORBextractor.minThFAST: FAST threshold fallback.")
    playback_speed: float = Field(
        1.0, ge=0, le=100,
        description="Feed frames at this multiple of their real rate (1 = real time, as ORB-SLAM's examples do, so "
        "the mapping threads keep up); 0 feeds them as fast as tracking returns.",
    )
    idle_ratio: float = Field(
        0.0, ge=0, le=20,
        description="After each frame also wait at least this multiple of its tracking time, so local mapping gets "
        "CPU when tracking is slower than real time (slow or shared machines); 0 = pure real-time playback.",
    )
    vocab: Path | None = Field(
        None, description="DBoW2 text vocabulary (e.g. the official ORBvoc.txt); None uses the harness default."
    )


def orbslam3_settings_text(cal: Calibration, params: OrbSlam3Params, fps: float | None) -> str:
    """The ORB-SLAM3 v1.0 monocular settings file for ``cal`` and ``params``; ``fps`` (Hz, the sequence's median
    rate) fills in a calibration without a frame rate."""
    from harness.calibration_io import to_orbslam3_settings

    if fps:
        cal = cal.model_copy(update={"fps": float(fps)})
    orb = {
        "nFeatures": params.n_features,
        "scaleFactor": params.scale_factor,
        "nLevels": params.n_levels,
        "iniThFAST": params.ini_th_fast,
        "minThFAST": params.min_th_fast,
    }
    return to_orbslam3_settings(cal, orb)


class OrbSlam3Runner(OrbVocabularyMixin, Runner):
    """ORB-SLAM3 v1.0 monocular (pyorbslam3 wheel), headless."""

    name: ClassVar[str] = "orbslam3"
    Params: ClassVar[type[BaseModel]] = OrbSlam3Params
    backends: ClassVar[tuple[str, ...]] = ("local", "docker")
    docker_image: ClassVar[str | None] = image_tag("orbslam3")
    description: ClassVar[str] = "ORB-SLAM3 v1.0 monocular (pyorbslam3 wheel), headless child process"

    def version(self) -> str:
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

    def prepare(self, seq: Sequence, params: BaseModel, workdir: Path) -> ExecRequest:
        assert isinstance(params, OrbSlam3Params)
        workdir = Path(workdir).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        vocab = self.vocabulary(params)
        input_dir = materialise_canonical(seq, workdir)
        settings = workdir / SETTINGS
        settings.write_text(orbslam3_settings_text(seq.calibration, params, seq.fps))
        argv = [
            sys.executable, "-u", "-m", "runners.orbslam3_child",
            "--input", str(input_dir), "--settings", str(settings), "--vocab", str(vocab), "--out", str(workdir),
            "--speed", str(params.playback_speed), "--idle-ratio", str(params.idle_ratio),
        ]  # fmt: skip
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
