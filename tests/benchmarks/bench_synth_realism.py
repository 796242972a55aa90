"""What makes the synthetic forest's frame-to-frame change differ from real footage: each cause switched off in turn.

Run: ``python tests/benchmarks/bench_synth_realism.py [--pairs N] [--label after]``. Prints the table (median
reprojected MSE, luminance, contrast and KL change and variance of the Laplacian of each variant, see
:mod:`harness.synth.realism`) and stores it under ``--label`` in ``experiments/results/synthetic_realism.json``, the
file docs/synthetic.md quotes. About 5 min on one core at 30 pairs.

``--families`` measures instead every scene family of the study (the synthetic families of
``experiments/paper.yaml`` and ``experiments/paper_return.yaml`` and the structured synthetic references of their
appearance study, :func:`harness.experiments.study.realism_scope.study_families`) over seeds 0..``--seeds``-1
(:mod:`harness.synth.realism_families`) and stores it under ``families``. About 2 min per family and seed on one
free core at 30 pairs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2

from harness.experiments.study.realism_scope import study_families
from harness.synth.realism import format_table, markdown_tables, measure, write_measurement
from harness.synth.realism_families import family_table, measure_families, merge_family_docs

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "experiments" / "results" / "synthetic_realism.json"
STUDY_EXPERIMENTS = (ROOT / "experiments" / "paper.yaml", ROOT / "experiments" / "paper_return.yaml")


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
    ap.add_argument("--families", action="store_true", help="measure the study's scene families over seeds 0-4")
    ap.add_argument("--seeds", type=int, default=5, help="with --families: seeds 0..N-1 of each family")
    ap.add_argument("--only", nargs="+", help="with --families: only these families (labels), e.g. one per process")
    ap.add_argument("--merge", nargs="+", type=Path, help="merge the families of these result files (each written "
                    "by --families --only ... --out FILE) into --out's 'families'")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    if args.merge:
        fam = merge_family_docs([json.loads(p.read_text())["families"] for p in args.merge])
        fam.pop("commit", None)
        out = write_measurement(fam, args.out, "families", _commit())
        print(family_table(fam) + f"\nwritten to {out}")
        return
    if args.families:
        families = study_families(STUDY_EXPERIMENTS)
        families = {k: v for k, v in families.items() if not args.only or k in args.only}
        fam = measure_families(families, range(args.seeds), args.pairs, progress=log)
        out = write_measurement(fam, args.out, "families", _commit())
        print(family_table(fam) + f"\nwritten to {out}")
        return
    doc = measure(n_pairs=args.pairs, progress=log)
    print(format_table(doc))
    out = write_measurement(doc, args.out, args.label, _commit())
    print(f"written to {out}")
    data = json.loads(out.read_text())
    if {"before", "after"} <= set(data):
        print("\ndocs/synthetic.md tables:\n" + markdown_tables(data))


if __name__ == "__main__":
    main()
