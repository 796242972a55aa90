"""FoMo (Foret Montmorency, boreal forest, the same routes over a year): one folder per recording
(``<route>_<YYYY-MM-DD-HH-MM>``) as the public bucket lays it out: ``zedx_left/<us>.png`` and ``zedx_right/``
(ZED X pair, factory-rectified, PNGs named by the exposure time in Unix microseconds, stored with an alpha
channel), ``calib/zedx_left.json`` (camera_info: ``k`` 9 numbers row-major, ``d``), ``gt.txt``.

``gt.txt`` is TUM-style ``t x y z qx qy qz qw``: the PPK-GNSS antenna position in EPSG:2949 (NAD83(CSRS) / MTM
zone 7) metres, the quaternion an identity placeholder. It is read as position-only ground truth, the grid
coordinates minus the first position (a local metric frame, :mod:`harness.traj.local_frame`), sampled at the image
times. ``gt_crs='geodetic'`` reads x y z as WGS84 latitude, longitude (degrees) and height (pymap3d ENU);
``gt_crs='local'`` takes them as metres already. Coordinates that cannot be EPSG:2949 are refused rather than
guessed. The antenna is not the camera: the ATE includes their lever arm.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from harness.datasets._common import ReaderOptions, list_images, parse_options, resolve_calibration
from harness.datasets._multicam import choose_camera, positions_at
from harness.datasets.canonical import ImageListSource
from harness.datasets.image_folder import image_size
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError
from harness.formats.camera_info_json import read_camera_info_json
from harness.formats.stamped_positions import read_stamped_positions
from harness.formats.times import check_timestamps
from harness.traj.local_frame import geodetic_to_local, projected_to_local
from harness.types.trajectory import Trajectory

FORMAT = "fomo"
CAMERAS = ("zedx_left", "zedx_right")
#: EPSG:2949 (MTM zone 7, false easting 304 800 m, 3-degree zone) over Quebec: the plausible grid ranges, metres
MTM7_EASTING_M = (150_000.0, 460_000.0)
MTM7_NORTHING_M = (4_400_000.0, 7_000_000.0)


class FomoOptions(ReaderOptions):
    camera: str | None = None
    """Camera folder: zedx_left (default) or zedx_right."""
    gt_crs: Literal["epsg:2949", "geodetic", "local"] = "epsg:2949"
    """Coordinates of gt.txt: EPSG:2949 metres (as published), WGS84 lat/lon/height, or local metres."""
    ground_truth: Path | None = None
    """Position file to use instead of gt.txt."""


def _us_folder(folder: Path) -> bool:
    files = list_images(folder) if folder.is_dir() else []
    return bool(files) and all(p.stem.isdigit() and 15 <= len(p.stem) <= 17 for p in files[:20])


def detect(path: Path) -> bool:
    return path.is_dir() and any(_us_folder(path / c) for c in CAMERAS)


def read_fomo_ground_truth(file: Path, image_times_s: np.ndarray, crs: str) -> Trajectory:
    """gt.txt positions in ``crs`` -> local metres about the first, sampled at the image times, position-only."""
    pos_t, xyz = read_stamped_positions(file, "'t x y z [qx qy qz qw]' a line (seconds, EPSG:2949 metres)")
    if crs == "epsg:2949":
        e, n = xyz[0, 0], xyz[0, 1]
        if not (MTM7_EASTING_M[0] <= e <= MTM7_EASTING_M[1] and MTM7_NORTHING_M[0] <= n <= MTM7_NORTHING_M[1]):
            raise DatasetError(
                f"ground truth is in an unknown frame: first position ({e:.3f}, {n:.3f}) is not EPSG:2949",
                file=file, field="x y",
                expected=f"MTM zone 7 easting {MTM7_EASTING_M[0]:.0f}-{MTM7_EASTING_M[1]:.0f} m, northing "
                f"{MTM7_NORTHING_M[0]:.0f}-{MTM7_NORTHING_M[1]:.0f} m",
                hint="if the file is so, open it from Python with the reader option gt_crs='geodetic' (lat, lon, "
                     "height) or gt_crs='local' (metres): open_sequence(path, gt_crs=...) or prepare_dataset(...); "
                     "no command-line option sets it")
        local = projected_to_local(xyz)
    elif crs == "geodetic":
        if np.any(np.abs(xyz[:, 0]) > 90) or np.any(np.abs(xyz[:, 1]) > 180):
            raise DatasetError("ground truth is not geodetic: latitude or longitude out of range", file=file,
                               field="x y", expected="latitude -90..90, longitude -180..180 degrees")
        local = geodetic_to_local(xyz[:, 0], xyz[:, 1], xyz[:, 2])
    else:
        local = xyz
    gt = positions_at(image_times_s, pos_t, local)
    if len(gt) < 2:
        raise DatasetError(f"only {len(gt)} image times fall inside the ground truth", file=file,
                           expected="positions on the camera clock (Unix seconds)")
    return gt


def open_fomo(path: Path, **options: Any) -> Sequence:
    opts = parse_options(FomoOptions, options, FORMAT)
    cams = {c: path / c for c in CAMERAS if _us_folder(path / c)}
    if not cams:
        raise DatasetError("no ZED X folder of PNGs named by microsecond timestamps", file=path / CAMERAS[0],
                           expected="zedx_left/<unix_us>.png")
    camera = choose_camera(cams, opts.camera, CAMERAS[0], path)
    folder = cams[camera]
    files = list_images(folder)
    us = np.array([int(p.stem) for p in files], dtype=np.int64)
    t = check_timestamps((us // 1_000_000).astype(np.float64) + (us % 1_000_000).astype(np.float64) * 1e-6, folder)
    fps = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    cal = resolve_calibration(opts.calibration) or read_camera_info_json(
        path / "calib" / f"{camera}.json", *image_size(files[0]), fps, f"FoMo {path.name} {camera}")
    gt_file = opts.ground_truth or (path / "gt.txt" if (path / "gt.txt").is_file() else None)
    gt = read_fomo_ground_truth(gt_file, t, opts.gt_crs) if gt_file is not None else None
    return Sequence(ImageListSource(folder, files, t), cal, name=path.name, ground_truth=gt, camera=camera,
                    cameras=tuple(cams))
