"""Peak memory while streaming a 10 000-frame 752x480 video through harness.datasets (target: < 300 MB).

Run: ``/opt/hv/bin/python tests/benchmarks/bench_datasets_video_memory.py [--frames N] [--keep DIR]``

The video is written by a child process, so this process's peak RSS (``ru_maxrss``) covers only the baseline
(interpreter + numpy + OpenCV + harness imported) and then the streaming passes (timestamp pass with grab(), then
decoding every frame and converting it to grey, as a SLAM runner would).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LIMIT_MB = 300.0

WRITER = r"""
import sys, cv2, numpy as np
path, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
texture = cv2.GaussianBlur(rng.integers(0, 255, (480 + 64, 752 + 512, 3), dtype=np.uint8), (0, 0), 2.0)
w = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (752, 480))
assert w.isOpened()
for i in range(n):
    x = (i * 3) % 512
    w.write(texture[32:512, x:x + 752])
w.release()
"""


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def current_rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--keep", type=Path, default=None, help="Folder to keep the generated video in.")
    args = ap.parse_args()

    import cv2  # noqa: F401  (the baseline includes every import the streaming needs)

    from harness.catalog.named import open_sequence

    baseline_mb = peak_rss_mb()
    tmp = tempfile.TemporaryDirectory()
    folder = args.keep or Path(tmp.name)
    folder.mkdir(parents=True, exist_ok=True)
    video = folder / f"bench_{args.frames}.mp4"
    if not video.is_file():
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", WRITER, str(video), str(args.frames)], check=True)
        print(f"wrote {video} ({video.stat().st_size / 2**20:.1f} MB) in {time.perf_counter() - t0:.1f} s")

    t0 = time.perf_counter()
    seq = open_sequence(video, cache=False)  # measure the real timestamp pass, not the cached one
    t_open = time.perf_counter() - t0
    after_open_mb = peak_rss_mb()
    t0 = time.perf_counter()
    n, checksum = 0, 0
    for frame in seq.grey():
        n += 1
        checksum += int(frame.image[240, 376])
    t_stream = time.perf_counter() - t0
    peak_mb = peak_rss_mb()
    print(f"frames: {n} of {len(seq)}, duration {seq.duration_s:.1f} s at {seq.fps:.2f} fps (checksum {checksum})")
    print(f"timestamp pass (grab only): {t_open:.1f} s ({len(seq) / t_open:.0f} frames/s)")
    print(f"decode + grey pass:         {t_stream:.1f} s ({n / t_stream:.0f} frames/s)")
    print(f"baseline RSS (imports):     {baseline_mb:.1f} MB")
    print(f"peak RSS after open:        {after_open_mb:.1f} MB")
    print(f"peak RSS while streaming:   {peak_mb:.1f} MB (current {current_rss_mb():.1f} MB)")
    print(f"streaming overhead:         {peak_mb - baseline_mb:.1f} MB ({peak_mb / baseline_mb:.2f}x baseline)")
    one_frame_mb = 752 * 480 * 3 / 2**20
    print(f"whole video decoded would be {n * one_frame_mb:.0f} MB; peak is {peak_mb / (n * one_frame_mb):.4f} of it")
    open_sequence(video)  # fills the timestamp cache
    t0 = time.perf_counter()
    cached = open_sequence(video)
    t_cached = time.perf_counter() - t0
    print(f"open with cached timestamps: {t_cached * 1000:.0f} ms ({t_open / t_cached:.0f}x faster than the scan)")
    ok = len(cached) == n and peak_mb < LIMIT_MB and n == len(seq) == args.frames
    print(f"{'PASS' if ok else 'FAIL'}: peak {peak_mb:.1f} MB {'<' if peak_mb < LIMIT_MB else '>='} {LIMIT_MB:.0f} MB")
    tmp.cleanup()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
