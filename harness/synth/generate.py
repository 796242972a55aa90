"""Write a synthetic sequence in the canonical layout (images, times, calibration, ground truth, GPS, manifest).

Frames are rendered independently (one process, or ``workers`` processes that each build the same world from the
parameters) and written in order; the output is written into a temporary sibling directory and renamed into place
at the end, so an interrupted run never leaves a half dataset under the final name.
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from harness.datasets.canonical import GPS, GROUND_TRUTH, CanonicalWriter
from harness.errors import DatasetError
from harness.filelock import temporary_prefix
from harness.formats.entry_checksum import write_checksum
from harness.formats.gps_csv import write_gps_csv
from harness.formats.tum import write_tum
from harness.progress import ProgressFn, report
from harness.synth.camera import make_camera
from harness.synth.gps import GPS_ERRORS, simulate_gps_track, write_gps_errors
from harness.synth.motion import build_motion
from harness.synth.presets import SynthParams, validate_params
from harness.synth.render import Renderer
from harness.synth.scene import build_world
from harness.types.trajectory import Trajectory

log = logging.getLogger(__name__)

GENERATOR_VERSION = "4"

WORLD_FRAME = ("ENU-like: x east, y north, z up, metres; origin on the ground (z = 0) below the camera's start; "
               "GPS origin (origin_lat_deg, origin_lon_deg, origin_alt_m) is this point")
CAMERA_FRAME = "x right, y down, z forward (OpenCV); groundtruth.tum is world-from-camera"

_worker_renderer: Renderer | None = None


def frame_times_s(params: SynthParams) -> np.ndarray:
    """Timestamps of the frames, seconds: i / fps."""
    return np.arange(params.frames, dtype=np.float64) / params.fps


def ground_truth(params: SynthParams) -> Trajectory:
    """World-from-camera poses at the frame times (builds only the path, not the textures)."""
    motion = build_motion(params, np.random.default_rng([params.seed, 0x3071]))
    t = frame_times_s(params)
    return Trajectory.from_matrices(t, motion.poses_world_from_cam(t))


def make_renderer(params: SynthParams) -> Renderer:
    return Renderer(build_world(params), make_camera(params.camera))


def _init_worker(params_json: str) -> None:
    global _worker_renderer
    cv2.setNumThreads(1)
    _worker_renderer = make_renderer(validate_params(json.loads(params_json)))


def _render_in_worker(index: int) -> np.ndarray:
    assert _worker_renderer is not None
    return _worker_renderer.render(index).image


def render_frames(params: SynthParams, workers: int = 1) -> Iterator[np.ndarray]:
    """Yield the images of frames 0..frames-1 in order, rendered in ``workers`` processes (1 = this process)."""
    if workers <= 1:
        previous = cv2.getNumThreads()
        cv2.setNumThreads(1)
        try:
            renderer = make_renderer(params)
            for i in range(params.frames):
                yield renderer.render(i).image
        finally:
            cv2.setNumThreads(previous)
        return
    # spawn, not fork: forking a process whose OpenCV thread pool is running can deadlock the children.
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_init_worker, initargs=(params.model_dump_json(),)) as pool:
        yield from pool.imap(_render_in_worker, range(params.frames), chunksize=2)


def manifest(params: SynthParams, extra: dict | None = None) -> dict:
    """Provenance of a generated sequence: every parameter plus the frame conventions."""
    cam = make_camera(params.camera)
    out = {
        "source": "synthetic",
        "generator": "harness.synth",
        "generator_version": GENERATOR_VERSION,
        "params": params.model_dump(mode="json"),
        "world_frame": WORLD_FRAME,
        "camera_frame": CAMERA_FRAME,
        "intrinsics": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "distortion": list(cam.dist_coeffs)},
        "images": f"8-bit grey PNG, {'sRGB-encoded' if params.camera.response == 'srgb' else 'linear'} "
                  "sensor response",
        "frames": params.frames,
        "fps": params.fps,
    }
    if extra:
        out.update(extra)
    return out


def generate(params: SynthParams, out: Path, *, workers: int = 1, progress: ProgressFn | None = None,
             overwrite: bool = False, name: str | None = None) -> Path:
    """Render ``params`` into the canonical directory ``out`` and return it.

    Raises :class:`DatasetError` if ``out`` exists and is not empty (unless ``overwrite``) or cannot be written.
    ``progress`` receives frames done of total (task ``generate <name>``) after every frame.
    """
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise DatasetError("output directory exists and is not empty", file=out,
                           hint="choose another --out or remove it first")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=temporary_prefix(out) + "-", dir=out.parent))
        os.chmod(tmp, 0o755)  # mkdtemp makes it 0700: a dataset must stay readable by other users (containers)
    except OSError as exc:
        raise DatasetError(f"cannot create output directory: {exc}", file=out.parent) from None
    try:
        cam = make_camera(params.camera)
        calibration = cam.calibration(params.fps, name or f"synthetic {params.preset}")
        times = frame_times_s(params)
        gt = ground_truth(params)
        with CanonicalWriter(tmp, calibration) as writer:
            for i, image in enumerate(render_frames(params, workers)):
                writer.write(float(times[i]), image)
                report(progress, f"generate {name or out.name}", i + 1, params.frames)
            write_tum(tmp / GROUND_TRUTH, gt)
            extra: dict = {"name": name or out.name}
            if params.gps.enabled:
                track = simulate_gps_track(gt.timestamps_s, gt.positions, params.gps,
                                           np.random.default_rng([params.seed, 0x6795]))
                write_gps_csv(tmp / GPS, track.fixes)
                if params.gps.multipath_per_min > 0:  # the outliers are flagged beside the fixes
                    write_gps_errors(tmp / GPS_ERRORS, track)
                    extra["gps_errors"] = {"file": GPS_ERRORS, "multipath_fixes": int(track.multipath.sum())}
            writer.write_manifest(manifest(params, extra))
        write_checksum(tmp)  # published with the dataset: a later change on disk is noticed (synth.embedded)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    log.info("wrote %d synthetic frames to %s", params.frames, out)
    return out
