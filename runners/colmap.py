"""COLMAP through its command-line binary (e.g. Debian's ``colmap`` 3.8), when the binary exists."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from pydantic import BaseModel

from harness.formats.driver_args import long_option_args
from harness.run.contract import ExecOutcome, ExecRequest, Runner, SystemOutput, collect_driver_output
from harness.run.declaration import Image, SystemDeclaration
from runners.pycolmap import CAPABILITIES, ColmapParams, read_colmap_summary, write_colmap_options

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

COLMAP_ENV = "HARNESS_COLMAP"  # path of the colmap binary when it is not on PATH


def colmap_binary() -> str | None:
    """The colmap executable: ``$HARNESS_COLMAP`` or ``colmap`` on PATH, else None."""
    env = os.environ.get(COLMAP_ENV)
    if env:
        return env if Path(env).is_file() else None
    return shutil.which("colmap")


class ColmapRunner(Runner[ColmapParams]):
    """COLMAP CLI: feature_extractor, sequential_matcher, mapper (CPU)."""

    name: ClassVar[str] = "colmap"
    Params: ClassVar[type[BaseModel]] = ColmapParams
    backends: ClassVar[tuple[str, ...]] = ("local", "docker")
    description: ClassVar[str] = "COLMAP incremental SfM through the colmap CLI (CPU)"
    declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
        image=Image(needs_harness=True, build_args={"COLMAP": "debian-bookworm-3.8"}), capabilities=CAPABILITIES
    )

    def local_version(self) -> str:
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

    def build_request(self, seq: Sequence, params: ColmapParams, workdir: Path, input_dir: Path) -> ExecRequest:
        options = write_colmap_options(seq, params, workdir / "colmap_options.json")
        argv = [sys.executable, "-u", "-m", "runners.colmap_child", *long_option_args(
            {"colmap": colmap_binary() or "colmap", "input": input_dir, "out": workdir, "options": options})]
        # Debian's colmap links Qt: run it without a display
        return ExecRequest(argv=argv, workdir=workdir, ro_paths=[input_dir], env={"QT_QPA_PLATFORM": "offscreen"})

    def collect(self, workdir: Path, outcome: ExecOutcome) -> SystemOutput:
        return read_colmap_summary(workdir, collect_driver_output(Path(workdir)))
