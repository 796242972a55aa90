"""Running the image step of ``.ci/run`` as it is, with ``harness build`` recorded instead of run: the step's lines
(from its ``== images`` banner to ``harness systems``) in a folder whose ``.venv/bin/harness`` is this harness's
real CLI for every command but ``build``, which appends its arguments to a log."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHIM = """#!/bin/sh
if [ "$1" = build ]; then echo "$@" >> "$BUILD_LOG"; exit 0; fi
exec "{python}" -m harness.cli.main "$@"
"""


def ci_image_step() -> str:
    """The image step of ``.ci/run``: its lines from the ``== images`` banner up to ``harness systems``."""
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('echo "== images'))
    end = next(i for i in range(start, len(lines)) if lines[i].startswith(".venv/bin/harness systems"))
    return "\n".join(lines[start:end]) + "\n"


def run_ci_image_step(tmp_path: Path, archives: list[str], pythonpath: list[Path] | None = None
                      ) -> tuple[subprocess.CompletedProcess[str], list[str]]:
    """Run :func:`ci_image_step` under ``bash -euo pipefail`` with ``archives`` (file names) present in its upstream
    folder and ``pythonpath`` (then this repository) on the CLI's path; the finished process and the recorded
    ``harness build`` argument lines."""
    work, upstream = tmp_path / "ci", tmp_path / "upstream"
    (work / ".venv" / "bin").mkdir(parents=True)
    upstream.mkdir()
    for name in archives:
        (upstream / name).write_bytes(b"")
    shim = work / ".venv" / "bin" / "harness"
    shim.write_text(SHIM.format(python=sys.executable))
    shim.chmod(0o755)
    log = tmp_path / "builds.log"
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    # CI_TIMES: where the step records its build times (.ci/run's own file is the CI run's, never the test's)
    env.update(BUILD_LOG=str(log), HARNESS_UPSTREAM_DIR=str(upstream), CI_TIMES=str(tmp_path / "times.log"),
               PYTHONPATH=os.pathsep.join(str(p) for p in [*(pythonpath or []), ROOT]))  # fmt: skip
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", ci_image_step()], cwd=work, env=env,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    return proc, log.read_text().splitlines() if log.is_file() else []


def readme_systems_table() -> str:
    """The README's copy of the systems table (between ``<!-- systems (harness systems --markdown) -->`` and
    ``<!-- /systems -->``)."""
    text = (ROOT / "README.md").read_text()
    opening, closing = "<!-- systems (harness systems --markdown) -->\n", "<!-- /systems -->"
    assert text.count(opening) == 1 and text.count(closing) == 1, "the README holds one systems table"
    return text.split(opening)[1].split(closing)[0]
