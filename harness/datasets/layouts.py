"""The registry of source formats: how each layout is recognised and which reader opens it.

Adding a format = one reader module (``detect(path) -> bool`` and ``open_*(path, **options) -> Sequence``) and one
entry here. Detection tries the entries in order, most specific layout first.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from harness.datasets import (
    botanic_garden,
    canonical,
    euroc,
    finnforest,
    fomo,
    image_folder,
    kitti,
    rosbag,
    rover,
    sfu,
    tartanair,
    tum_mono,
    tum_rgbd,
    video,
)
from harness.datasets._common import ReaderOptions, parse_options, resolve_calibration
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError


@dataclass(frozen=True)
class Format:
    name: str
    description: str
    layout: str
    detect: Callable[[Path], bool]
    open: Callable[..., Sequence]


class CanonicalOptions(ReaderOptions):
    pass


def _open_canonical(path: Path, **options: Any) -> Sequence:
    opts = parse_options(CanonicalOptions, options, "canonical")
    seq = canonical.read_canonical(path)
    if opts.calibration is not None:
        seq = replace(seq, source_calibration=resolve_calibration(opts.calibration))
    return seq


FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format(
            "canonical",
            "the harness's own layout",
            "images/ + times.txt + calibration.yaml",
            lambda p: p.is_dir() and canonical.is_canonical(p),
            _open_canonical,
        ),
        Format(
            "euroc",
            "EuRoC MAV / ASL",
            "mav0/cam0/{data.csv, data/<ns>.png, sensor.yaml}",
            euroc.detect,
            euroc.open_euroc,
        ),
        Format(
            "kitti",
            "KITTI odometry sequence",
            "image_0/%06d.png + times.txt + calib.txt",
            kitti.detect,
            kitti.open_kitti,
        ),
        Format(
            "tum_mono",
            "TUM monoVO sequence",
            "images.zip or images/ + times.txt + camera.txt",
            tum_mono.detect,
            tum_mono.open_tum_mono,
        ),
        Format(
            "tum_rgbd",
            "TUM RGB-D sequence",
            "rgb.txt + rgb/ (+ groundtruth.txt)",
            tum_rgbd.detect,
            tum_rgbd.open_tum_rgbd,
        ),
        Format(
            "rover",
            "ROVER recording (D435i, Pi camera, T265)",
            "intelrealsense_D435i/rgb.txt | picam/rgb.txt | intelrealsense_T265/cam_left.txt + groundtruth",
            rover.detect,
            rover.open_rover,
        ),
        Format(
            "fomo",
            "FoMo recording (ZED X pair)",
            "zedx_left/<unix_us>.png + calib/zedx_left.json + gt.txt (EPSG:2949)",
            fomo.detect,
            fomo.open_fomo,
        ),
        Format(
            "tartanair",
            "TartanAir trajectory",
            "P000/{image_left/000000_left.png, pose_left.txt} (NED, no timestamps)",
            tartanair.detect,
            tartanair.open_tartanair,
        ),
        Format(
            "botanic_garden",
            "BotanicGarden sequence (DALSA grey/RGB stereo)",
            "<serial>/<index>.tiff + <seq>_time_gray.txt | _time_color.txt (+ TUM GT in the VLP16 frame)",
            botanic_garden.detect,
            botanic_garden.open_botanic_garden,
        ),
        Format(
            "finnforest",
            "FinnForest rectified sequence",
            "images_cam2_sr<serial>/ + times_<seq>.txt + GT_<seq>.txt (3x4 by index)",
            finnforest.detect,
            finnforest.open_finnforest,
        ),
        Format("sfu", "SFU Mountain session", "<ns>.jpg folder + *navsat*.csv", sfu.detect, sfu.open_sfu),
        Format(
            "rosbag",
            "ROS1 .bag or ROS2 bag folder",
            "x.bag | folder with metadata.yaml",
            rosbag.detect,
            rosbag.open_rosbag,
        ),
        Format("video", "video file (FFmpeg via OpenCV)", "x.mp4 / .avi / .mkv / ...", video.detect, video.open_video),
        Format(
            "image_folder",
            "folder of images",
            "*.png / *.jpg (+ times file, ns names or fps)",
            image_folder.detect,
            image_folder.open_folder,
        ),
    )
}


def detect_format(path: str | Path) -> str:
    """The name of the first format whose layout ``path`` matches; DatasetError listing the layouts if none."""
    path = Path(path).expanduser()
    if not path.exists():
        raise DatasetError("path not found", file=path)
    for fmt in FORMATS.values():
        if fmt.detect(path):
            return fmt.name
    layouts = "; ".join(f"{f.name}: {f.layout}" for f in FORMATS.values())
    videos = sorted(p.name for p in path.iterdir() if video.detect(p)) if path.is_dir() else []
    if videos:
        shown = ", ".join(videos[:5]) + (", ..." if len(videos) > 5 else "")
        raise DatasetError(f"folder holds {len(videos)} videos ({shown}); open one video at a time", file=path,
                           expected="the path of one video file")
    raise DatasetError("layout not recognised", file=path, expected=layouts)


def open_path(path: str | Path, format: str | None = None, **options: Any) -> Sequence:
    """Open a path in ``format`` (detected when None) with the reader's options."""
    path = Path(path).expanduser()
    if not path.exists():
        raise DatasetError("path not found", file=path)
    name = format or detect_format(path)
    if name not in FORMATS:
        raise DatasetError(f"unknown format '{name}'", field="format", expected=", ".join(FORMATS))
    return FORMATS[name].open(path, **options)
