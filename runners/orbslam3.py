"""ORB-SLAM3 (monocular) from the pyorbslam3 wheel, run headless in a child process (``runners.orbslam3_child``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel, Field

from harness.calibration import Calibration
from runners.base import (
    ExecOutcome,
    ExecRequest,
    OrbParams,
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


class OrbSlam3Params(OrbParams):
    """ORB-SLAM3 monocular parameters (defaults are those of the EuRoC monocular example)."""


def orbslam3_settings_text(cal: Calibration, params: OrbSlam3Params, fps: float | None) -> str:
    """The ORB-SLAM3 v1.0 monocular settings file for ``cal`` and ``params``; ``fps`` (Hz, the sequence's median
    rate) fills in a calibration without a frame rate."""
    from harness.calibration_io import to_orbslam3_settings

    if fps:
        cal = cal.model_copy(update={"fps": float(fps)})
    return to_orbslam3_settings(cal, params.orb_settings())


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
