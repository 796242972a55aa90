"""COLMAP through its command-line binary (e.g. Debian's ``colmap`` 3.8), when the binary exists."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel

from runners.base import (
    ExecOutcome,
    ExecRequest,
    Runner,
    SystemOutput,
    collect_driver_output,
    image_tag,
)
from runners.inputs import materialise_canonical
from runners.pycolmap import ColmapParams, colmap_camera, read_colmap_summary

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

COLMAP_ENV = "HARNESS_COLMAP"  # path of the colmap binary when it is not on PATH


def colmap_binary() -> str | None:
    """The colmap executable: ``$HARNESS_COLMAP`` or ``colmap`` on PATH, else None."""
    env = os.environ.get(COLMAP_ENV)
    if env:
        return env if Path(env).is_file() else None
    return shutil.which("colmap")


class ColmapRunner(Runner):
    """COLMAP CLI: feature_extractor, sequential_matcher, mapper (CPU)."""

    name: ClassVar[str] = "colmap"
    Params: ClassVar[type[BaseModel]] = ColmapParams
    backends: ClassVar[tuple[str, ...]] = ("local", "docker")
    docker_image: ClassVar[str | None] = image_tag("colmap")
    description: ClassVar[str] = "COLMAP incremental SfM through the colmap CLI (CPU)"

    def version(self) -> str:
        binary = colmap_binary()
        if binary is None:
            return "colmap-missing"
        try:
            out = subprocess.run([binary, "help"], capture_output=True, text=True, timeout=30).stdout
        except (OSError, subprocess.TimeoutExpired):
            return "colmap-unknown"
        for line in out.splitlines():
            if line.startswith("COLMAP"):
                return "colmap-" + line.split()[1] if len(line.split()) > 1 else "colmap-unknown"
        return "colmap-unknown"

    def unavailable_reason(self, backend: str = "local") -> str | None:
        reason = super().unavailable_reason(backend)
        if reason or backend == "docker":
            return reason
        if colmap_binary() is None:
            return f"the colmap binary is not on PATH (apt-get install colmap, or set ${COLMAP_ENV})"
        return None

    def prepare(self, seq: Sequence, params: BaseModel, workdir: Path) -> ExecRequest:
        assert isinstance(params, ColmapParams)
        workdir = Path(workdir).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        input_dir = materialise_canonical(seq, workdir)
        model, cam_params = colmap_camera(seq)
        options = params.model_dump(mode="json") | {"camera_model": model, "camera_params": cam_params}
        (workdir / "colmap_options.json").write_text(json.dumps(options, indent=2) + "\n")
        argv = [
            sys.executable, "-u", "-m", "runners.colmap_child", "--colmap", colmap_binary() or "colmap",
            "--input", str(input_dir), "--out", str(workdir), "--options", str(workdir / "colmap_options.json"),
        ]  # fmt: skip
        # Debian's colmap links Qt: run it without a display
        return ExecRequest(argv=argv, workdir=workdir, ro_paths=[input_dir], env={"QT_QPA_PLATFORM": "offscreen"})

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        return read_colmap_summary(workdir, collect_driver_output(Path(workdir)))
