"""COLMAP through pycolmap (CPU): the offline structure-from-motion reference, run in a child process."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from harness.calibration import Calibration, DistortionModel
from harness.errors import RunnerError
from harness.formats.driver_args import arg_text, long_option_args, write_options_json
from harness.run.contract import ExecOutcome, ExecRequest, Runner, SystemOutput, collect_driver_output
from harness.run.declaration import Capabilities, SystemDeclaration

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence


class ColmapParams(BaseModel):
    """Sequential SfM options (shared by ``pycolmap`` and the ``colmap`` CLI runner)."""

    model_config = ConfigDict(extra="forbid")

    max_features: int = Field(2048, ge=64, le=65536, description="SIFT features per image.")
    max_image_size: int = Field(-1, ge=-1, le=32768,
                                description="Downscale images larger than this (pixels); -1 keeps size.")
    overlap: int = Field(10, ge=1, le=200, description="Sequential matching: match each image with the next N.")
    loop_detection: bool = Field(False, description="Sequential matching with loop detection (needs vocab_tree_path).")
    vocab_tree_path: Path | None = Field(None, description="COLMAP vocabulary tree for loop detection.")
    init_min_tri_angle: float = Field(
        4.0, gt=0, lt=180, description="Mapper.init_min_tri_angle (degrees); COLMAP's 16 rejects forward motion."
    )
    init_max_forward_motion: float = Field(
        0.999, gt=0, le=1, description="Mapper.init_max_forward_motion; COLMAP's 0.95 rejects forward motion."
    )
    refine_intrinsics: bool = Field(False, description="Refine focal length and distortion in bundle adjustment.")
    num_threads: int = Field(-1, ge=-1, le=1024, description="Threads (-1: all cores, or the run's cpus limit).")
    random_seed: int = Field(0, ge=0, le=2**31 - 1, description="Mapper random seed (COLMAP takes a C int).")

    @model_validator(mode="after")
    def _loop_needs_tree(self) -> ColmapParams:
        if self.loop_detection and self.vocab_tree_path is None:
            raise ValueError("loop_detection needs vocab_tree_path (a COLMAP vocabulary tree file)")
        return self


#: both COLMAP runners: every camera model (:func:`to_colmap`), the whole sequence at once (no pacing)
CAPABILITIES = Capabilities(camera_models=tuple(DistortionModel))


def to_colmap(cal: Calibration) -> tuple[str, list[float]]:
    """COLMAP camera model name and parameters; the principal point is shifted by +0.5 px (COLMAP convention).

    none -> PINHOLE, radtan -> OPENCV (or FULL_OPENCV with k3), equidistant -> OPENCV_FISHEYE, fov -> FOV.
    """
    k = [cal.fx, cal.fy, cal.cx + 0.5, cal.cy + 0.5]
    c = list(cal.distortion_coeffs)
    if cal.distortion == DistortionModel.none:
        return "PINHOLE", k
    if cal.distortion == DistortionModel.radtan:
        if len(c) == 5 and c[4] != 0:
            return "FULL_OPENCV", k + c[:4] + [c[4], 0.0, 0.0, 0.0]
        return "OPENCV", k + c[:4]
    if cal.distortion == DistortionModel.equidistant:
        return "OPENCV_FISHEYE", k + c
    return "FOV", k + c


def write_colmap_options(seq: Sequence, params: ColmapParams, path: Path) -> Path:
    """The options file the colmap/pycolmap children read: the parameters plus the camera model of ``seq``."""
    model, cam_params = to_colmap(seq.calibration)
    options = params.model_dump(mode="json") | {"camera_model": model, "camera_params": cam_params}
    if params.vocab_tree_path is not None:  # absolute: the child runs in the work dir
        options["vocab_tree_path"] = arg_text("vocab_tree_path", params.vocab_tree_path.resolve())
    write_options_json(path, options)
    return path


def read_colmap_summary(workdir: Path, out: SystemOutput) -> SystemOutput:
    summary = Path(workdir) / "colmap_summary.json"
    if summary.is_file():
        try:
            out.notes.update(json.loads(summary.read_text()))
        except json.JSONDecodeError:
            pass
    return out


class PycolmapRunner(Runner[ColmapParams]):
    """Incremental SfM with pycolmap on the CPU (SIFT, sequential matching, incremental mapping)."""

    name: ClassVar[str] = "pycolmap"
    Params: ClassVar[type[BaseModel]] = ColmapParams
    backends: ClassVar[tuple[str, ...]] = ("local",)
    description: ClassVar[str] = "COLMAP incremental SfM via pycolmap (CPU), offline reference"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(capabilities=CAPABILITIES)

    def local_version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return f"pycolmap-{version('pycolmap')}"
        except PackageNotFoundError:
            return "pycolmap-missing"

    def unavailable_reason(self, backend: str = "local") -> str | None:
        reason = super().unavailable_reason(backend)
        if reason:
            return reason
        from importlib.util import find_spec

        if find_spec("pycolmap") is None:
            return "pycolmap is not installed (pip install 'forest-slam-harness[colmap]')"
        return None

    def build_request(self, seq: Sequence, params: ColmapParams, workdir: Path, input_dir: Path) -> ExecRequest:
        reason = self.unavailable_reason("local")
        if reason:
            raise RunnerError(reason, field="system")
        options = write_colmap_options(seq, params, workdir / "pycolmap_options.json")
        argv = [sys.executable, "-u", "-m", "runners.pycolmap_child",
                *long_option_args({"input": input_dir, "out": workdir, "options": options})]
        ro = [input_dir] + ([params.vocab_tree_path.resolve()] if params.vocab_tree_path else [])
        return ExecRequest(argv=argv, workdir=workdir, ro_paths=ro)

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        return read_colmap_summary(workdir, collect_driver_output(Path(workdir)))
