"""Decoding one image file or buffer into the uint8 frame a Sequence yields, refusing truncated files.

OpenCV decodes a JPEG cut short as a partly grey frame (libjpeg only prints "Premature end of JPEG file", without
a file name) and a PNG without its last chunks as far as the data goes; both would then be scored and fed to a
system as if real. Every encoded frame is therefore checked for its end marker first: a JPEG must end with the
end-of-image marker ``FF D9`` (trailing zero padding allowed), a PNG with its ``IEND`` chunk.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness.errors import FrameReadError

JPEG_SOI = b"\xff\xd8"
JPEG_EOI = b"\xff\xd9"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PNG_IEND = b"IEND\xaeB`\x82"  # chunk type and its (constant) CRC


class MissingFrameError(FrameReadError):
    """A frame that the dataset lists does not exist on disk."""


def truncation(data: bytes) -> str | None:
    """Why ``data`` (an encoded JPEG or PNG) is incomplete, or None when it ends properly or is another format."""
    end = data.rstrip(b"\x00")
    if data.startswith(JPEG_SOI) and not end.endswith(JPEG_EOI):
        return f"JPEG is truncated: no end-of-image marker FF D9 at the end of its {len(data)} bytes"
    if data.startswith(PNG_SIGNATURE) and not end.endswith(PNG_IEND):
        return f"PNG is truncated: no IEND chunk at the end of its {len(data)} bytes"
    return None


def to_frame(img: np.ndarray) -> np.ndarray:
    """A decoded image as the sequences yield it: uint8, grey (HxW) or BGR (HxWx3)."""
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / 65535.0) if img.dtype == np.uint16 else img.astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def decode_bytes(data: bytes, name: str | Path, flags: int = cv2.IMREAD_UNCHANGED) -> np.ndarray | FrameReadError:
    """Decode one encoded image; a truncated or undecodable one gives a :class:`FrameReadError` naming ``name``."""
    problem = truncation(data)
    if problem is not None:
        return FrameReadError(problem, file=name, expected="a complete image file",
                              hint="re-copy or re-extract the file (of a catalog dataset, `harness dataset prepare "
                                   "NAME --from PATH --skip-unreadable` drops such frames; NAME is a name `harness "
                                   "datasets` lists)")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), flags) if data else None
    if img is None:
        what = f"an image ({len(data)} bytes could not be decoded)" if data else "a non-empty image file"
        return FrameReadError("image cannot be read or decoded", file=name, expected=what)
    return to_frame(img)


def read_image_file(path: Path, flags: int = cv2.IMREAD_UNCHANGED, listed_in: Path | None = None
                    ) -> np.ndarray | FrameReadError:
    """Decode one image file (see :func:`decode_bytes`); a missing file is a :class:`MissingFrameError`."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        where = f" (listed in {listed_in})" if listed_in is not None else ""
        return MissingFrameError(f"frame is missing on disk{where}", file=path, expected="the image file")
    except OSError as exc:
        return FrameReadError(f"image cannot be read: {exc.strerror or exc}", file=path)
    return decode_bytes(data, path, flags)
