"""TUM monoVO: ``sequence_XX/{images.zip | images/, times.txt (id t exposure_ms), camera.txt, pcalib.txt,
vignette.png}``. Images are streamed from the zip without extracting it. The photometric calibration files are kept
in ``Sequence.extras`` (keys camera_txt, pcalib, vignette, times) for DSO."""

from __future__ import annotations

import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from harness.datasets._common import IMAGE_SUFFIXES, ReaderOptions, list_images, parse_options, resolve_calibration
from harness.datasets.canonical import ImageListSource
from harness.datasets.decode import decode_bytes
from harness.datasets.sequence import FrameSource, Sequence
from harness.errors import DatasetError, FrameReadError
from harness.formats.dso_camera import from_dso_camera_txt
from harness.formats.times import check_timestamps, read_times

FORMAT = "tum_mono"


class TumMonoOptions(ReaderOptions):
    pass


def detect(path: Path) -> bool:
    return (
        path.is_dir()
        and (path / "camera.txt").is_file()
        and (path / "times.txt").is_file()
        and ((path / "images.zip").is_file() or (path / "images").is_dir())
    )


class ZipImageSource(FrameSource):
    """Images inside a zip archive, sorted by member name, decoded one at a time from the archive."""

    def __init__(self, path: Path, timestamps_s: np.ndarray | None = None):
        self.path = path
        try:
            with zipfile.ZipFile(path) as zf:
                names = [
                    i.filename
                    for i in zf.infolist()
                    if not i.is_dir() and Path(i.filename).suffix.lower() in IMAGE_SUFFIXES
                ]
        except (zipfile.BadZipFile, OSError) as exc:
            raise DatasetError(f"cannot open zip archive: {exc}", file=path) from None
        if not names:
            raise DatasetError("zip archive holds no images", file=path)
        self.names = sorted(names)
        self._t = np.arange(len(names), dtype=float) if timestamps_s is None else np.asarray(timestamps_s)

    def timestamps_s(self) -> np.ndarray:
        return self._t

    def frame_name(self, index: int) -> str:
        return f"{self.path}:{self.names[int(index)]}"

    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        with zipfile.ZipFile(self.path) as zf:
            for i in indices:
                name = self.names[int(i)]
                try:
                    data = np.frombuffer(zf.read(name), np.uint8)
                except (zipfile.BadZipFile, OSError, KeyError) as exc:
                    yield int(i), FrameReadError(f"member '{name}' cannot be read: {exc}", file=self.path)
                    continue
                yield int(i), decode_bytes(data.tobytes(), f"{self.path}:{name}")


def open_tum_mono(path: Path, **options: Any) -> Sequence:
    opts = parse_options(TumMonoOptions, options, FORMAT)
    t = read_times(path / "times.txt")
    if (path / "images").is_dir():
        files = list_images(path / "images")
        if len(files) != len(t):
            raise DatasetError(
                f"{len(files)} images but {len(t)} timestamps", file=path / "times.txt", expected="one line per image"
            )
        source: FrameSource = ImageListSource(path / "images", files, t)
    else:
        source = ZipImageSource(path / "images.zip")
        if len(source.names) != len(t):
            raise DatasetError(
                f"{len(source.names)} images in images.zip but {len(t)} timestamps",
                file=path / "times.txt",
                expected="one line per image",
            )
        source._t = check_timestamps(t, path / "times.txt")
    fps = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    cal = resolve_calibration(opts.calibration) or from_dso_camera_txt(
        path / "camera.txt", fps=fps, name=f"TUM monoVO {path.name}"
    )
    extras = {"camera_txt": path / "camera.txt", "times": path / "times.txt"}
    first = (path / "times.txt").read_bytes().decode("utf-8-sig", "replace").splitlines()[:1]
    if any(len(line.split()) >= 3 for line in first):
        extras["exposure_times"] = path / "times.txt"  # id t exposure_ms, as DSO reads it
    for key, name in (("pcalib", "pcalib.txt"), ("vignette", "vignette.png")):
        if (path / name).is_file():
            extras[key] = path / name
    return Sequence(source, cal, name=path.name, extras=extras)
