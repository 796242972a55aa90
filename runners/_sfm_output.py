"""What the colmap and pycolmap children share: reading the canonical input and writing a structure-from-motion
model as the driver output contract (harness/run/contract.py) for its registered frames.

Registered frames are ``ok`` with their world-from-camera pose; unregistered ones ``not_initialised`` before the
first registered frame, else ``lost``; ``process_ms`` is the total time amortised over the frames. Imported by child
processes: numpy and harness.formats only.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.formats.driver_frames import DRIVER_FRAMES, KEYFRAMES, POINTS, DriverFramesWriter, FrameState
from harness.formats.ply import write_ply
from harness.formats.times import read_times
from harness.formats.tum import write_tum

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


@dataclass(frozen=True)
class SfmJob:
    """One child's work: its ``options`` (the runner's parameters plus the camera model), the input images in
    order with their timestamps (seconds), and the output dir with a fresh COLMAP database path and model dir."""

    options: dict
    image_dir: Path
    names: list[str]
    times: list[float]
    out: Path
    db: Path
    sparse: Path


def parse_job(description: str | None, argv: list[str] | None, *, colmap_binary: bool = False
              ) -> tuple[SfmJob, argparse.Namespace]:
    """The command line ``[--colmap BIN] --input DIR --out DIR --options JSON`` as a job (the stale database of an
    earlier attempt removed); ValueError when the input's images and timestamps differ in number."""
    args = job_parser(description, colmap_binary=colmap_binary).parse_args(argv)
    image_dir, names, times = read_input(args.input)
    db, sparse = args.out / "colmap.db", args.out / "sparse"
    db.unlink(missing_ok=True)
    sparse.mkdir(exist_ok=True)
    return SfmJob(json.loads(args.options.read_text()), image_dir, names, times, args.out, db, sparse), args


def job_parser(description: str | None, *, colmap_binary: bool = False) -> argparse.ArgumentParser:
    """The children's command line as the runners write it (``--name=value`` options)."""
    ap = argparse.ArgumentParser(description=description)
    if colmap_binary:
        ap.add_argument("--colmap", required=True)
    ap.add_argument("--input", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--options", type=Path, required=True, help="JSON of ColmapParams plus camera_model/params")
    return ap


def read_input(input_dir: Path) -> tuple[Path, list[str], list[float]]:
    """(images dir, image names in order, timestamps in seconds) of a canonical input dir; ValueError when the
    counts differ."""
    image_dir = input_dir / "images"
    names = sorted(p.name for p in image_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    times = read_times(input_dir / "times.txt").tolist()
    if len(names) != len(times):
        raise ValueError(f"{input_dir}: {len(names)} images but {len(times)} timestamps")
    return image_dir, names, times


def write_sfm_output(out: Path, names: list[str], times: list[float], poses: dict[str, np.ndarray],
                     n_obs: dict[str, int], total_ms: float, points: tuple[np.ndarray, np.ndarray] | None) -> None:
    """``driver_frames.csv`` for every input frame, ``keyframes.tum`` (the registered poses) and ``points.ply``
    (``points`` = (N,3) xyz metres, (N,3) uint8 rgb) of one model; ``poses`` world-from-camera 4x4 by image name."""
    if points is not None:
        write_ply(out / POINTS, *points)
    started = False
    kf_t, kf_m = [], []
    with DriverFramesWriter(out / DRIVER_FRAMES) as writer:
        for index, (name, t) in enumerate(zip(names, times)):
            pose = poses.get(name)
            started |= pose is not None
            state = FrameState.ok if pose is not None else (FrameState.lost if started else FrameState.not_initialised)
            writer.write(index, t, state, 0, n_obs.get(name, 0), total_ms / max(len(names), 1), pose)
            if pose is not None:
                kf_t.append(t)
                kf_m.append(pose)
    if kf_t:
        from harness.types.trajectory import Trajectory

        write_tum(out / KEYFRAMES, Trajectory.from_matrices(np.array(kf_t), np.stack(kf_m)), header=False)
