"""Video files read with OpenCV; timestamps are the container's presentation times (CAP_PROP_POS_MSEC).

A first pass grabs every frame (no retrieval, nothing kept) to collect the presentation times (cached under
``cache_root()/video_scans`` per file path, size and mtime, so a long video is scanned once); frames are then
decoded lazily in a second, sequential pass. A file OpenCV cannot open or that holds no frame is a DatasetError.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from pydantic import Field

from harness.datasets._common import (
    ReaderOptions,
    parse_options,
    placeholder_calibration,
    quiet_native_stderr,
    resolve_calibration,
)
from harness.datasets.sequence import FrameSource, Sequence
from harness.errors import DatasetError, FrameReadError
from harness.formats.entry_checksum import verify_entry, write_checksum
from harness.formats.times import check_timestamps
from harness.settings import cache_root

log = logging.getLogger(__name__)

FORMAT = "video"
SCAN_VERSION = 1
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv", ".flv", ".ts", ".h264")


class VideoOptions(ReaderOptions):
    fps: float | None = Field(None, gt=0)
    """Ignore the container's presentation times and use t = index / fps (for streams without usable times)."""
    cache: bool = True
    """Reuse the timestamp pass from harness.settings.cache_root()/video_scans (keyed by path, size, mtime)."""


def detect(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in VIDEO_SUFFIXES


def _open_capture(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise DatasetError("video file not found", file=path)
    with quiet_native_stderr():  # FFmpeg and OpenCV print their own noise for a bad file: the error says it
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not cap.isOpened():
        cap.release()
        raise DatasetError(
            "video cannot be opened: the file is corrupt or not a video OpenCV/FFmpeg can decode",
            file=path,
            expected="a video file (mp4, avi, mkv, ...) with a readable container",
        )
    return cap


def _scan(path: Path) -> dict[str, Any]:
    """The timestamp pass: grab() every frame (decoded, never retrieved or kept) and read its presentation time."""
    cap = _open_capture(path)
    try:
        scan: dict[str, Any] = {
            "width": int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
            "height": int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            "fps": float(cap.get(cv2.CAP_PROP_FPS)) or None,
            "frame_count": int(cap.get(cv2.CAP_PROP_FRAME_COUNT)),
        }
        pts_ms = []
        while cap.grab():
            pts_ms.append(cap.get(cv2.CAP_PROP_POS_MSEC))
    finally:
        cap.release()
    scan["pts_ms"] = pts_ms
    return scan


def _scan_cache_file(path: Path) -> Path:
    """Cache entry keyed by the file's absolute path, size and modification time (any change invalidates it)."""
    st = path.stat()
    key = hashlib.sha256(f"{path.resolve()}|{st.st_size}|{st.st_mtime_ns}|{SCAN_VERSION}".encode()).hexdigest()
    return cache_root() / "video_scans" / f"{key[:32]}.json"


def _load_scan(path: Path) -> dict[str, Any] | None:
    """The cached timestamp pass of ``path``; None when there is none, or when it changed on disk since it was
    written (its checksum, :mod:`harness.formats.entry_checksum`; then it is scanned again, with a warning)."""
    try:
        f = _scan_cache_file(path)
        if not f.is_file():
            return None
        problem = verify_entry(f)
        if problem is not None:
            log.warning("the cached timestamp pass %s of %s changed on disk (%s): scanning the video again", f,
                        path, problem)
            return None
        return json.loads(f.read_text())
    except (OSError, ValueError):
        return None


def _save_scan(path: Path, scan: dict[str, Any]) -> None:
    """Best effort: a read-only cache only costs the next open a new timestamp pass."""
    if not scan["pts_ms"]:
        return
    try:
        f = _scan_cache_file(path)
        f.parent.mkdir(parents=True, exist_ok=True)
        tmp = f.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({**scan, "source": str(path)}))
        tmp.replace(f)
        write_checksum(f)
    except OSError as exc:
        log.info("cannot cache the timestamp pass of %s: %s", path, exc)


class VideoSource(FrameSource):
    """Frames of one video file, decoded on demand in a sequential pass."""

    def __init__(self, path: Path, fps: float | None = None, cache: bool = True):
        self.path = path
        scan = _load_scan(path) if cache else None
        if scan is None:
            scan = _scan(path)
            if cache:
                _save_scan(path, scan)
        self.width, self.height = scan["width"], scan["height"]
        self.container_fps, self.container_frame_count = scan["fps"], scan["frame_count"]
        pts_ms = scan["pts_ms"]
        if not pts_ms:
            raise DatasetError("video holds no decodable frame: corrupt or empty stream", file=path)
        if self.container_frame_count > len(pts_ms) + max(2, len(pts_ms) // 20):
            # the count is exact for indexed containers (avi, mp4) and estimated (duration x fps) for others
            log.warning(
                "%s: the stream ends after %d frames but the container announces %d: the file may be "
                "truncated or corrupt from frame %d on",
                path,
                len(pts_ms),
                self.container_frame_count,
                len(pts_ms),
            )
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
                    yield (
                        int(i),
                        FrameReadError(
                            f"frame {int(i)} could not be grabbed (stream ended or is corrupt)", file=self.path
                        ),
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
    source = VideoSource(path, fps=opts.fps, cache=opts.cache)
    cal = resolve_calibration(opts.calibration)
    if cal is None:
        cal = placeholder_calibration(source.width, source.height, path, fps=source.container_fps)
    return Sequence(source, cal, name=path.stem)
