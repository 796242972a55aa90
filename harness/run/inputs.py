"""Materialise a Sequence as the canonical directory a system reads (``images/`` + ``times.txt`` + calibration)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from harness.datasets.canonical import CanonicalWriter, ImageListSource, is_canonical
from harness.datasets.sequence import Sequence

log = logging.getLogger(__name__)


def unmodified_canonical_dir(seq: Sequence) -> Path | None:
    """The sequence's own directory when it is a canonical dir read as is (all frames, no transform), else None."""
    src = seq.source
    if not isinstance(src, ImageListSource) or not is_canonical(src.path):
        return None
    if seq.transforms or seq.grey_output or seq.skip_unreadable:
        return None
    n_all = len(src.timestamps_s())
    if seq.indices is not None and not np.array_equal(seq.indices, np.arange(n_all)):
        return None
    if len(src.files) != n_all:
        return None
    return src.path


def materialise_canonical(seq: Sequence, workdir: Path, png_compression: int = 1) -> Path:
    """Return a canonical dir holding exactly the frames of ``seq``: its own dir when unmodified, otherwise
    ``workdir/input`` written frame by frame with the transformed calibration."""
    own = unmodified_canonical_dir(seq)
    if own is not None:
        return own.resolve()
    out = Path(workdir) / "input"
    log.info("writing %d transformed frames to %s", len(seq), out)
    with CanonicalWriter(out, seq.calibration, png_compression=png_compression) as writer:
        for frame in seq:
            writer.write(frame.timestamp_s, frame.image)
    return out.resolve()
