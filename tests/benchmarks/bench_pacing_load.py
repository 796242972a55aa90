"""Verdicts that hold on any machine: the same runs alone and beside CPU-bound processes, at lockstep pacing.

For each system, ``--repeats`` runs on ``--dataset`` (its first ``--frames`` frames) with the machine otherwise as
it is ("quiet"), then the same runs with ``--load`` busy-looping processes beside them ("loaded"); targets: equal
ok counts and median tracked fractions within 0.03. One realtime run per system on the quiet machine gives the
speed baseline: a lockstep run should be no slower (ratio lockstep / realtime wall time printed).

Run: python tests/benchmarks/bench_pacing_load.py [--systems orbslam3,orbslam2,dso] [--repeats 3] [--frames 300]
[--features 3000] [--load 2] [--size 320x240] [--json FILE]. The classic systems need their images (``harness build``) and the
engine (DOCKER_HOST).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

BUSY = "while True:\n    pass\n"


def _run(system: str, dataset: str, frames: int, params: dict[str, Any], out: Path,
         size: tuple[int, int] | None = None) -> dict[str, Any]:  # fmt: skip
    from harness.run.api import InputOptions, RunSpec, execute_run
    from harness.run.systems import get_runner

    backend = get_runner(system).backends[0]  # each system's default: docker for the classic four
    spec = RunSpec(system=system, dataset=dataset, params=params, out_root=out, appearance=False, timeout_s=3600,
                   backend=backend, input=InputOptions(head=frames, resize=size))  # fmt: skip
    rec = execute_run(spec)
    m = rec.metrics
    return {"status": rec.status, "tracked": m["tracked_fraction"], "correct": m.get("correct_fraction"),
            "wall_s": m["runtime_s"], "cpu_s": m.get("cpu_s"), "load": m.get("load_average"),
            "notes": [n for n in m["score_notes"] if n.startswith("realtime")]}  # fmt: skip


def _series(system: str, args: argparse.Namespace, params: dict[str, Any], out: Path, label: str) -> list[dict]:
    runs = []
    for i in range(args.repeats):
        r = _run(system, args.dataset, args.frames, params, out / f"{system}-{label}-{i}", args.size)
        print(f"  {system:9s} {label:7s} #{i}: {r['status']:15s} tracked {r['tracked']:.3f} correct "
              f"{r['correct'] if r['correct'] is None else round(r['correct'], 3)} wall {r['wall_s']:.1f} s "
              f"cpu {r['cpu_s'] or 0:.1f} s load {r['load'] or 0:.2f}", flush=True)
        runs.append(r)
    return runs


def _summary(runs: list[dict]) -> dict[str, Any]:
    return {"n_ok": sum(r["status"] == "ok" for r in runs), "median_tracked": statistics.median(r["tracked"] for r in runs),
            "median_wall_s": statistics.median(r["wall_s"] for r in runs), "runs": runs}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--systems", default="orbslam3,orbslam2,dso")
    ap.add_argument("--dataset", default="synthetic_trail")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--features", type=int, default=3000, help="ORB features for the ORB systems")
    ap.add_argument("--load", type=int, default=2, help="CPU-bound processes beside the loaded runs")
    ap.add_argument("--size", default=None, help="resize the frames first, WIDTHxHEIGHT (e.g. 320x240)")
    ap.add_argument("--json", type=Path, default=None, help="write the measurements here")
    args = ap.parse_args()
    args.size = tuple(int(v) for v in args.size.lower().split("x")) if args.size else None

    result: dict[str, Any] = {"dataset": args.dataset, "frames": args.frames, "size": args.size, "repeats": args.repeats,
                              "load_processes": args.load, "cpu_count": os.cpu_count(), "systems": {}}  # fmt: skip
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for system in args.systems.split(","):
            params: dict[str, Any] = {"n_features": args.features} if system.startswith("orbslam") else {}
            print(f"{system}: lockstep, quiet", flush=True)
            quiet = _series(system, args, params, out, "quiet")
            print(f"{system}: lockstep, beside {args.load} CPU-bound processes", flush=True)
            hogs = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(args.load)]
            try:
                time.sleep(2.0)
                loaded = _series(system, args, params, out, "loaded")
            finally:
                for h in hogs:
                    h.kill()
                    h.wait()
            time.sleep(5.0)
            realtime = _run(system, args.dataset, args.frames, {**params, "pacing": "realtime"}, out / f"{system}-rt",
                            args.size)
            q, lo = _summary(quiet), _summary(loaded)
            same = q["n_ok"] == lo["n_ok"] and abs(q["median_tracked"] - lo["median_tracked"]) <= 0.03
            ok &= same
            ratio = q["median_wall_s"] / realtime["wall_s"]
            result["systems"][system] = {"params": params, "quiet": q, "loaded": lo, "realtime_quiet": realtime,
                                         "same_verdict": same, "lockstep_over_realtime_wall": ratio}  # fmt: skip
            print(f"{system}: quiet {q['n_ok']}/{args.repeats} ok, median tracked {q['median_tracked']:.3f}; loaded "
                  f"{lo['n_ok']}/{args.repeats} ok, median tracked {lo['median_tracked']:.3f}: "
                  f"{'same verdict' if same else 'DIFFERENT VERDICT'}; realtime (quiet) {realtime['status']}, "
                  f"tracked {realtime['tracked']:.3f}, {realtime['wall_s']:.1f} s; lockstep / realtime wall time "
                  f"{ratio:.2f}x", flush=True)
            if args.json:  # after every system, so an interrupted benchmark keeps what it measured
                args.json.write_text(json.dumps(result, indent=2) + "\n")
    print("target met: the same verdict quiet and loaded for every system" if ok else "TARGET MISSED")


if __name__ == "__main__":
    main()
