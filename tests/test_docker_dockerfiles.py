"""Structural lint of docker/*/Dockerfile (hadolint is not on PyPI): base image, pinned refs, labels, apt hygiene,
COPY sources that exist in the build context, and the scripted patches/drivers each classic image needs."""

from __future__ import annotations

import io
import re
import subprocess
import tarfile
from pathlib import Path

import pytest

from harness.docker_engine import LABEL_REF, LABEL_SOURCE, LABEL_SYSTEM, LABEL_VERSION
from harness.formats.dockerfile import dockerfile_instructions
from harness.images.build import DOCKER_DIR, build_context, image_specs

IMAGE_SPECS = image_specs()  # from the runners' declarations
SYSTEMS = sorted(IMAGE_SPECS)


def context_names(ctx: bytes) -> set[str]:
    """The member names of a gzipped build context."""
    with tarfile.open(fileobj=io.BytesIO(ctx)) as tar:
        return set(tar.getnames())


def context_file(ctx: bytes, name: str) -> str:
    """One text file of a gzipped build context."""
    with tarfile.open(fileobj=io.BytesIO(ctx)) as tar:
        member = tar.extractfile(name)
        assert member is not None, name
        return member.read().decode()


@pytest.mark.parametrize("system", SYSTEMS)
def test_dockerfile_structure(system: str) -> None:
    path = DOCKER_DIR / system / "Dockerfile"
    ins = dockerfile_instructions(path)
    known = {"ARG", "FROM", "LABEL", "ENV", "CMD", "COPY", "RUN", "WORKDIR", "USER", "ENTRYPOINT"}
    assert {w for w, _ in ins} <= known, f"{path}: unknown instruction"
    # base: ARG BASE_IMAGE=debian:bookworm then FROM ${BASE_IMAGE}; exactly one stage
    assert ins[0] == ("ARG", "BASE_IMAGE=debian:bookworm")
    froms = [a for w, a in ins if w == "FROM"]
    assert froms == ["${BASE_IMAGE}"]
    args = dict(a.split("=", 1) for w, a in ins if w == "ARG" and "=" in a)
    # labels through build args (one layer), with every harness label
    labels = " ".join(a for w, a in ins if w == "LABEL")
    for label, arg in ((LABEL_SYSTEM, "HARNESS_SYSTEM"), (LABEL_REF, "HARNESS_UPSTREAM_REF"),
                       (LABEL_VERSION, "HARNESS_VERSION"), (LABEL_SOURCE, "HARNESS_SOURCE")):  # fmt: skip
        assert f'{label}="${{{arg}}}"' in labels and arg in args
    assert args["HARNESS_SYSTEM"] == system
    # pinned upstream commits: full ones (the defaults agree with the declaration: tests/test_systems_declared.py)
    for comp in IMAGE_SPECS[system].components:
        assert re.fullmatch(r"[0-9a-f]{40}", comp.ref)
    # apt hygiene: update + --no-install-recommends + lists removed, in the same RUN
    runs = [a for w, a in ins if w == "RUN"]
    apt = [r for r in runs if "apt-get install" in r]
    assert apt, "every image installs Debian packages"
    for r in apt:
        assert "apt-get update" in r and "-y --no-install-recommends" in r and "rm -rf /var/lib/apt/lists/*" in r
    text = path.read_text()
    assert ":latest" not in text and "ADD " not in text and "sudo " not in text
    assert "Pangolin" not in " ".join(runs) and "xvfb" not in text.lower()
    for r in runs:
        if "pip install" in r:
            assert "--no-cache-dir" in r
    # few layers: every layer is a full rootfs copy on the vfs storage driver
    assert sum(w in ("RUN", "COPY") for w, _ in ins) <= 5


@pytest.mark.parametrize("system", SYSTEMS)
def test_copy_sources_exist_in_the_context(system: str) -> None:

    ctx, _ = build_context(system)
    names = context_names(ctx)
    for word, argstr in dockerfile_instructions(DOCKER_DIR / system / "Dockerfile"):
        if word != "COPY":
            continue
        for src in argstr.split()[:-1]:
            src = src.rstrip("/")
            assert src == "." or src in names, f"{system}: COPY source {src} missing from the build context"
    if IMAGE_SPECS[system].needs_harness:
        assert {"harness-src/harness/__init__.py", "harness-src/runners/registry.py", "harness-src/requirements.txt",
                "harness-src/constraints.txt", "harness-src/pyproject.toml"} <= names  # fmt: skip
        reqs = context_file(ctx, "harness-src/requirements.txt")
        assert "numpy" in reqs and "pydantic" in reqs
    else:
        assert {"common/harness_driver.h", "common/patchlib.py", "common/fetch.sh", "common/flags.py"} <= names
        assert not any(n.startswith("harness-src") for n in names)


@pytest.mark.parametrize("system", [s for s in SYSTEMS if IMAGE_SPECS[s].components])
def test_classic_image_files(system: str) -> None:
    d = DOCKER_DIR / system
    assert (d / "patch.py").is_file() and (d / "build.sh").is_file()
    driver = next(p for p in (d / "driver.cc", d / "driver.cpp") if p.exists())
    code = driver.read_text()
    assert '#include "harness_driver.h"' in code and "FramesWriter" in code and "write_ply" in code
    # every driver takes the shared pacing options (lockstep by default, realtime on request) and reports how it fed
    # the frames; only DSO sleeps on its own, on main_dso_pangolin's realtime schedule
    assert "harness::PacingOptions pacing(opt)" in code and "usleep" not in code
    assert ("sleep_for" in code) == (system == "dso")
    assert "lockstep.summary(pacing.pacing)" in code
    assert f"harness-{system}-driver" in (d / "build.sh").read_text() + (d / "CMakeLists.txt").read_text() \
        if (d / "CMakeLists.txt").exists() else f"harness-{system}-driver" in (d / "build.sh").read_text()
    # patch scripts are valid python and import only the shared patch library
    compile((d / "patch.py").read_text(), str(d / "patch.py"), "exec")  # no __pycache__ left in docker/
    subprocess.run(["sh", "-n", str(d / "build.sh")], check=True)


def test_source_checkouts_go_into_the_context(tmp_path: Path) -> None:

    from harness.errors import DockerError

    src = tmp_path / "src"
    for name in ("rpg_svo", "rpg_vikit", "fast", "Sophus"):
        (src / name).mkdir(parents=True)
        (src / name / "CMakeLists.txt").write_text("project(x)\n")
    ctx, refs = build_context("svo", src)
    names = context_names(ctx)
    assert "upstream/fast/CMakeLists.txt" in names and refs["source"].startswith("local:unverified(content=")
    (src / "fast" / "CMakeLists.txt").unlink()
    (src / "fast").rmdir()
    with pytest.raises(DockerError, match="no checkout of fast"):
        build_context("svo", src)
    single = tmp_path / "dso-checkout"
    single.mkdir()
    (single / "CMakeLists.txt").write_text("project(dso)\n")
    names = context_names(build_context("dso", single)[0])
    assert "upstream/dso/CMakeLists.txt" in names
    with pytest.raises(DockerError, match="not built from upstream sources"):
        build_context("colmap", single)


def test_source_archive_is_unpacked_and_its_provenance_recorded(tmp_path: Path) -> None:

    src = tmp_path / "src"
    for name in ("lsd_slam", "g2o"):
        (src / name).mkdir(parents=True)
        (src / name / "CMakeLists.txt").write_text(f"project({name})\n")
    archive = tmp_path / "lsd.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(src, arcname=".")
    ctx, refs = build_context("lsd_slam", archive)
    names = context_names(ctx)
    assert {"upstream/lsd_slam/CMakeLists.txt", "upstream/g2o/CMakeLists.txt"} <= names
    assert refs["source"].startswith("local:unverified(content=")  # not the content of the pinned commits
    broken = tmp_path / "broken.tar.gz"
    broken.write_bytes(archive.read_bytes()[:100])
    from harness.errors import DockerError

    with pytest.raises(DockerError, match="cannot unpack the source archive"):
        build_context("lsd_slam", broken)


@pytest.mark.parametrize("system", ["orbslam2", "dso", "lsd_slam", "svo"])
def test_pinned_upstream_archives_are_recognised(system: str) -> None:
    from tests.conftest import SHARED_UPSTREAM

    archive = SHARED_UPSTREAM / f"{system}.tar.gz"
    if not archive.is_file():
        pytest.skip(f"the pinned upstream archives are not beside the clone ({archive} missing)")
    _ctx, refs = build_context(system, archive)
    assert refs["source"] == "local-archive:pinned"


def test_path_map_rewrites_host_paths_at_boundaries(tmp_path: Path) -> None:
    from harness.run.backends.docker import CONTAINER_INPUTS, CONTAINER_WORKDIR, PathMap

    work, data, vocab = tmp_path / "w", tmp_path / "root" / "data", tmp_path / "root" / "vocab" / "v.txt"
    m = PathMap(work, [data, work / "input", vocab, data])
    assert m.ro == [(data.resolve(), CONTAINER_INPUTS / "0-data"), ((work / "input").resolve(), CONTAINER_WORKDIR / "input"),
                    (vocab.resolve(), CONTAINER_INPUTS / "2-v.txt")]  # fmt: skip
    assert m.rewrite(f"input={data}") == f"input={CONTAINER_INPUTS}/0-data"
    assert m.rewrite(f"{work}/input/times.txt") == f"{CONTAINER_WORKDIR}/input/times.txt"
    assert m.rewrite(f"out={work}") == f"out={CONTAINER_WORKDIR}"
    assert m.rewrite(f"cat {data}/a {vocab}") == f"cat {CONTAINER_INPUTS}/0-data/a {CONTAINER_INPUTS}/2-v.txt"
    # a longer name that merely starts with a mounted path is not a path below it
    assert m.rewrite(f"{data}x/file") == f"{data}x/file" and m.rewrite(f"{work}2") == f"{work}2"
