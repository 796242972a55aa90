"""What makes the synthetic forest's frame-to-frame change differ from real footage: each cause switched off in turn.

Run: ``python tests/benchmarks/bench_synth_realism.py [--pairs N] [--label after]``. Prints the table (median
reprojected MSE, luminance, contrast and KL change of each variant, see :mod:`harness.synth.realism`) and stores it
under ``--label`` in ``experiments/results/synthetic_realism.json``, the file docs/synthetic.md quotes. About 5 min
on one core at 30 pairs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2

from harness.synth.realism import format_table, markdown_tables, measure, write_measurement

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results" / "synthetic_realism.json"


def _commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                             cwd=Path(__file__).parent)
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=30, help="frame pairs per variant")
    ap.add_argument("--label", default="after", help="key of this measurement in the results file")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    doc = measure(n_pairs=args.pairs, progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    print(format_table(doc))
    out = write_measurement(doc, args.out, args.label, _commit())
    print(f"written to {out}")
    data = json.loads(out.read_text())
    if {"before", "after"} <= set(data):
        print("\ndocs/synthetic.md tables:\n" + markdown_tables(data))


if __name__ == "__main__":
    main()
