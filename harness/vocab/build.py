"""Build, write, read and check DBoW2 text vocabularies (the format ORB-SLAM2/3 load as ORBvoc.txt).

Text format: first line ``k L scoring weighting`` (``10 5 0 0``: L1-norm scoring, TF-IDF weighting), then one line
per node in breadth-first order (parent before children): ``parent_id is_leaf d0 ... d31 weight``, the 32
descriptor bytes as integers, the idf weight on leaves and 0 on inner nodes. No trailing newline (the loader's
eof loop would add an empty node).
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from harness.errors import ConfigError, RunnerError
from harness.filelock import temporary_prefix
from harness.progress import ProgressFn, report
from harness.vocab.kmeans import VocabTree, build_tree

log = logging.getLogger(__name__)

MIN_LEVELS = 5  # ORB-SLAM computes BoW feature vectors 4 levels above the leaves; L=4 loses track
MAX_LEVELS = 10  # DBoW2's text header (read_header) takes no deeper tree
MAX_FEATURES = 100_000  # ORB features per image: OpenCV's nfeatures is a C int; no image holds more corners
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class VocabularyBuild:
    """What :func:`build_vocabulary` made: the file, its sha256, and the training set size."""

    path: Path
    sha256: str
    k: int
    levels: int
    n_words: int
    n_nodes: int
    n_images: int
    n_descriptors: int


def _iter_image_files(source: Path) -> Iterator[Path]:
    if source.is_file():
        yield source
    elif (source / "images").is_dir():
        yield from sorted(p for p in (source / "images").iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    else:
        yield from sorted(p for p in source.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)


def _source_images(sources: Iterable[str | Path], max_images: int) -> Iterator[np.ndarray]:
    """Grey images from image files, image directories, canonical dirs, or dataset catalog names, sub-sampled
    evenly to at most ``max_images``."""
    files: list[Path] = []
    names: list[str] = []
    for src in sources:
        path = Path(src).expanduser()
        if path.exists():
            found = list(_iter_image_files(path))
            if not found:
                raise ConfigError("no images found", file=path, expected=f"image files ({', '.join(IMAGE_SUFFIXES)})")
            files += found
        else:
            names.append(str(src))
    for name in names:  # a catalog name or a dataset layout the readers recognise
        from harness.catalog.named import open_sequence

        seq = open_sequence(name)
        n = len(seq)
        step = max(1, n // max(1, max_images // max(1, len(names))))
        for frame in seq.grey().skip(0)._select(seq.source_indices[::step]):
            yield frame.image
    if files:
        idx = np.unique(np.linspace(0, len(files) - 1, min(max_images, len(files))).round().astype(int))
        for i in idx:
            img = cv2.imread(str(files[i]), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ConfigError("image cannot be read or decoded", file=files[i])
            yield img


def orb_descriptors(
    images: Iterable[np.ndarray], n_features: int = 1000, scale_factor: float = 1.2, n_levels: int = 8
) -> tuple[np.ndarray, np.ndarray, int]:
    """ORB descriptors of every image: ((N,32) uint8, (N,) image id, number of images)."""
    orb = cv2.ORB.create(nfeatures=n_features, scaleFactor=scale_factor, nlevels=n_levels)
    chunks, ids = [], []
    n_images = 0
    for img in images:
        _, desc = orb.detectAndCompute(img, None)
        if desc is not None and len(desc):
            chunks.append(desc)
            ids.append(np.full(len(desc), n_images))
        n_images += 1
    if not chunks:
        raise ConfigError("no ORB features found in the training images", field="images")
    return np.concatenate(chunks), np.concatenate(ids), n_images


def write_vocabulary(tree: VocabTree, out: Path, progress: ProgressFn | None = None) -> Path:
    """Write ``tree`` in DBoW2 text format atomically (a temporary sibling, then rename); ``progress`` receives the
    nodes written (task 'vocabulary: writing')."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n_nodes = len(tree.parent) - 1
    tmp = out.parent / f"{temporary_prefix(out)}{os.getpid()}"
    try:
        with open(tmp, "w") as fh:
            fh.write(f"{tree.k} {tree.levels} 0 0")  # each node on a line of its own, no trailing newline
            for node in range(1, n_nodes + 1):
                w = tree.weight[node]
                desc = " ".join(map(str, tree.descriptor[node].tolist()))
                fh.write(f"\n{tree.parent[node]} {int(tree.is_leaf[node])} {desc} {f'{w:.6g}' if w else '0'}")
                if node % _WRITE_REPORT_EVERY == 0 or node == n_nodes:
                    report(progress, "vocabulary: writing", node, n_nodes)
        tmp.replace(out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


#: Nodes written between two progress events of :func:`write_vocabulary`.
_WRITE_REPORT_EVERY = 1000


def read_vocabulary(path: Path) -> VocabTree:
    """Read a DBoW2 text vocabulary (for checks and tests; ORB-SLAM loads the file itself)."""
    path = Path(path)
    k, levels = read_header(path)
    parents, leaf, desc, weight = [-1], [False], [[0] * 32], [0.0]
    with open(path) as fh:
        fh.readline()
        for lineno, line in enumerate(fh, 2):
            parts = line.split()
            if len(parts) != 35:
                raise RunnerError(f"line {lineno}: {len(parts)} fields", file=path,
                                  expected="35: parent leaf d0..d31 w")
            parents.append(int(parts[0]))
            leaf.append(parts[1] != "0")
            desc.append([int(v) for v in parts[2:34]])
            weight.append(float(parts[34]))
    return VocabTree(k, levels, np.asarray(parents), np.asarray(desc, dtype=np.uint8), np.asarray(leaf),
                     np.asarray(weight))  # fmt: skip


def read_header(path: Path) -> tuple[int, int]:
    """(k, L) from the first line of a DBoW2 text vocabulary; a wrong header raises RunnerError."""
    path = Path(path)
    if not path.is_file():
        raise RunnerError("vocabulary file not found", file=path,
                          hint="pass --input vocab=PATH to ORBvoc.txt or omit it")
    with open(path, "rb") as fh:
        head = fh.readline(256).decode(errors="replace").split()
    try:
        k, levels, scoring, weighting = (int(v) for v in head[:4])
    except ValueError:
        raise RunnerError(
            f"first line '{' '.join(head)}' is not a DBoW2 text header", file=path, expected="'k L scoring weighting'"
        ) from None
    if not (1 < k <= 20 and 1 <= levels <= MAX_LEVELS and 0 <= scoring <= 5 and 0 <= weighting <= 3):
        raise RunnerError(f"header values k={k} L={levels} out of range", file=path)
    return k, levels


def check_vocabulary(path: Path) -> tuple[int, int]:
    """Check a vocabulary is DBoW2 text with L >= 5 (what ORB-SLAM needs); returns (k, L)."""
    k, levels = read_header(path)
    if levels < MIN_LEVELS:
        raise RunnerError(
            f"vocabulary depth L={levels} is too shallow: ORB-SLAM computes BoW vectors 4 levels above the leaves",
            file=path,
            field="L",
            expected=f"L >= {MIN_LEVELS}",
        )
    return k, levels


_SHA_MEMO: dict[tuple[str, int, int], str] = {}


def file_sha256(path: Path) -> str:
    """sha256 of a file, memoised per (path, size, mtime) within the process."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _SHA_MEMO:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        _SHA_MEMO[key] = h.hexdigest()
    return _SHA_MEMO[key]


def vocabulary_info(path: Path) -> dict[str, object]:
    """What a run records about its vocabulary: path, sha256, k, L."""
    k, levels = read_header(path)
    return {"path": str(Path(path).resolve()), "sha256": file_sha256(path), "k": k, "levels": levels}


def build_vocabulary(
    image_sources: Iterable[str | Path],
    k: int = 10,
    levels: int = 5,
    out: Path | str = "vocabulary.txt",
    *,
    max_images: int = 300,
    n_features: int = 1000,
    seed: int = 0,
    progress: ProgressFn | None = None,
) -> VocabularyBuild:
    """Train a k-ary, L-level vocabulary on ORB descriptors of the images in ``image_sources`` (image files,
    directories, canonical dataset dirs, or catalog names) and write it in DBoW2 text format to ``out``.

    ``progress`` receives the tasks 'vocabulary: images' (training images read), 'vocabulary:
    clustering' (descriptors placed) and 'vocabulary: writing' (nodes written)."""
    if levels < MIN_LEVELS:
        raise ConfigError(
            f"levels={levels}: ORB-SLAM needs a vocabulary at least {MIN_LEVELS} levels deep",
            field="levels",
            expected=f">= {MIN_LEVELS}",
        )
    if not 2 <= k <= 20:
        raise ConfigError(f"k={k} out of range", field="k", expected="2 <= k <= 20")
    if levels > MAX_LEVELS:
        raise ConfigError(f"levels={levels} out of range", field="levels",
                          expected=f"{MIN_LEVELS} <= L <= {MAX_LEVELS}")  # fmt: skip
    if max_images < 1:
        raise ConfigError(f"max_images={max_images} out of range", field="max_images", expected="at least 1 image")
    if not 1 <= n_features <= MAX_FEATURES:
        raise ConfigError(f"n_features={n_features} out of range", field="n_features",
                          expected=f"1 <= n_features <= {MAX_FEATURES}")  # fmt: skip

    def images() -> Iterator[np.ndarray]:
        for i, img in enumerate(_source_images(image_sources, max_images)):
            report(progress, "vocabulary: images", i + 1, max_images)
            yield img

    desc, ids, n_images = orb_descriptors(images(), n_features=n_features)
    log.info("clustering %d descriptors from %d images into k=%d L=%d", len(desc), n_images, k, levels)
    tree = build_tree(desc, ids, k=k, levels=levels, seed=seed, progress=progress)
    path = write_vocabulary(tree, Path(out), progress=progress)
    return VocabularyBuild(path, file_sha256(path), k, levels, tree.n_words, len(tree.parent) - 1, n_images, len(desc))
