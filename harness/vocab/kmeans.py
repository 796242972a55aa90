"""Hierarchical k-means on binary descriptors (pure numpy): the vocabulary tree of DBoW2 (Galvez-Lopez & Tardos,
"Bags of Binary Words for Fast Place Recognition in Image Sequences", T-RO 2012, Sec. III).

Descriptors are (N, 32) uint8 (256-bit ORB). Distances are Hamming; a cluster centre is the bitwise majority of its
members (bit set when at least half of the members have it, DBoW2's ``FORB::meanValue``); seeding is k-means++
(Arthur & Vassilvitskii 2007) with probability proportional to the squared distance. Hamming distances are computed
on unpacked bits as ``|a| + |c| - 2 a.c`` with one float32 matrix product per node, exact for 256 bits.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from harness.progress import ProgressFn, report

BITS = 256


@dataclass(frozen=True)
class VocabTree:
    """A vocabulary tree in breadth-first order. Node 0 is the root (no descriptor).

    ``parent`` (M,) int, -1 for the root; ``descriptor`` (M, 32) uint8; ``is_leaf`` (M,) bool; ``weight`` (M,)
    float64 idf on leaves, 0 on inner nodes; ``k`` branching factor; ``levels`` depth limit L.
    """

    k: int
    levels: int
    parent: np.ndarray
    descriptor: np.ndarray
    is_leaf: np.ndarray
    weight: np.ndarray

    @property
    def n_words(self) -> int:
        return int(self.is_leaf.sum())


def unpack(descriptors: np.ndarray) -> np.ndarray:
    """(N, 32) uint8 -> (N, 256) float32 bits (0/1)."""
    return np.unpackbits(np.ascontiguousarray(descriptors, dtype=np.uint8), axis=1).astype(np.float32)


def hamming_to(bits: np.ndarray, centres_bits: np.ndarray) -> np.ndarray:
    """(N, K) Hamming distances between rows of ``bits`` (N,256) and ``centres_bits`` (K,256), as float32."""
    d = bits.sum(axis=1, keepdims=True) + centres_bits.sum(axis=1)[None, :] - 2.0 * (bits @ centres_bits.T)
    return np.maximum(d, 0.0)


def majority(bits: np.ndarray) -> np.ndarray:
    """Bitwise majority of (n, 256) bits: bit set when at least ceil(n/2) members have it."""
    n = len(bits)
    return (bits.sum(axis=0) >= (n // 2 + n % 2)).astype(np.float32)


def kmeanspp_seeds(bits: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Greedy k-means++ seeding: indices of up to ``k`` distinct rows. Each step samples ``2 + ln k`` candidates with
    probability proportional to the squared distance to the nearest chosen seed and keeps the one that lowers the
    total potential most (the local-trials variant of Arthur & Vassilvitskii, as in scikit-learn)."""
    n = len(bits)
    trials = 2 + int(np.log(k))
    first = int(rng.integers(n))
    chosen = [first]
    d2 = hamming_to(bits, bits[first : first + 1])[:, 0].astype(np.float64) ** 2
    for _ in range(1, k):
        total = d2.sum()
        if total <= 0:  # every remaining row equals a chosen one
            break
        cand = np.searchsorted(np.cumsum(d2), rng.random(trials) * total, side="right").clip(0, n - 1)
        cand_d2 = hamming_to(bits, bits[cand]).astype(np.float64) ** 2  # (n, trials)
        pots = np.minimum(d2[:, None], cand_d2).sum(axis=0)
        best = int(np.argmin(pots))
        chosen.append(int(cand[best]))
        d2 = np.minimum(d2, cand_d2[:, best])
    return np.asarray(chosen)


def kmeans_binary(
    bits: np.ndarray, k: int, rng: np.random.Generator, max_iter: int = 15, fit_max: int = 4000
) -> tuple[np.ndarray, np.ndarray]:
    """Cluster (n, 256) bits into at most ``k`` clusters; returns (centres (c,256) bits, labels (n,)).

    With n <= k every descriptor is its own cluster (as DBoW2 does). Iterates until the assignment is stable or
    ``max_iter``; the returned labels are the nearest final centre of each row (so descending the tree by nearest
    child reproduces the partition). Empty clusters are dropped. Nodes with more than ``fit_max`` rows fit their
    centres on a random subset of that size (the top levels, where a subset already pins the majority bits), then
    assign every row."""
    n = len(bits)
    if n <= k:
        return bits.copy(), np.arange(n)
    fit = bits if n <= fit_max else bits[rng.choice(n, fit_max, replace=False)]
    centres = fit[kmeanspp_seeds(fit, k, rng)]
    labels = np.full(len(fit), -1)
    for _ in range(max_iter):
        new = np.argmin(hamming_to(fit, centres), axis=1)
        if np.array_equal(new, labels):
            break
        labels = new
        for c in range(len(centres)):
            members = fit[labels == c]
            if len(members):
                centres[c] = majority(members)
    labels = np.argmin(hamming_to(bits, centres), axis=1)
    used = np.unique(labels)
    remap = np.full(len(centres), -1)
    remap[used] = np.arange(len(used))
    return centres[used], remap[labels]


def build_tree(
    descriptors: np.ndarray,
    image_ids: np.ndarray,
    k: int = 10,
    levels: int = 5,
    seed: int = 0,
    progress: ProgressFn | None = None,
) -> VocabTree:
    """Build the tree from (N, 32) uint8 descriptors; ``image_ids`` (N,) says which training image each came
    from, for the idf weights ``log(n_images / n_images_containing_word)`` (DBoW2 TF-IDF). ``progress``
    receives the descriptors placed in leaves (task 'vocabulary: clustering')."""
    rng = np.random.default_rng(seed)
    bits_all = unpack(descriptors)
    parents: list[int] = [-1]
    centres: list[np.ndarray] = [np.zeros(BITS, np.float32)]
    leaf: list[bool] = [False]
    word_of = np.full(len(bits_all), -1)
    queue: deque[tuple[int, np.ndarray, int]] = deque([(0, np.arange(len(bits_all)), 0)])
    placed = 0
    while queue:  # breadth first: node ids in creation order are parents-before-children
        node, members, depth = queue.popleft()
        cent, labels = kmeans_binary(bits_all[members], k, rng)
        for c in range(len(cent)):
            child_members = members[labels == c]
            child = len(parents)
            parents.append(node)
            centres.append(cent[c])
            is_leaf = depth + 1 >= levels or len(child_members) <= 1
            leaf.append(is_leaf)
            if is_leaf:
                word_of[child_members] = child
                placed += len(child_members)
                report(progress, "vocabulary: clustering", placed, len(bits_all))
            else:
                queue.append((child, child_members, depth + 1))
    parent = np.asarray(parents)
    is_leaf_arr = np.asarray(leaf)
    weight = np.zeros(len(parent))
    n_images = len(np.unique(image_ids))
    pairs = np.unique(np.stack([word_of, image_ids], axis=1), axis=0)
    words, n_containing = np.unique(pairs[:, 0], return_counts=True)
    weight[words] = np.log(n_images / n_containing)
    desc = np.packbits(np.stack(centres).astype(np.uint8), axis=1)
    return VocabTree(k, levels, parent, desc, is_leaf_arr, weight)


def transform(tree: VocabTree, descriptors: np.ndarray) -> np.ndarray:
    """Word (node id) of each descriptor by greedy descent to the nearest child at each level, as DBoW2 does."""
    children: dict[int, list[int]] = {}
    for node, par in enumerate(tree.parent[1:], 1):
        children.setdefault(int(par), []).append(node)
    bits = unpack(descriptors)
    centre_bits = unpack(tree.descriptor)
    out = np.empty(len(bits), dtype=np.int64)
    for i, b in enumerate(bits):
        node = 0
        while not tree.is_leaf[node] and node in children:
            kids = children[node]
            node = kids[int(np.argmin(hamming_to(b[None, :], centre_bits[kids])[0]))]
        out[i] = node
    return out
