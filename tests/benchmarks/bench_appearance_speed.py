"""Speed and memory of the appearance statistics, measured against baselines in the same run.

    /opt/hv/bin/python tests/benchmarks/bench_appearance_speed.py [--speed-frames 100] [--rounds 3] [--memory-frames 5000]

1. frames/s on a generated 752x480 video (every frame kept: fps=None, skip=0) for
   - the straightforward implementation (written here): SIFT detected on both frames of every pair,
   - the SIFT-only floor: decode + grey + one SIFT detection per frame and nothing else,
   - harness.appearance with 1 and 2 worker processes.
   Every single-process variant runs OpenCV single-threaded (cv2.setNumThreads(1)), as the workers do, so that
   "1 worker" means one core. The variants run in interleaved rounds and the best round is reported, as wall-clock
   frames/s and as frames per CPU-second (robust to other load on a shared machine).
2. peak RSS streaming a generated 5 000-frame 752x480 video with the paper's settings (10 fps, skip 30), in a
   fresh subprocess per worker count (the parent's and the largest worker's peak RSS are printed).
Targets: >= 1.8x the straightforward implementation on one worker, close to linear in workers, < 300 MB.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))

from _appearance_fixtures import texture  # noqa: E402 - after the path is set


def write_video(path: Path, n_frames: int, fps: float = 30.0, width: int = 752, height: int = 480) -> Path:
    """A textured scene panning 2 px/frame right and 1 px/frame down (bouncing), with a slow brightness flicker."""
    big = texture(width + 800, height + 400, seed=7, cell=8).astype(np.int16)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height), True)
    if not writer.isOpened():
        raise RuntimeError("cannot open a video writer for mp4v")
    for i in range(n_frames):
        x = (2 * i) % 1600
        y = i % 800
        x = x if x <= 800 else 1600 - x
        y = y if y <= 400 else 800 - y
        frame = big[y : y + height, x : x + width] + int(12 * np.sin(i / 15.0))
        writer.write(cv2.cvtColor(np.clip(frame, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR))
    writer.release()
    return path


def straightforward(seq) -> list[int]:
    """The direct per-pair implementation: every statistic of the pair from the two images, SIFT on both."""
    sift = cv2.SIFT_create(nfeatures=100)
    matcher = cv2.BFMatcher(cv2.NORM_L2)
    prev = None
    matches_out = []
    for frame in seq:
        cur = frame.image
        if prev is not None:
            a, b = prev.astype(np.float64) / 255, cur.astype(np.float64) / 255
            _ = abs(b.mean() - a.mean()), abs(b.std() / b.mean() - a.std() / a.mean())
            hp = (np.bincount(cur.ravel(), minlength=256) + 1.0) / (cur.size + 256)
            hq = (np.bincount(prev.ravel(), minlength=256) + 1.0) / (prev.size + 256)
            _ = np.sum(hp * np.log(hp / hq))
            _ = cv2.Laplacian(cv2.resize(cur, (320, 240), interpolation=cv2.INTER_AREA), cv2.CV_64F).var()
            kp1, d1 = sift.detectAndCompute(prev, None)
            kp2, d2 = sift.detectAndCompute(cur, None)
            good = [m[0] for m in matcher.knnMatch(d1, d2, k=2) if len(m) == 2 and m[0].distance < 0.75 * m[1].distance]
            matches_out.append(len(good))
            if len(good) >= 4:
                src = np.float32([kp1[m.queryIdx].pt for m in good])
                dst = np.float32([kp2[m.trainIdx].pt for m in good])
                H, _ = cv2.findHomography(src, dst, cv2.RANSAC, 3.0)
                if H is not None:
                    warped = cv2.warpPerspective(a, H, (cur.shape[1], cur.shape[0]))
                    mask = cv2.warpPerspective(np.ones_like(a), H, (cur.shape[1], cur.shape[0])) > 0.999
                    _ = np.mean((warped[mask] - b[mask]) ** 2)
        prev = cur
    return matches_out


def sift_floor(seq) -> int:
    sift = cv2.SIFT_create(nfeatures=100)
    n = 0
    for frame in seq:
        sift.detectAndCompute(frame.image, None)
        n += 1
    return n


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(fn, *args) -> tuple[float, float, object]:
    """Wall time and CPU time (this process plus the worker processes it waited for) of ``fn(*args)``."""
    c0 = time.process_time() + _children_cpu()
    t0 = time.perf_counter()
    out = fn(*args)
    wall = time.perf_counter() - t0
    cpu = time.process_time() + _children_cpu() - c0
    return wall, cpu, out


MEMORY_CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from harness.appearance import AppearanceSettings, run_appearance
from harness.catalog.named import open_sequence
if __name__ == "__main__":
    seq = open_sequence(Path(sys.argv[1]))
    t0 = time.perf_counter()
    res = run_appearance(seq, AppearanceSettings(), Path(sys.argv[2]), workers=int(sys.argv[3]))
    wall = time.perf_counter() - t0
    print(json.dumps({"source_frames": len(seq), "kept_frames": len(res.table), "wall_s": wall,
                      "peak_rss_mb_main": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "peak_rss_mb_largest_worker": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed-frames", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--memory-frames", type=int, default=5000)
    ap.add_argument("--memory-workers", type=int, nargs="*", default=[1, 2])
    args = ap.parse_args()

    from harness.appearance import AppearanceSettings, kept_frames, run_appearance
    from harness.catalog.named import open_sequence

    cv2.setNumThreads(1)
    print(f"cores: {os.cpu_count()}, load average at start: {os.getloadavg()}")
    with tempfile.TemporaryDirectory(prefix="bench_appearance_") as tmp:
        tmp = Path(tmp)
        if args.speed_frames:
            video = write_video(tmp / "speed.mp4", args.speed_frames)
            seq = open_sequence(video)
            settings = AppearanceSettings(fps=None, skip=0)
            kept = kept_frames(seq, settings)
            n = len(kept)
            print(f"speed: {n} frames of 752x480 (every frame), OpenCV threads per process: 1")
            variants = {
                "straightforward (SIFT twice per pair)": lambda: straightforward(kept),
                "SIFT-only floor (one detection per frame)": lambda: sift_floor(kept),
                "harness.appearance, 1 worker": lambda: run_appearance(seq, settings, None, 1),
                "harness.appearance, 2 workers": lambda: run_appearance(seq, settings, None, 2),
            }
            wall = {k: [] for k in variants}
            cpu = {k: [] for k in variants}
            outs = {}
            for _ in range(args.rounds):  # interleaved rounds: a load change on the shared machine hits every variant
                for name, fn in variants.items():
                    w, c, outs[name] = timed(fn)
                    wall[name].append(w)
                    cpu[name].append(c)
            print(f"  {'variant':45s} {'frames/s (wall)':>16s} {'frames/s per CPU-s':>19s}   best of {args.rounds} rounds")
            for name in variants:
                print(f"  {name:45s} {n / min(wall[name]):16.2f} {n / min(cpu[name]):19.2f}")
            names = list(variants)
            naive, floor, one, two = (min(wall[k]) for k in names)
            naive_c, floor_c, one_c, two_c = (min(cpu[k]) for k in names)
            print(f"  speed-up vs straightforward, 1 worker: {naive / one:.2f}x wall, {naive_c / one_c:.2f}x CPU (target >= 1.8x)")
            print(f"  speed-up vs straightforward, 2 workers: {naive / two:.2f}x wall")
            print(f"  1 worker vs SIFT-only floor: {floor / one:.2f} of the floor's rate (wall), {floor_c / one_c:.2f} (CPU)")
            print(f"  scaling 1 -> 2 workers: {one / two:.2f}x wall (linear = 2.00x); CPU of 2 workers / 1 worker: "
                  f"{two_c / one_c:.2f}")
            r1, r2 = outs[names[2]], outs[names[3]]
            ours = [int(v) for v in r1.table.values["sift_matches"][1:]]
            same = ours == outs[names[0]] and all(
                r1.table.values[k].tobytes() == r2.table.values[k].tobytes() for k in r1.table.values
            )
            print(f"  SIFT match counts identical to the straightforward implementation, all columns identical for 1 and "
                  f"2 workers: {same}")

        if args.memory_frames:
            big = write_video(tmp / "memory.mp4", args.memory_frames)
            print(f"memory: {args.memory_frames}-frame 752x480 video ({big.stat().st_size / 1e6:.0f} MB mp4v), "
                  "paper settings (10 fps, skip 30)")
            for w in args.memory_workers:
                out = subprocess.run([sys.executable, "-c", MEMORY_CHILD, str(big), str(tmp / f"mem{w}"), str(w)],
                                     capture_output=True, text=True, check=True)
                m = json.loads(out.stdout.strip().splitlines()[-1])
                workers_rss = (f"largest worker {m['peak_rss_mb_largest_worker']:.0f} MB" if w > 1
                               else "no worker process")
                print(f"  {w} worker(s): {m['kept_frames']} of {m['source_frames']} frames in {m['wall_s']:.0f} s "
                      f"({m['kept_frames'] / m['wall_s']:.1f} kept frames/s); peak RSS main "
                      f"{m['peak_rss_mb_main']:.0f} MB, {workers_rss} (target < 300 MB per process)")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
