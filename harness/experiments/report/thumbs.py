"""Small JPEG thumbnails of the frames a run saw around its losses of track, read from its dataset.

A loss is a frame without a valid pose right after one with (:func:`harness.experiments.report.plots.
loss_indices`); its thumbnails are the fed frames at offsets :data:`OFFSETS` from it, each found in the dataset by
its timestamp (the nearest source frame within :data:`MAX_DT_S`), resized to :data:`WIDTH_PX` wide.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.datasets.sequence import Sequence
from harness.types.frames import FrameTable

log = logging.getLogger(__name__)

#: Fed frames around a loss, relative to the first frame without a pose.
OFFSETS = (-6, -3, -1, 0, 3)
WIDTH_PX = 160
JPEG_QUALITY = 70
MAX_DT_S = 0.02
#: At most this many losses per run get thumbnails (the first ones).
MAX_LOSSES = 3


@dataclass(frozen=True)
class Thumb:
    """One thumbnail: the file, the fed frame's position, its time from the first fed frame (s), its state."""

    path: Path
    position: int
    time_s: float
    state: str
    offset: int


def loss_thumbnails(frames: FrameTable, losses: np.ndarray, seq: Sequence, out_dir: Path) -> list[list[Thumb]]:
    """Per loss (the first :data:`MAX_LOSSES`), the thumbnails at :data:`OFFSETS` written under ``out_dir``; a
    frame the dataset cannot give is left out (logged)."""
    import cv2

    wanted: dict[int, int] = {}  # fed position -> source index
    src_t = np.asarray(seq.source.timestamps_s(), dtype=float)
    for k in losses[:MAX_LOSSES]:
        for off in OFFSETS:
            pos = int(k) + off
            if 0 <= pos < len(frames) and len(src_t):
                j = int(np.argmin(np.abs(src_t - frames.timestamps_s[pos])))
                if abs(src_t[j] - frames.timestamps_s[pos]) <= MAX_DT_S:
                    wanted[pos] = j
    images: dict[int, Path] = {}
    by_source = {j: pos for pos, j in wanted.items()}
    if by_source:
        out_dir.mkdir(parents=True, exist_ok=True)
    for j, image in seq.source.read(np.array(sorted(by_source), dtype=np.int64)):
        if not isinstance(image, np.ndarray):
            log.info("frame %d of %s unreadable: %s", j, seq.name, image)
            continue
        h, w = image.shape[:2]
        small = cv2.resize(image, (WIDTH_PX, max(1, round(h * WIDTH_PX / w))), interpolation=cv2.INTER_AREA)
        path = out_dir / f"frame_{by_source[j]:05d}.jpg"
        cv2.imwrite(str(path), small, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        images[by_source[j]] = path
    t0 = float(frames.timestamps_s[0]) if len(frames) else 0.0
    out = []
    for k in losses[:MAX_LOSSES]:
        row = [Thumb(images[p], p, float(frames.timestamps_s[p]) - t0, str(frames.state[p]), off)
               for off in OFFSETS if (p := int(k) + off) in images]
        out.append(row)
    return out
