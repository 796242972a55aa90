"""Generated image sequences for the appearance tests: textured frames with known translations, constant frames."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from harness.calibration import Calibration
from harness.datasets.canonical import CanonicalWriter, ImageListSource, read_canonical
from harness.datasets.sequence import FrameSource, Sequence
from harness.errors import FrameReadError


def texture(width: int, height: int, seed: int = 0, cell: int = 6) -> np.ndarray:
    """A smooth random texture (uint8 in [30, 220]) that SIFT finds plenty of features in."""
    rng = np.random.default_rng(seed)
    coarse = rng.random((height // cell + 2, width // cell + 2))
    img = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    img = (img - img.min()) / (img.max() - img.min())
    return np.round(30 + 190 * img).astype(np.uint8)


def translated_frames(n: int, width: int = 160, height: int = 120, step: tuple[int, int] = (2, 1), seed: int = 0) -> list[np.ndarray]:
    """``n`` crops of one large texture, moving by ``step`` = (dx, dy) pixels per frame."""
    dx, dy = step
    big = texture(width + abs(dx) * n + 8, height + abs(dy) * n + 8, seed)
    x0 = 4 + (abs(dx) * n if dx < 0 else 0)
    y0 = 4 + (abs(dy) * n if dy < 0 else 0)
    return [big[y0 + i * dy : y0 + i * dy + height, x0 + i * dx : x0 + i * dx + width].copy() for i in range(n)]


def calibration(width: int, height: int, fps: float | None = None) -> Calibration:
    return Calibration(width=width, height=height, fx=0.8 * width, fy=0.8 * width, cx=width / 2, cy=height / 2, fps=fps)


def write_sequence(path: Path, images: list[np.ndarray], timestamps_s: np.ndarray) -> Sequence:
    """Write ``images`` in the canonical layout and open it."""
    h, w = images[0].shape[:2]
    with CanonicalWriter(path, calibration(w, h)) as writer:
        for t, img in zip(timestamps_s, images):
            writer.write(float(t), img)
    return read_canonical(path)


class CountingSource(FrameSource):
    """An image-list source that counts how many frames were decoded (to see whether a cache recomputed)."""

    def __init__(self, inner: ImageListSource) -> None:
        self.inner = inner
        self.path = inner.path
        self.frames_read = 0

    def timestamps_s(self) -> np.ndarray:
        return self.inner.timestamps_s()

    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        for i, img in self.inner.read(indices):
            self.frames_read += 1
            yield i, img
