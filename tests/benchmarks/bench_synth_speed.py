"""Rendering speed of the synthetic forest at 640x480: frames/s on 1 and 2 worker processes, and their ratio.

Run: ``python tests/benchmarks/bench_synth_speed.py [--frames N] [--preset NAME]``. Target: >= 5 frames/s on one
core; 2 workers should approach 2x on an idle 2-core machine (the world is built once per worker, counted here).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from harness.synth import generate, make_params, make_renderer


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--preset", action="append", help="preset(s) to time (default: trail and forest)")
    args = ap.parse_args()
    for preset in args.preset or ["trail", "forest"]:
        params = make_params(preset, frames=args.frames)
        t0 = time.perf_counter()
        renderer = make_renderer(params)
        build_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in range(params.frames):
            renderer.render(i)
        render_fps = params.frames / (time.perf_counter() - t0)
        rates = {}
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                generate(params, Path(tmp) / "seq", workers=workers)
                rates[workers] = params.frames / (time.perf_counter() - t0)
        print(f"{preset:12s} world build {build_s:5.2f} s | render only {render_fps:5.2f} frames/s (1 core) | "
              f"generate to disk: 1 worker {rates[1]:5.2f} frames/s, 2 workers {rates[2]:5.2f} frames/s, "
              f"ratio {rates[2] / rates[1]:4.2f}x")


if __name__ == "__main__":
    main()
