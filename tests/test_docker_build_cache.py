"""The build cache is keyed on the sources' content: the pinned archive at any path and its extracted tree give one
build context (entries, modes, content) and one set of build args, so a rebuild from any of them is a no-op; the
engine itself reuses every layer for a tree that differs only in modes and times, and rebuilds for changed content.
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import subprocess
import tarfile
import time
from pathlib import Path

import pytest

from harness.images.build import (
    PINNED_SOURCE,
    Component,
    ImageSpec,
    _add_bytes,
    _add_dir,
    _add_tree,
    _build_args,
    _stream_build,
    build_context,
    image_spec,
    source_digest,
    source_provenance,
)


def cache_key(ctx: bytes) -> list[tuple]:
    """What the engine's cache sees of a gzipped context: every entry's name, type, mode, owner, size, link and
    content digest (not its time, which the cache ignores)."""
    rows = []
    with tarfile.open(fileobj=io.BytesIO(ctx)) as tar:
        for m in tar.getmembers():
            data = tar.extractfile(m) if m.isreg() else None
            digest = hashlib.sha256(data.read()).hexdigest() if data is not None else ""
            rows.append((m.name, m.type, m.mode, m.uid, m.gid, m.uname, m.gname, m.size, m.linkname, digest))
    return sorted(rows)


def extract_as_root_would(archive: Path, dest: Path) -> Path:
    """``tar -xp``: the archive's own modes kept (0664 files of the shipped archives), as root's tar does."""
    dest.mkdir(parents=True)
    subprocess.run(["tar", "-xpzf", str(archive), "-C", str(dest)], check=True)
    return dest


@pytest.mark.parametrize("system", ["svo", "dso"])
def test_pinned_archive_anywhere_and_its_tree_give_one_cache_key(system: str, tmp_path: Path) -> None:
    from tests.conftest import SHARED_UPSTREAM

    archive = SHARED_UPSTREAM / f"{system}.tar.gz"
    if not archive.is_file():
        pytest.skip(f"the pinned upstream archives are not beside the clone ({archive} missing)")
    copy = tmp_path / "elsewhere" / "sources.tar.gz"
    copy.parent.mkdir()
    shutil.copyfile(archive, copy)
    # the extracted tree inside some other git repository: its HEAD is not the sources' commit
    subprocess.run(["git", "init", "-q", str(tmp_path / "repo")], check=True)
    tree = extract_as_root_would(archive, tmp_path / "repo" / "src")
    modes = {p.stat().st_mode & 0o777 for p in tree.rglob("*") if p.is_file()}
    assert 0o664 in modes  # the tree really differs from an unpack here (0644) in its modes

    keys, args = [], []
    for source in (archive, copy, tree):
        ctx, refs = build_context(system, source)
        assert refs["source"] == PINNED_SOURCE, source
        keys.append(cache_key(ctx))
        args.append(_build_args(system, image_spec(system), refs["source"], None))
    assert keys[0] == keys[1] == keys[2]
    assert args[0] == args[1] == args[2]


def _svo_tree(root: Path, text: str) -> Path:
    for name in ("rpg_svo", "rpg_vikit", "fast", "Sophus"):
        (root / name).mkdir(parents=True)
        (root / name / "CMakeLists.txt").write_text(f"project({name}) # {text}\n")
    return root


def test_unknown_sources_are_labelled_by_their_content(tmp_path: Path) -> None:
    tree = _svo_tree(tmp_path / "tree", "v1")
    archive = tmp_path / "a" / "svo.tar.gz"
    archive.parent.mkdir()
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(tree, arcname=".")
    (tree / "fast" / "CMakeLists.txt").chmod(0o664)
    label = build_context("svo", tree)[1]["source"]
    assert label.startswith("local:unverified(content=")
    assert build_context("svo", archive)[1]["source"] == label
    changed = _svo_tree(tmp_path / "changed", "v2")
    assert build_context("svo", changed)[1]["source"] not in (label, PINNED_SOURCE)


def test_a_checkout_is_labelled_by_its_own_git_head(tmp_path: Path) -> None:
    src = tmp_path / "src"
    for comp in image_spec("dso").components:
        checkout = src / comp.name
        checkout.mkdir(parents=True)
        (checkout / "CMakeLists.txt").write_text("project(dso)\n")
        env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
               "GIT_COMMITTER_EMAIL": "t@t"}  # fmt: skip
        subprocess.run(["git", "init", "-q", str(checkout)], check=True)
        subprocess.run(["git", "-C", str(checkout), "add", "."], check=True)
        subprocess.run(["git", "-C", str(checkout), "commit", "-qm", "x"], check=True, env=env)
    label = build_context("dso", src)[1]["source"]
    assert label.startswith("local-git:differs(dso@"), label


TINY_DOCKERFILE = b"""FROM debian:bookworm
ARG HARNESS_SOURCE=git
COPY upstream/ /src/
RUN ls -lR /src > /listing && echo "${HARNESS_SOURCE}" > /source
"""
TINY_SPEC = ImageSpec("tiny", (Component("comp", "file:///nowhere", "0" * 40, "COMP"),))


def _tiny_build(tree: Path, tag: str) -> tuple[str | None, int, float]:
    """Build a one-step image from ``tree`` the way build_image makes a context; (image id, cached steps, s)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        _add_bytes(tar, "Dockerfile", TINY_DOCKERFILE)
        _add_dir(tar, "upstream")
        _add_tree(tar, tree, "upstream/comp")
    ctx = buf.getvalue()
    args = {"HARNESS_SOURCE": source_provenance(TINY_SPEC, {"comp": tree}, source_digest(ctx))}
    lines: list[str] = []
    start = time.monotonic()
    image_id = _stream_build("tiny", tag, ctx, args, False, lines.append)
    return image_id, sum("Using cache" in line for line in lines), time.monotonic() - start


@pytest.mark.docker
def test_the_engine_reuses_every_layer_for_the_same_content(docker_engine, tmp_path: Path) -> None:
    tree = tmp_path / "comp"
    (tree / "src").mkdir(parents=True)
    (tree / "src" / "main.cpp").write_bytes(os.urandom(64).hex().encode())  # new content: a first build
    (tree / "build.sh").write_text("#!/bin/sh\n")
    (tree / "build.sh").chmod(0o755)
    same = tmp_path / "copy" / "comp"
    shutil.copytree(tree, same)
    for path in [same, *same.rglob("*")]:  # as root's tar leaves the shipped archives: group-writable, new times
        path.chmod(0o775 if path.is_dir() or os.access(path, os.X_OK) else 0o664)
        os.utime(path, (1e9, 1e9))
    changed = tmp_path / "changed" / "comp"
    shutil.copytree(tree, changed)
    (changed / "src" / "main.cpp").write_text("changed\n")
    tags = [f"forest-slam-test/cache-{name}:{os.getpid()}" for name in ("first", "same", "changed")]
    try:
        first, _, _ = _tiny_build(tree, tags[0])
        again, cached, seconds = _tiny_build(same, tags[1])
        assert cached == 3 and again == first, (cached, again, first)  # ARG, COPY and RUN from the cache
        other, cached, _ = _tiny_build(changed, tags[2])
        assert cached == 1 and other != first  # the ARG only: new sources, new label, the steps run again
        assert seconds < 30
    finally:
        for tag in tags:
            try:
                docker_engine.images.remove(tag)
            except Exception:
                pass
