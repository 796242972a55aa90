"""The harness's default ORB vocabulary: built once from synthetic forest frames into ``cache_root()/vocab/``.

No package ships ORBvoc.txt and the official download is not reachable everywhere, so the harness trains its own
k=10, L=5 vocabulary (about 50k words) on frames of the ``synthetic_forest`` dataset the first time a run needs it.
Concurrent first uses are serialised by a file lock; the file is written atomically (the temporary of a build
that was killed is removed by the next one) with a checksum beside it (:mod:`harness.formats.entry_checksum`): a
vocabulary changed or damaged on disk since is built again, with a warning.
"""

from __future__ import annotations

import logging
from pathlib import Path

from harness.filelock import exclusive_lock, lock_file, remove_stale_temporaries
from harness.formats.entry_checksum import verify_entry, write_checksum
from harness.progress import ProgressFn
from harness.settings import cache_root, data_root
from harness.vocab.build import build_vocabulary

log = logging.getLogger(__name__)

# v2: trained on the sRGB forest of generator presets with a camera response (v1: the linear one)
DEFAULT_NAME = "harness-forest-k10-L5-v2.txt"
DEFAULT_SOURCE = "synthetic_forest"
DEFAULT_IMAGES = 200


def default_vocabulary_path() -> Path:
    return cache_root() / "vocab" / DEFAULT_NAME


def default_vocabulary(
    progress: ProgressFn | None = None, images: list[str | Path] | None = None
) -> Path:
    """The default vocabulary, building it on first use (``progress`` receives the generation of
    its training frames, then the build's events, see :func:`build_vocabulary`).

    ``images`` replaces the training frames of a first build (default: the ``synthetic_forest`` dataset)."""
    path = default_vocabulary_path()
    if path.is_file() and verify_entry(path) is None:
        return path
    with exclusive_lock(lock_file(path)):
        problem = verify_entry(path) if path.is_file() else None
        if path.is_file() and problem is None:  # another process built it while we waited
            return path
        if problem is not None:
            log.warning("the default vocabulary %s changed on disk since it was built (%s): building it again",
                        path, problem)
            path.unlink()
        remove_stale_temporaries(path)  # of a build that was killed
        if images is None:
            from harness.synth import ensure_dataset

            # workers=1: render in this process (a forked pool can deadlock in a process that already runs threads)
            images = [ensure_dataset(DEFAULT_SOURCE, data_root(), progress=progress, workers=1)]
        log.info("building the default ORB vocabulary from %s into %s", images, path)
        build_vocabulary(images, k=10, levels=5, out=path, max_images=DEFAULT_IMAGES, progress=progress)
        write_checksum(path)
    return path


def resolve_vocabulary(path: str | Path | None) -> Path:
    """The vocabulary a run uses: ``path`` (e.g. the official ORBvoc.txt) when given, else the harness default
    (built once on first use); checked to be a usable DBoW2 text vocabulary (L >= 5)."""
    from harness.vocab.build import check_vocabulary

    chosen = Path(path) if path is not None else default_vocabulary()
    check_vocabulary(chosen)
    return chosen.resolve()
