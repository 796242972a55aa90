"""The lazily streamed image sequence every reader produces and every consumer takes.

A :class:`Sequence` never holds more than one decoded frame. Operations (resample, skip, time range, crop, resize,
grey) return a new Sequence that selects source frames and queues per-image transforms; the calibration is updated
to match so that it always describes the images the consumer receives.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from harness.calibration import Calibration
from harness.datasets.decode import MissingFrameError
from harness.errors import DatasetError, FrameReadError
from harness.types.gps import GpsFixes
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Frame:
    """One image: ``index`` into the source sequence, ``timestamp_s`` in seconds, ``image`` uint8 (HxW grey or
    HxWx3 BGR)."""

    index: int
    timestamp_s: float
    image: np.ndarray


class FrameSource(ABC):
    """What a reader implements: all timestamps up front, and frames decoded on demand in increasing order."""

    path: Path

    @abstractmethod
    def timestamps_s(self) -> np.ndarray:
        """Timestamps of every source frame (seconds, strictly increasing)."""

    @abstractmethod
    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        """Yield ``(index, image)`` for the given increasing indices; an unreadable frame yields the error instead
        of raising, so that a stream can continue past it when the caller allows."""

    def frame_name(self, index: int) -> str:
        """The file source frame ``index`` comes from, for messages (the image file where each frame has one)."""
        return str(self.path)

    def missing(self) -> list[int]:
        """Indices of frames known to be absent without decoding anything (listed image files not on disk)."""
        return []

    listed_in: Path | None = None  # the index file listing the frames (EuRoC data.csv), named in messages


MAX_SIDE_PX = 32768  # OpenCV's limit for one image side


def check_resize(width: object, height: object, field_name: str = "resize") -> tuple[int, int]:
    """Refuse a resize that is not two whole positive pixel sizes (width, height) up to ``MAX_SIDE_PX``."""
    w, h = _whole_pixels(width), _whole_pixels(height)
    if w is None or h is None:
        raise DatasetError(
            f"cannot resize to {width}x{height}", field=field_name,
            expected=f"(width, height) in whole pixels, each 1..{MAX_SIDE_PX}, e.g. (640, 480)")
    return w, h


def _whole_pixels(value: object) -> int | None:
    """``value`` as a pixel count if it is an integer (not a bool) in 1..MAX_SIDE_PX, else None."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool) and 0 < int(value) <= MAX_SIDE_PX:
        return int(value)
    return None


CropBox = tuple[int, int, int, int]  # x0, y0, width, height


def crop_box(spec: str | CropBox | None, width: int, height: int) -> CropBox | None:
    """Resolve ``'none'``, ``'top-half'``, ``'bottom-half'`` or an explicit (x0, y0, w, h) box."""
    if spec is None or spec == "none":
        return None
    if spec == "top-half":
        return (0, 0, width, height // 2)
    if spec == "bottom-half":
        return (0, height - height // 2, width, height // 2)
    if isinstance(spec, str):
        raise DatasetError(f"unknown crop '{spec}'", field="crop", expected="none, top-half, bottom-half or x,y,w,h")
    return tuple(int(v) for v in spec)  # type: ignore[return-value]


@dataclass(frozen=True)
class Sequence:
    """A calibrated image stream with optional ground truth (world-from-camera) and GPS fixes."""

    source: FrameSource
    source_calibration: Calibration
    name: str = ""
    ground_truth: Trajectory | None = None
    gps: GpsFixes | None = None
    extras: dict[str, Path] = field(default_factory=dict)  # e.g. pcalib, vignette, times file kept for DSO
    indices: np.ndarray | None = None  # selected source indices; None = all
    transforms: tuple[Callable[[np.ndarray], np.ndarray], ...] = ()
    calibration_after: Calibration | None = None  # calibration after transforms; None = source_calibration
    grey_output: bool = False
    skip_unreadable: bool = False
    camera: str | None = None  # the camera read, for a multi-camera layout (its reader's ``camera`` option)
    cameras: tuple[str, ...] = ()  # every camera that layout offers

    # -- selection ---------------------------------------------------------------------------------------------

    @property
    def calibration(self) -> Calibration:
        """Calibration of the images this sequence yields."""
        return self.calibration_after or self.source_calibration

    @property
    def source_indices(self) -> np.ndarray:
        all_t = self._all_timestamps()
        return np.arange(len(all_t)) if self.indices is None else self.indices

    @property
    def timestamps_s(self) -> np.ndarray:
        return self._all_timestamps()[self.source_indices]

    def _all_timestamps(self) -> np.ndarray:
        return self.source.timestamps_s()

    def __len__(self) -> int:
        return len(self.source_indices)

    @property
    def duration_s(self) -> float:
        t = self.timestamps_s
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    @property
    def fps(self) -> float | None:
        """Median frame rate of the selected frames, Hz."""
        t = self.timestamps_s
        return float(1.0 / np.median(np.diff(t))) if len(t) > 1 else self.calibration.fps

    def _select(self, idx: np.ndarray) -> Sequence:
        return replace(self, indices=np.asarray(idx, dtype=np.int64))

    def skip(self, n: int) -> Sequence:
        """Drop the first ``n`` frames of the current selection."""
        return self._select(self.source_indices[n:])

    def head(self, n: int) -> Sequence:
        """Keep the first ``n`` frames of the current selection."""
        return self._select(self.source_indices[:n])

    def time_range(self, start_s: float | None = None, end_s: float | None = None, relative: bool = True) -> Sequence:
        """Keep frames with start <= t <= end; times relative to the first selected frame unless ``relative=False``."""
        t = self.timestamps_s
        if len(t) == 0:
            return self
        base = t[0] if relative else 0.0
        keep = np.ones(len(t), dtype=bool)
        if start_s is not None:
            keep &= t >= base + start_s
        if end_s is not None:
            keep &= t <= base + end_s
        return self._select(self.source_indices[keep])

    def resample(self, fps: float) -> Sequence:
        """Keep the frame nearest each point of a regular ``1/fps`` grid starting at the first selected frame.

        A source slower than ``fps`` keeps every frame (each grid point maps to a distinct frame or none).
        """
        t = self.timestamps_s
        if len(t) < 2:
            return self
        if np.median(np.diff(t)) >= 1.0 / fps:
            return self
        grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
        right = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
        left = right - 1
        nearest = np.where(np.abs(t[left] - grid) <= np.abs(t[right] - grid), left, right)
        return self._select(self.source_indices[np.unique(nearest)])

    # -- image transforms --------------------------------------------------------------------------------------

    def _transform(self, fn: Callable[[np.ndarray], np.ndarray], calibration: Calibration) -> Sequence:
        return replace(self, transforms=(*self.transforms, fn), calibration_after=calibration)

    def crop(self, spec: str | CropBox | None) -> Sequence:
        """Crop every image (``'top-half'`` as the paper did to remove sky) and shift the principal point."""
        cal = self.calibration
        box = crop_box(spec, cal.width, cal.height)
        if box is None:
            return self
        x0, y0, w, h = box
        return self._transform(lambda img: img[y0 : y0 + h, x0 : x0 + w], cal.cropped(x0, y0, w, h))

    def resize(self, width: int, height: int) -> Sequence:
        """Resize every image (INTER_AREA) to ``width`` x ``height`` pixels and scale the intrinsics to match."""
        check_resize(width, height)
        cal = self.calibration
        if (width, height) == (cal.width, cal.height):
            return self
        return self._transform(
            lambda img: cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA), cal.resized(width, height)
        )

    def grey(self) -> Sequence:
        """Yield 8-bit grey images (OpenCV BGR to grey)."""
        return replace(self, grey_output=True)

    def allow_unreadable(self, allow: bool = True) -> Sequence:
        """Skip frames that fail to decode (with a warning and a count in ``n_skipped``) instead of raising."""
        return replace(self, skip_unreadable=allow)

    def verify(self) -> Sequence:
        """Check what can be checked without streaming everything: every listed image file exists (one stat per
        file, when the source is a file list) and the first selected frame decodes and matches the calibration.
        Raises :class:`DatasetError` / :class:`CalibrationError` naming the file; returns self."""
        if gone := self.source.missing():
            listed = self.source.listed_in
            total = len(self._all_timestamps())
            raise MissingFrameError(
                f"{len(gone)} of {total} frames{f' listed in {listed}' if listed else ''} are missing on disk "
                f"(first: frame {gone[0]})",
                file=self.source.frame_name(gone[0]),
                expected="every listed image file",
                hint="re-copy the dataset, or remove the missing frames from the list",
            )
        for _ in self.head(1).allow_unreadable(False):
            break
        return self

    # -- streaming ---------------------------------------------------------------------------------------------

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def frames(self, stats: dict[str, int] | None = None) -> Iterator[Frame]:
        """Stream frames lazily. ``stats['skipped']`` counts frames skipped as unreadable."""
        all_t = self._all_timestamps()
        cal = self.source_calibration
        skipped = 0
        checked = False
        for i, image in self.source.read(self.source_indices):
            if isinstance(image, FrameReadError):
                if not self.skip_unreadable:
                    raise image
                skipped += 1
                log.warning("skipping unreadable frame %d: %s", i, image)
                if stats is not None:
                    stats["skipped"] = skipped
                continue
            if not checked:
                cal.check_image_size(image.shape[1], image.shape[0], self.source.frame_name(i))
                checked = True
            elif image.shape[:2] != (cal.height, cal.width):
                raise DatasetError(
                    f"frame {int(i)} is {image.shape[1]}x{image.shape[0]} but the other frames of the sequence are "
                    f"{cal.width}x{cal.height}",
                    file=self.source.frame_name(i),
                    field="width/height",
                    expected=f"every frame {cal.width}x{cal.height}",
                    hint="resize or remove that frame",
                )
            if self.grey_output and image.ndim == 3:
                image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
            for fn in self.transforms:
                image = fn(image)
            yield Frame(int(i), float(all_t[i]), np.ascontiguousarray(image))
