"""Benchmark: 8 real orbslam3 runs on 2 local workers against the same 8 in series (target ratio <= 0.6).

    /opt/hv/bin/python tests/benchmarks/bench_experiments_parallel.py [--frames 120] [--dask]

Both sweeps run the same experiment (orbslam3 on synthetic_trail at 320x240, 2 arms x 4 repeats) into
fresh sweep directories; the serial one uses workers=1 (the same process-pool path with one worker), the
parallel one workers=2 (or a 2-worker distributed.LocalCluster with --dask). Prints wall times and the ratio.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _experiments_fixtures import write_experiment


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=150, help="frames per run (head of the sequence)")
    ap.add_argument("--dataset", default="synthetic_trail", help="catalog dataset (generated on first use)")
    ap.add_argument("--dask", action="store_true", help="parallel sweep on a 2-worker LocalCluster")
    args = ap.parse_args()
    os.environ.setdefault("HARNESS_CACHE", str(Path(tempfile.gettempdir()) / "harness-bench-cache"))

    from harness.experiments.sweep.run import run_sweep
    from harness.settings import data_root
    from harness.synth import ensure_dataset

    ensure_dataset(args.dataset, data_root(), progress=False)
    load0 = " ".join(f"{v:.1f}" for v in os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        exp = write_experiment(root / "bench.yaml", "bench_parallel", args.dataset,
                               grid={"n_features": [1000, 1500]}, repeats=4, frames=args.frames)
        # warm-up: the vocabulary and the appearance cache are built once, outside the timings
        warm = write_experiment(root / "warm.yaml", "bench_warm", args.dataset, params={"n_features": 1000},
                                repeats=1, frames=args.frames)
        run_sweep(warm, root / "warm", workers=1)

        t0 = time.perf_counter()
        serial = run_sweep(exp, root / "serial", workers=1)
        t_serial = time.perf_counter() - t0

        t0 = time.perf_counter()
        if args.dask:
            from distributed import LocalCluster

            with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
                t0 = time.perf_counter()
                parallel = run_sweep(exp, root / "parallel", scheduler=cluster.scheduler_address)
                t_parallel = time.perf_counter() - t0
        else:
            parallel = run_sweep(exp, root / "parallel", workers=2)
            t_parallel = time.perf_counter() - t0

    print(f"cores: {os.cpu_count()}, load average before: {load0}; runs: {serial.executed} serial ({serial.counts}), "
          f"{parallel.executed} parallel ({parallel.counts}); {args.frames} frames each")
    print(f"serial   (workers=1): {t_serial:7.1f} s")
    print(f"parallel ({'dask 2 workers' if args.dask else 'workers=2'}): {t_parallel:7.1f} s")
    print(f"ratio parallel/serial: {t_parallel / t_serial:.2f} (target <= 0.6)")


if __name__ == "__main__":
    main()
