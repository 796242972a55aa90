"""The canonical sequence layout the harness prepares, generates and hands to every system.

::

    DIR/images/000000.png ...   8-bit grey or BGR PNG, in time order
    DIR/times.txt               one timestamp per line, seconds (%.9f), one line per image in sorted order
    DIR/calibration.yaml        harness.calibration.Calibration
    DIR/groundtruth.tum         optional: world-from-camera poses, TUM format
    DIR/gps.csv                 optional: timestamp,latitude,longitude,altitude,horizontal_accuracy_m
    DIR/manifest.json           optional: provenance (source, generator parameters)
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np

from harness.calibration import Calibration
from harness.datasets.decode import read_image_file
from harness.datasets.sequence import FrameSource, Sequence
from harness.errors import DatasetError, FrameReadError, TrajectoryError, os_error_line
from harness.formats.calibration_yaml import read_calibration_yaml, write_calibration_yaml
from harness.formats.gps_csv import read_gps_csv
from harness.formats.manifest import read_manifest, write_manifest
from harness.formats.times import check_timestamps, read_times, write_times
from harness.formats.tum import read_tum
from harness.types.trajectory import Trajectory

IMAGES = "images"
TIMES = "times.txt"
CALIBRATION = "calibration.yaml"
GROUND_TRUTH = "groundtruth.tum"
GPS = "gps.csv"
EXTRAS = {  # kept from TUM monoVO for DSO (photometric calibration, per-frame exposures: id t exposure_ms)
    "camera_txt": "camera.txt",
    "pcalib": "pcalib.txt",
    "vignette": "vignette.png",
    "exposure_times": "exposure_times.txt",
}


def is_canonical(path: Path) -> bool:
    return (path / IMAGES).is_dir() and (path / TIMES).is_file() and (path / CALIBRATION).is_file()


class ImageListSource(FrameSource):
    """Frames from an explicit list of image files with their timestamps."""

    def __init__(self, path: Path, files: list[Path], timestamps_s: np.ndarray, flags: int = cv2.IMREAD_UNCHANGED,
                 listed_in: Path | None = None):
        if len(files) != len(timestamps_s):
            raise DatasetError(
                f"{len(files)} images but {len(timestamps_s)} timestamps", file=path, field="timestamps"
            )
        if not files:
            raise DatasetError("no images found", file=path)
        self.path = path
        self.files = files
        self._t = check_timestamps(timestamps_s, path)
        self._flags = flags
        self.listed_in = listed_in  # the index file that lists the images (EuRoC data.csv), for messages

    def timestamps_s(self) -> np.ndarray:
        return self._t

    def frame_name(self, index: int) -> str:
        return str(self.files[int(index)])

    def missing(self) -> list[int]:
        """Indices of the listed files that do not exist on disk (one stat per file, nothing decoded)."""
        return [i for i, f in enumerate(self.files) if not f.is_file()]

    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        for i in indices:
            yield int(i), read_image_file(self.files[int(i)], self._flags, self.listed_in)


def _read_ground_truth(file: Path) -> Trajectory:
    """The strict TUM ground truth of a canonical folder; its refusals keep no hint naming an option of `harness
    eval` (they reach `harness run` and `harness dataset info` too, which have none)."""
    try:
        return read_tum(file)
    except TrajectoryError as exc:
        hint = "sort the file by time and remove repeated poses" if exc.field == "timestamp" else None
        raise TrajectoryError(exc.message, file=exc.file, field=exc.field, expected=exc.expected, hint=hint) from None


def read_canonical(path: Path, name: str = "") -> Sequence:
    """Open a directory in the canonical layout."""
    path = Path(path)
    files = sorted((path / IMAGES).glob("*.png")) + sorted((path / IMAGES).glob("*.jpg"))
    files.sort()
    t = read_times(path / TIMES)
    cal = read_calibration_yaml(path / CALIBRATION)
    gt = None
    if (path / GROUND_TRUTH).is_file():
        gt = _read_ground_truth(path / GROUND_TRUTH)
        if read_manifest(path).get("ground_truth_positions_only"):  # a 3-DoF reference kept as such
            gt = replace(gt, positions_only=True)
    gps = None
    if (path / GPS).is_file():
        gps = read_gps_csv(path / GPS)
    extras = {key: path / fname for key, fname in EXTRAS.items() if (path / fname).is_file()}
    camera = read_manifest(path).get("camera")
    return Sequence(ImageListSource(path, files, t), cal, name=name or path.name, ground_truth=gt, gps=gps,
                    extras=extras, camera=camera if isinstance(camera, str) else None)


class CanonicalWriter:
    """Writes a sequence into the canonical layout frame by frame; times and calibration are written on close.

    Use as a context manager; on an exception nothing is marked complete (no ``times.txt``), so a half-written
    directory is never mistaken for a finished one.
    """

    def __init__(self, path: Path, calibration: Calibration, png_compression: int = 3):
        self.path = Path(path)
        (self.path / IMAGES).mkdir(parents=True, exist_ok=True)
        self.calibration = calibration
        self._times: list[float] = []
        self._params = [cv2.IMWRITE_PNG_COMPRESSION, png_compression]

    def write(self, timestamp_s: float, image: np.ndarray) -> None:
        if image.shape[1] != self.calibration.width or image.shape[0] != self.calibration.height:
            self.calibration.check_image_size(image.shape[1], image.shape[0], self.path / IMAGES)
        name = self.path / IMAGES / f"{len(self._times):06d}.png"
        ok, png = cv2.imencode(".png", image, self._params)
        if not ok:
            raise DatasetError("cannot encode the image as PNG", file=name)
        try:
            name.write_bytes(png.tobytes())  # by Python, so that a full disk is named (ENOSPC), not just "failed"
        except OSError as exc:
            raise DatasetError(f"cannot write image: {os_error_line(exc)}", file=name) from None
        self._times.append(float(timestamp_s))

    def write_manifest(self, manifest: dict) -> None:
        write_manifest(self.path, manifest)

    def close(self) -> None:
        check_timestamps(np.asarray(self._times), self.path / TIMES)
        write_calibration_yaml(self.path / CALIBRATION, self.calibration)
        write_times(self.path / TIMES, self._times)

    def __enter__(self) -> CanonicalWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
