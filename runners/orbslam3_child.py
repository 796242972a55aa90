"""The ORB-SLAM3 driver process:
``python -m runners.orbslam3_child --input DIR --settings FILE --vocab FILE --out DIR``.

Runs pyorbslam3 headless (monocular, no viewer) over a canonical image directory and writes the driver output
contract (harness/run/contract.py) into ``--out``: ``driver_frames.csv`` flushed after every frame,
``keyframes.tum`` after shutdown, ``points.ply`` (map points accumulated from ``tracked_map_points()`` of the
largest map segment), and ``driver_timing.json`` (seconds spent loading, tracking, reading images and shutting down).
This module is the system process: it is run by a backend, never imported by the harness.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from harness.formats.driver_frames import (
    DRIVER_FRAMES,
    KEYFRAMES,
    POINTS,
    DriverFramesWriter,
    FrameState,
)
from harness.formats.ply import write_ply
from harness.formats.times import read_times
from runners._idle import ThreadIdleWaiter

TIMING = "driver_timing.json"


def _state_name(state: object) -> FrameState:
    name = getattr(state, "name", str(state))
    if name in ("OK", "OK_KLT"):
        return FrameState.ok
    if name == "RECENTLY_LOST":
        return FrameState.recently_lost
    if name == "LOST":
        return FrameState.lost
    return FrameState.not_initialised  # SYSTEM_NOT_READY, NO_IMAGES_YET, NOT_INITIALIZED


class _Prefetcher:
    """Decodes the next images in a background thread (cv2 releases the GIL) so tracking never waits on PNGs;
    ``native_id`` is that thread's id (not a thread of the system: lockstep never waits for it)."""

    def __init__(self, files: list[Path], depth: int = 8):
        import queue
        import threading

        self._q: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=depth)
        self._started = threading.Event()
        self.native_id = 0
        self._thread = threading.Thread(target=self._run, args=(files,), daemon=True)
        self._thread.start()
        self._started.wait()

    def _run(self, files: list[Path]) -> None:
        import threading

        self.native_id = threading.get_native_id()
        self._started.set()
        for path in files:
            self._q.put(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE))

    def next(self) -> np.ndarray | None:
        return self._q.get()


def _read_input(input_dir: Path) -> tuple[list[Path], list[float]]:
    files = sorted(p for p in (input_dir / "images").iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    times = read_times(input_dir / "times.txt").tolist()
    if len(files) != len(times):
        raise SystemExit(f"{input_dir}: {len(files)} images but {len(times)} timestamps")
    return files, times


class _Segments:
    """Map segment bookkeeping: a new segment begins when tracking becomes ok again after a (re)initialisation,
    i.e. from any state other than recently_lost (relocalisation into the same map keeps the segment)."""

    def __init__(self) -> None:
        self.current = 0
        self.started = False
        self.prev = FrameState.not_initialised
        self.points: dict[int, list[np.ndarray]] = {}
        self.tracked: dict[int, int] = {}

    def update(self, state: FrameState) -> int:
        if state is FrameState.ok and self.prev is not FrameState.ok and self.prev is not FrameState.recently_lost:
            if self.started:
                self.current += 1
            self.started = True
        self.prev = state
        return self.current

    def add_points(self, pts: np.ndarray) -> None:
        if pts is not None and len(pts):
            self.points.setdefault(self.current, []).append(np.asarray(pts, dtype=np.float32).reshape(-1, 3))
        self.tracked[self.current] = self.tracked.get(self.current, 0) + 1

    def main_points(self) -> tuple[int | None, np.ndarray]:
        if not self.tracked:
            return None, np.zeros((0, 3), np.float32)
        seg = max(self.tracked, key=lambda s: self.tracked[s])
        chunks = self.points.get(seg, [])
        if not chunks:
            return seg, np.zeros((0, 3), np.float32)
        pts = np.concatenate(chunks)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        return seg, np.unique(pts, axis=0)  # the same map point seen in many frames appears once


def arg_parser() -> argparse.ArgumentParser:
    """The command line :class:`runners.orbslam3.OrbSlam3Runner` writes (``--name=value`` options)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--input", type=Path, required=True, help="canonical dir (images/, times.txt)")
    ap.add_argument("--settings", type=Path, required=True, help="ORB-SLAM3 v1.0 settings YAML")
    ap.add_argument("--vocab", type=Path, required=True, help="DBoW2 text vocabulary")
    ap.add_argument("--out", type=Path, required=True, help="directory for the driver output files")
    ap.add_argument("--pacing", choices=("lockstep", "realtime"), default="lockstep",
                    help="lockstep: next frame when every ORB-SLAM3 thread is idle (runners._idle); realtime: clock")
    ap.add_argument("--speed", type=float, default=1.0, help="realtime: playback speed (1 = real time, 0 = no waiting)")
    ap.add_argument("--idle-ratio", type=float, default=0.0,
                    help="realtime: wait at least this multiple of each frame's time")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = arg_parser().parse_args(argv)

    t0 = time.perf_counter()
    import pyorbslam3  # loads the ORB-SLAM3, DBoW2, g2o and OpenCV shared libraries: the system's own start-up

    timing: dict[str, float] = {"import_s": time.perf_counter() - t0, "load_s": 0.0, "track_s": 0.0, "read_s": 0.0,
                                "pace_s": 0.0, "shutdown_s": 0.0, "save_s": 0.0}
    files, times = _read_input(args.input)
    images = _Prefetcher(files)  # decode the first frames while the vocabulary loads
    t0 = time.perf_counter()
    slam = pyorbslam3.Slam(str(args.vocab), str(args.settings), pyorbslam3.Sensor.MONOCULAR, use_viewer=False)
    timing["load_s"] = time.perf_counter() - t0
    segments = _Segments()
    idle = ThreadIdleWaiter(exclude={images.native_id}) if args.pacing == "lockstep" else None
    with DriverFramesWriter(args.out / DRIVER_FRAMES) as writer:
        for index, (path, t) in enumerate(zip(files, times)):
            t0 = time.perf_counter()
            image = images.next()
            t1 = time.perf_counter()
            timing["read_s"] += t1 - t0
            if image is None:
                print(f"cannot read {path}", file=sys.stderr)
                return 3
            result = slam.track_monocular(image, t)
            ms = (time.perf_counter() - t1) * 1000.0
            timing["track_s"] += ms / 1000.0
            state = _state_name(result.state)
            segment = segments.update(state)
            pose = result.pose_wc if (result.pose_valid and state is FrameState.ok) else None
            if state is FrameState.ok:
                segments.add_points(slam.tracked_map_points())
            writer.write(index, t, state, segment, int(result.num_tracked_points), ms, pose)
            if idle is not None:
                timing["pace_s"] += idle.wait()
            elif index + 1 < len(times):
                # like ORB-SLAM's own examples: wait out the frame interval so the mapping threads keep up; on a
                # slow or shared machine also leave them idle_ratio x this frame's time
                spent = time.perf_counter() - t0
                interval = (times[index + 1] - t) / args.speed if args.speed > 0 else 0.0
                wait = max(interval - spent, args.idle_ratio * ms / 1000.0)
                if wait > 0:
                    time.sleep(wait)
                    timing["pace_s"] += wait
    t0 = time.perf_counter()
    slam.shutdown()
    timing["shutdown_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # relative to the working directory (the run's work dir): ORB-SLAM3 prints the path into its output, where a
    # line break or a system message in the run folder's name would read as the system's own
    slam.save_keyframe_trajectory_tum(os.path.relpath(args.out / KEYFRAMES))
    seg, pts = segments.main_points()
    write_ply(args.out / POINTS, pts)
    timing["save_s"] = time.perf_counter() - t0
    pacing = {"pacing": args.pacing}
    if idle is not None:
        pacing.update(lockstep_waits=idle.stats.n_waits, lockstep_gave_up=idle.stats.gave_up)
    (args.out / TIMING).write_text(json.dumps({**timing, **pacing, "points_segment": seg}, indent=2) + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
