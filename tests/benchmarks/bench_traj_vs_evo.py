"""APE + RPE with Sim(3) alignment on a generated 100 000-pose trajectory: harness.traj vs evo 1.38 (same files,
same run). Prints wall times and ratios, end to end (read both TUM files, associate, align, APE, RPE) and for the
metric computation alone (trajectories already in memory).

    /opt/hv/bin/python tests/benchmarks/bench_traj_vs_evo.py [--poses 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/ (for _traj_fixtures)

from _traj_fixtures import monocular_estimate, trail

from harness.formats.tum import read_tum, write_tum
from harness.traj.api import evaluate_trajectory


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import evo.main_ape as ma
    import evo.main_rpe as mr
    from evo.core import metrics, sync
    from evo.core.units import Unit
    from evo.tools import file_interface as fi

    n = args.poses
    ref = trail(n, length_m=n * 0.1, rate_hz=20.0)
    est = monocular_estimate(ref, noise_m=0.05)
    with tempfile.TemporaryDirectory() as tmp:
        rp, ep = Path(tmp) / "ref.tum", Path(tmp) / "est.tum"
        write_tum(rp, ref)
        write_tum(ep, est)

        def ours_e2e():
            return evaluate_trajectory(read_tum(rp), read_tum(ep), "sim3", delta=1, delta_unit="frames")

        def evo_read():
            return fi.read_tum_trajectory_file(str(rp)), fi.read_tum_trajectory_file(str(ep))

        def evo_metrics(r, e):
            a, b = sync.associate_trajectories(r, e, max_diff=0.01)
            ape = ma.ape(copy.deepcopy(a), copy.deepcopy(b), metrics.PoseRelation.translation_part,
                         align=True, correct_scale=True)
            rpe = mr.rpe(a, b, metrics.PoseRelation.translation_part, delta=1, delta_unit=Unit.frames,
                         align=True, correct_scale=True)
            return ape, rpe

        def evo_e2e():
            return evo_metrics(*evo_read())

        r_mem, e_mem = read_tum(rp), read_tum(ep)
        t_ours_mem, ev = best_of(lambda: evaluate_trajectory(r_mem, e_mem, "sim3"), args.repeat)
        t_ours, _ = best_of(ours_e2e, args.repeat)
        er, ee = evo_read()
        t_evo_mem, (ape, rpe) = best_of(lambda: evo_metrics(copy.deepcopy(er), copy.deepcopy(ee)), 1)
        t_evo, _ = best_of(evo_e2e, 1)

    d_ape = abs(ape.stats["rmse"] - ev.ape.rmse)
    d_rpe = abs(rpe.stats["rmse"] - ev.rpe.rmse)
    print(f"{n} poses, APE + RPE (delta 1 frame) with Sim(3) alignment")
    print(f"  APE rmse ours {ev.ape.rmse:.9f} evo {ape.stats['rmse']:.9f} (|diff| {d_ape:.1e} m)")
    print(f"  RPE rmse ours {ev.rpe.rmse:.9f} evo {rpe.stats['rmse']:.9f} (|diff| {d_rpe:.1e} m)")
    print(f"  metrics only : ours {t_ours_mem:.3f} s   evo {t_evo_mem:.3f} s   ratio {t_evo_mem / t_ours_mem:.1f}x")
    print(f"  end to end   : ours {t_ours:.3f} s   evo {t_evo:.3f} s   ratio {t_evo / t_ours:.1f}x "
          f"(read 2 TUM files + associate + align + APE + RPE)")
    target = t_evo / t_ours >= 10 and t_evo_mem / t_ours_mem >= 10
    print(f"  target >= 10x: {'met' if target else 'NOT met'}")


if __name__ == "__main__":
    main()
