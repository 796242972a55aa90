"""Video files read with OpenCV; timestamps are the container's presentation times (CAP_PROP_POS_MSEC).

A first pass grabs every frame (no retrieval, nothing kept) to collect the presentation times; frames are then
decoded lazily in a second, sequential pass. A file OpenCV cannot open or that holds no frame is a DatasetError.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from pydantic import Field

from harness.datasets._common import ReaderOptions, parse_options, placeholder_calibration, resolve_calibration
from harness.datasets.sequence import FrameSource, Sequence, check_timestamps
from harness.errors import DatasetError, FrameReadError

log = logging.getLogger(__name__)

FORMAT = "video"
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv", ".flv", ".ts", ".h264")


class VideoOptions(ReaderOptions):
    fps: float | None = Field(None, gt=0)
    """Ignore the container's presentation times and use t = index / fps (for streams without usable times)."""


def detect(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in VIDEO_SUFFIXES


def _open_capture(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise DatasetError("video file not found", file=path)
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not cap.isOpened():
        cap.release()
        raise DatasetError(
            "video cannot be opened: the file is corrupt or not a video OpenCV/FFmpeg can decode",
            file=path,
            expected="a video file (mp4, avi, mkv, ...) with a readable container",
        )
    return cap


class VideoSource(FrameSource):
    """Frames of one video file, decoded on demand in a sequential pass."""

    def __init__(self, path: Path, fps: float | None = None):
        self.path = path
        cap = _open_capture(path)
        try:
            self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
            self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            self.container_fps = float(cap.get(cv2.CAP_PROP_FPS)) or None
            self.container_frame_count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            pts_ms = []
            while cap.grab():
                pts_ms.append(cap.get(cv2.CAP_PROP_POS_MSEC))
        finally:
            cap.release()
        if not pts_ms:
            raise DatasetError("video holds no decodable frame: corrupt or empty stream", file=path)
        if self.container_frame_count > len(pts_ms) + max(2, len(pts_ms) // 20):
            # the count is exact for indexed containers (avi, mp4) and estimated (duration x fps) for others
            log.warning("%s: the stream ends after %d frames but the container announces %d: the file may be "
                        "truncated or corrupt from frame %d on", path, len(pts_ms), self.container_frame_count,
                        len(pts_ms))
        if fps is not None:
            t = np.arange(len(pts_ms), dtype=np.float64) / fps
        else:
            t = np.asarray(pts_ms, dtype=np.float64) / 1000.0
        self._t = check_timestamps(t, path, field_name="presentation time (CAP_PROP_POS_MSEC)")

    def timestamps_s(self) -> np.ndarray:
        return self._t

    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        wanted = np.asarray(indices, dtype=np.int64)
        if len(wanted) == 0:
            return
        cap = _open_capture(self.path)
        try:
            pos = 0  # index of the next frame grab() returns
            for i in wanted:
                ok = True
                while pos <= i and ok:
                    ok = cap.grab()
                    pos += 1
                if not ok:
                    yield int(i), FrameReadError(
                        f"frame {int(i)} could not be grabbed (stream ended or is corrupt)", file=self.path
                    )
                    continue
                ok, img = cap.retrieve()
                if not ok or img is None:
                    yield int(i), FrameReadError(f"frame {int(i)} could not be decoded", file=self.path)
                    continue
                yield int(i), img
        finally:
            cap.release()


def open_video(path: Path, **options: Any) -> Sequence:
    opts = parse_options(VideoOptions, options, FORMAT)
    source = VideoSource(path, fps=opts.fps)
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        cal = placeholder_calibration(source.width, source.height, path, fps=source.container_fps)
    return Sequence(source, cal, name=path.stem)
