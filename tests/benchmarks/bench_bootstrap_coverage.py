"""Coverage of the 95 % bootstrap CI of a difference of medians: BCa (the default) against the percentile interval
on the same resamples, measured in the same run.

    .venv/bin/python tests/benchmarks/bench_bootstrap_coverage.py [--sims 1500] [--n-boot 2000]

For each distribution (normal sigma 1, lognormal sigma 1) and repeats per arm n, ``--sims`` seeded pairs of samples
with a known median difference (0.5; exp(0.5) - 1 for the lognormal) are drawn; each interval's coverage is the
fraction that holds the truth. Target: within 2 binomial standard errors of 0.95 for BCa at n >= 5.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from harness.stats.pairtest import BootstrapMethod, bootstrap_ci, median_diff

METHODS: tuple[BootstrapMethod, ...] = ("percentile", "BCa")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sims", type=int, default=1500)
    ap.add_argument("--n-boot", type=int, default=2000)
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 8, 12, 20])
    args = ap.parse_args()
    se = math.sqrt(0.95 * 0.05 / args.sims)
    print(f"{args.sims} pairs per cell, {args.n_boot} resamples, binomial SE of a coverage {se:.3f}")
    print(f"{'distribution':<12} {'n':>3} {'percentile':>10} {'BCa':>6} {'|BCa-0.95|/SE':>14}")
    rng = np.random.default_rng(7)
    for dist in ("normal", "lognormal"):
        for n in args.sizes:
            hits = dict.fromkeys(METHODS, 0)
            for s in range(args.sims):
                if dist == "normal":
                    a, b, truth = rng.normal(0, 1, n), rng.normal(0.5, 1, n), 0.5
                else:
                    a, b, truth = rng.lognormal(0, 1, n), rng.lognormal(0.5, 1, n), math.exp(0.5) - 1.0
                for method in METHODS:
                    low, high = bootstrap_ci(a, b, median_diff, n_boot=args.n_boot, seed=s, method=method)
                    hits[method] += low <= truth <= high
            pct, bca = hits["percentile"] / args.sims, hits["BCa"] / args.sims
            print(f"{dist:<12} {n:>3} {pct:>10.3f} {bca:>6.3f} {abs(bca - 0.95) / se:>14.1f}", flush=True)


if __name__ == "__main__":
    main()
