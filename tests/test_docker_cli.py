"""`harness build` and `harness systems` from the command line (error paths need no engine)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from harness.images.build import default_tag
from runners.registry import SYSTEMS


def _harness(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli.main", *args], capture_output=True, text=True,
                          env={**os.environ, "COLUMNS": "200", **(env or {})}, timeout=120)  # fmt: skip


def test_build_errors_are_one_line(tmp_path: Path) -> None:
    r = _harness("build", "--system", "nosuch")
    assert r.returncode == 2 and "no image definition for system 'nosuch'" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "rpg_svo").mkdir()
    r = _harness("build", "--system", "svo", "--source", str(tmp_path))
    assert r.returncode == 2 and "no checkout of rpg_vikit found" in r.stderr
    r = _harness("build", "--system", "orbslam3", env={"DOCKER_HOST": f"unix://{tmp_path}/none.sock"})
    assert r.returncode == 2 and "does not answer" in r.stderr and ".ci/docker-engine.sh" in r.stderr


def test_systems_lists_every_system_without_an_engine(tmp_path: Path) -> None:
    r = _harness("systems", env={"DOCKER_HOST": f"unix://{tmp_path}/none.sock", "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    for name in SYSTEMS:
        assert name in r.stdout
    assert "no engine" in r.stdout and "no driver" in r.stdout
    assert default_tag("orbslam2").split("/")[-1] in r.stdout  # the table shows the tag without its repository
