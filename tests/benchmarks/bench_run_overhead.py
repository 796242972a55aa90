"""Harness overhead of `harness run` on a 300-frame synthetic run (target: at most 5 % of the run).

Overhead = everything outside the system's own work: the wall time of execute_run (prepare, process start,
imports, image decoding, collect, scoring, the appearance join with the cache warm, writing the run directory and
the store row) minus the system's own time as its driver measured it (vocabulary load, the track calls, the
real-time pacing it asked for, shutdown and saving). Run: python tests/benchmarks/bench_run_overhead.py
[--dataset synthetic_trail] [--features 1000] [--pacing realtime --speed 0]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dataset", default="synthetic_trail")
    ap.add_argument("--features", type=int, default=1000)
    ap.add_argument("--pacing", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--speed", type=float, default=1.0, help="realtime playback speed (1: real time, 0: no waiting)")
    ap.add_argument("--vocab", type=Path, default=None)
    args = ap.parse_args()

    from harness.appearance import AppearanceSettings, cached_statistics
    from harness.catalog.named import open_sequence
    from harness.run.api import RunSpec, execute_run
    from harness.vocab import default_vocabulary

    t0 = time.perf_counter()
    import harness.run.execute
    import harness.run.recording
    import harness.traj.api  # noqa: F401
    import runners.registry  # noqa: F401

    print(f"harness imports (paid once per process) {time.perf_counter() - t0:.2f} s")
    seq = open_sequence(args.dataset)
    vocab = args.vocab or default_vocabulary()
    t0 = time.perf_counter()
    cached_statistics(seq, AppearanceSettings(fps=None, skip=0))  # warm the appearance cache
    print(f"appearance cache ready in {time.perf_counter() - t0:.1f} s ({len(seq)} frames)")
    with tempfile.TemporaryDirectory() as out:
        spec = RunSpec(system="orbslam3", dataset=args.dataset, out_root=Path(out),
                       params={"n_features": args.features, "pacing": args.pacing, "vocab": str(vocab.resolve()),
                               **({"playback_speed": args.speed} if args.pacing == "realtime" else {})})  # fmt: skip
        t0 = time.perf_counter()
        rec = execute_run(spec)
        total = time.perf_counter() - t0
    m = rec.metrics
    timing = m["system"]["driver_timing"]
    system_s = sum(timing.get(k, 0.0) for k in ("import_s", "load_s", "track_s", "pace_s", "shutdown_s", "save_s"))
    child_s = m["runtime_s"]
    overhead = total - system_s
    print(f"status {rec.status}, {m['n_frames']} frames, tracked {m['tracked_fraction']:.1%}")
    print(f"execute_run wall           {total:8.2f} s")
    print(f"  system's own work        {system_s:8.2f} s  (import {timing.get('import_s', 0):.2f}, load {timing['load_s']:.2f}, track {timing['track_s']:.2f}, "
          f"pace {timing['pace_s']:.2f}, shutdown+save {timing['shutdown_s'] + timing['save_s']:.2f})")
    print(f"  child process, outside   {child_s - system_s:8.2f} s  (start, imports, waiting on image decoding "
          f"{timing['read_s']:.2f})")
    print(f"  harness, outside child   {total - child_s:8.2f} s  (prepare, collect, score, write, store)")
    print(f"harness overhead           {overhead:8.2f} s = {overhead / total:.1%} of the run (target <= 5 %)")


if __name__ == "__main__":
    main()
