"""The DBoW2 text vocabulary: k-means on binary descriptors, the file format ORB-SLAM loads, and the checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.errors import ConfigError, RunnerError
from harness.vocab import (
    build_vocabulary,
    check_vocabulary,
    read_vocabulary,
    vocabulary_info,
)
from harness.vocab.kmeans import (
    build_tree,
    hamming_to,
    kmeans_binary,
    majority,
    transform,
    unpack,
)


def test_hamming_and_majority_match_definitions() -> None:
    rng = np.random.default_rng(1)
    a = rng.integers(0, 256, (50, 32), dtype=np.uint8)
    b = rng.integers(0, 256, (7, 32), dtype=np.uint8)
    expected = np.array([[int(np.unpackbits(x ^ y).sum()) for y in b] for x in a])
    assert np.array_equal(hamming_to(unpack(a), unpack(b)), expected)
    bits = unpack(a[:3])  # bit set when at least 2 of 3 members have it
    assert np.array_equal(majority(bits), (bits.sum(axis=0) >= 2).astype(np.float32))
    assert np.array_equal(majority(unpack(a[:2])), (unpack(a[:2]).sum(axis=0) >= 1).astype(np.float32))


def test_kmeans_separates_clusters_and_labels_are_nearest() -> None:
    rng = np.random.default_rng(2)
    centres = rng.integers(0, 256, (4, 32), dtype=np.uint8)
    flips = rng.random((400, 256)) < 0.05  # 5 % bit noise around 4 random centres
    members = np.repeat(np.arange(4), 100)
    data = np.packbits(np.unpackbits(centres[members], axis=1) ^ flips, axis=1)
    cent, labels = kmeans_binary(unpack(data), 4, np.random.default_rng(0))
    assert len(cent) == 4
    for c in range(4):  # each true cluster maps to exactly one found cluster
        assert len(np.unique(labels[members == c])) == 1
    assert np.array_equal(labels, np.argmin(hamming_to(unpack(data), cent), axis=1))


def test_tree_transform_reaches_the_leaf_of_training_descriptors() -> None:
    rng = np.random.default_rng(3)
    desc = rng.integers(0, 256, (3000, 32), dtype=np.uint8)
    tree = build_tree(desc, np.repeat(np.arange(30), 100), k=5, levels=5)
    assert np.all(tree.parent[1:] < np.arange(1, len(tree.parent)))  # breadth first: parents come first
    words = transform(tree, desc[:200])
    assert tree.is_leaf[words].all()
    assert (tree.weight[tree.is_leaf] >= 0).all() and (tree.weight[~tree.is_leaf] == 0).all()


def test_build_writes_dbow2_text(tmp_path: Path, shared_dir: Path) -> None:
    frames = shared_dir / "data" / "euroc_v101_micro"
    out = build_vocabulary([frames], k=10, levels=5, out=tmp_path / "voc.txt", max_images=20, n_features=500)
    text = out.path.read_text()
    assert text.startswith("10 5 0 0\n") and not text.endswith("\n")  # no trailing newline: no empty node
    lines = text.split("\n")
    assert len(lines) - 1 == out.n_nodes and out.n_images == 20 and out.n_descriptors <= 20 * 500
    for line in lines[1:50]:
        fields = line.split()
        assert len(fields) == 35 and all(0 <= int(v) <= 255 for v in fields[2:34])
    tree = read_vocabulary(out.path)
    assert tree.n_words == out.n_words and (tree.weight[tree.is_leaf] > 0).mean() > 0.5
    assert check_vocabulary(out.path) == (10, 5)
    assert vocabulary_info(out.path)["sha256"] == out.sha256


def test_shallow_or_bad_vocabularies_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="at least 5"):
        build_vocabulary([tmp_path], levels=4, out=tmp_path / "v.txt")
    shallow = tmp_path / "shallow.txt"
    shallow.write_text("10 4 0 0\n0 1 " + " ".join(["0"] * 32) + " 1")
    with pytest.raises(RunnerError, match="L >= 5"):
        check_vocabulary(shallow)
    junk = tmp_path / "junk.txt"
    junk.write_text("hello world\n")
    with pytest.raises(RunnerError, match="DBoW2"):
        check_vocabulary(junk)
    with pytest.raises(RunnerError, match="not found"):
        check_vocabulary(tmp_path / "absent.txt")
