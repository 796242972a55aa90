"""What is derived from the systems' declarations instead of written again: CI's list of images (``.ci/run`` reads
``harness systems --images``), the README's systems table (``harness systems --markdown``) and the Dockerfiles'
pinned ``ARG`` defaults (checked against the declarations)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.images.build import ImageSpec, image_specs
from harness.images.plan import build_plan, pin_mismatches
from harness.run.declaration import Component
from harness.run.system_table import systems_markdown
from harness.run.systems import shipped_system_names
from tests._systems_fixtures import ROOT, ci_image_step, readme_systems_table, run_ci_image_step

SPECS = image_specs()


def test_the_readme_systems_table_is_the_generated_one() -> None:
    table = readme_systems_table()
    assert table == systems_markdown()
    rows = [line.split(" | ")[0].strip("| `") for line in table.splitlines()[2:]]
    assert rows == shipped_system_names()  # one row per shipped system, in registry order
    assert "| `lsd_slam` | docker, local |" in table and "lsd_slam d1e6f0e + g2o 21b7ce4 |" in table


@pytest.mark.parametrize("system", sorted(SPECS))
def test_every_dockerfile_pin_is_the_declared_one(system: str) -> None:
    assert pin_mismatches(SPECS[system]) == []


def test_a_pin_that_drifted_is_named(tmp_path: Path) -> None:
    (tmp_path / "Dockerfile").write_text(
        "ARG BASE_IMAGE=debian:bookworm\nFROM ${BASE_IMAGE}\n# ARG LIB_URL=commented out\n"
        "ARG LIB_REF=0000000000000000000000000000000000000000 \\\n    HARNESS_SYSTEM=mine\nARG TOOL_VERSION=2\n"
    )
    comp = Component("lib", "https://example.org/lib.git", "1" * 40, "LIB")
    spec = ImageSpec("mine", (comp,), build_args={"TOOL_VERSION": "3"}, folder=tmp_path)
    found = pin_mismatches(spec)
    assert len(found) == 3 and all(line.startswith(f"{tmp_path / 'Dockerfile'}: ARG ") for line in found)
    assert "ARG LIB_URL missing, the declaration pins https://example.org/lib.git" in found[0]
    assert "ARG LIB_REF=0000000000000000000000000000000000000000, the declaration pins " + "1" * 40 in found[1]
    assert found[2].endswith("ARG TOOL_VERSION=2, the declaration pins 3")
    # without defaults the Dockerfile takes every pin from the build args: nothing to disagree with
    (tmp_path / "Dockerfile").write_text("FROM debian:bookworm\nARG LIB_URL\nARG LIB_REF\nARG HARNESS_SYSTEM=mine\n")
    assert pin_mismatches(spec) == []


def test_ci_builds_every_declared_image_from_its_archive(tmp_path: Path) -> None:
    plan = build_plan()
    assert [b.system for b in plan] == ["orbslam2", "dso", "lsd_slam", "svo", "orbslam3", "colmap"]
    proc, builds = run_ci_image_step(tmp_path, [b.source_archive for b in plan if b.source_archive])
    assert proc.returncode == 0, proc.stderr
    upstream = tmp_path / "upstream"
    assert builds == [f"build --system {b.system} --quiet"
                      + (f" --source {upstream}/{b.source_archive}" if b.source_archive else "") for b in plan]
    assert re.findall(r"built (\w+) in \d+ s", proc.stdout) == [b.system for b in plan]
    # and recorded for .ci/timing.py, in the file the step was given (CI_TIMES), not in CI's own
    assert re.findall(r"built (\w+) in \d+ s", (tmp_path / "times.log").read_text()) == [b.system for b in plan]
    # the step names no system (the apt line before it installs Debian's colmap package): its list is the
    # declarations'
    assert not [name for name in SPECS if re.search(rf"\b{name}\b", ci_image_step())]


def test_ci_stops_on_a_missing_archive(tmp_path: Path) -> None:
    proc, builds = run_ci_image_step(tmp_path, ["orbslam2.tar.gz"])
    assert proc.returncode == 1 and builds == ["build --system orbslam2 --quiet --source "
                                               f"{tmp_path / 'upstream' / 'orbslam2.tar.gz'}"]  # fmt: skip
    assert f"missing {tmp_path / 'upstream' / 'dso.tar.gz'} (pinned sources)" in proc.stderr


def test_the_image_table_quotes_the_declared_commits() -> None:
    """docs/docker.md's image table (measured build times and sizes, so written by hand) quotes each image's pinned
    commits: every component's abbreviated commit stands in its row, and every commit-like word there is one."""
    rows = {m[1]: m[2] for m in re.finditer(r"^\| `(\w+)` \| ([^|]+) \|", (ROOT / "docs" / "docker.md").read_text(),
                                            re.M)}  # fmt: skip
    assert set(SPECS) <= set(rows)
    for system, spec in SPECS.items():
        refs = [c.ref for c in spec.components]
        assert all(ref[:7] in rows[system] for ref in refs), (system, rows[system])
        quoted = [w for w in re.findall(r"\b[0-9a-f]{7,40}\b", rows[system]) if re.search("[a-f]", w)]
        assert all(any(ref.startswith(w) for ref in refs) for w in quoted), (system, quoted)
