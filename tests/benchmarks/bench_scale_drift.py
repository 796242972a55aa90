"""Scale drift against GPS: the joint estimator (all fixes at once, harness.traj.scale_drift_joint) against the
windowed one (per-window Sim(3) scales + Theil-Sen), on generated walks (the synthetic forest's trail path, no
rendering): 600 m out only, or 300 m out and the same trail back; a monocular-like estimate whose scale changes by
``--drift`` % per 100 m; 1 Hz GPS with the synthetic forest's Gauss-Markov error (1-sigma 1, 3, 6 m, correlation
time 15-30 s, plus 0.3 m white noise). Each seed draws a new path, estimate noise and GPS error; both estimators
see the same data through ``harness.traj.api.evaluate_gps`` (what ``harness eval gps`` runs).

Printed per case and estimator: bias (mean error), spread (std), RMSE, coverage of the 95 % interval and its mean
width, all in %/100 m; and, as the baseline measured in the same run, the Cramer-Rao bound of the drift's std: the
GLS standard deviation of kappa with the true GPS error covariance (Gauss-Markov + white) and the model known, from
the joint fit's Jacobian on noise-free fixes. No unbiased estimator beats it on that data. For out-and-back paths
also the return/outbound scale ratio: its reference value is the same model fitted to noise-free fixes (under a
steady drift the two legs' scales differ by about exp(kappa L / 100)); the ``back_jump`` case has no drift and a
return leg 4 % shorter (ratio 1.04 exactly).

    .venv/bin/python tests/benchmarks/bench_scale_drift.py [--seeds 30] [--jobs 2] [--cases out_3m,back_3m]
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/ (for _scale_drift_fixtures)

from _scale_drift_fixtures import EST_SCALE, constant_drift, drifting_estimate, gps_fixes, walk

from harness.traj.api import evaluate_gps
from harness.traj.scale_drift_joint import fit_joint, return_outbound_ratio

WHITE_M = 0.3  # white noise of harness.synth.gps


@dataclass(frozen=True)
class Case:
    name: str
    return_leg: bool
    sigma_m: float
    correlation_s: float
    jump: float | None = None  # return-leg scale factor (no drift) instead of a steady drift


CASES = {c.name: c for c in (
    Case("out_1m", False, 1.0, 20.0), Case("out_3m", False, 3.0, 20.0), Case("out_6m", False, 6.0, 20.0),
    Case("out_3m_tau15", False, 3.0, 15.0), Case("out_3m_tau30", False, 3.0, 30.0),
    Case("back_1m", True, 1.0, 20.0), Case("back_3m", True, 3.0, 20.0), Case("back_6m", True, 6.0, 20.0),
    Case("back_jump_3m", True, 3.0, 20.0, jump=1.04),
)}


def _scale_fn(case: Case, drift: float, ref):
    if case.jump is None:
        return constant_drift(drift)
    d_turn = 0.5 * ref.path_length_m()
    return lambda d: EST_SCALE * np.where(np.asarray(d) >= d_turn, case.jump, 1.0)


def _noise_free_fixes(ref, rate_hz: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(ref.timestamps_s[0], ref.timestamps_s[-1], 1.0 / rate_hz)
    return t, np.column_stack([np.interp(t, ref.timestamps_s, ref.positions[:, k]) for k in range(3)])


def _crlb_sd(case: Case, ref, est) -> float:
    """GLS std of kappa (%/100 m, near kappa = 0) for this path with the true GPS error covariance."""
    t, g = _noise_free_fixes(ref)
    fit = fit_joint(t, g, est.timestamps_s, est.positions, "drift")
    n, p = len(t), fit.jacobian.shape[1]
    jac = fit.jacobian.reshape(n, 3, p)
    phi = np.exp(-1.0 / case.correlation_s)
    lag = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
    info = np.zeros((p, p))
    for k, sd in enumerate((case.sigma_m / np.sqrt(2), case.sigma_m / np.sqrt(2), case.sigma_m)):
        cov = sd**2 * phi**lag + WHITE_M**2 * np.eye(n)
        info += jac[:, k, :].T @ np.linalg.solve(cov, jac[:, k, :])
    return float(100.0 * np.sqrt(np.linalg.inv(info)[p - 1, p - 1]))


def one(args: tuple[Case, int, float]) -> dict[str, float | None]:
    case, seed, drift = args
    ref = walk(600.0, case.return_leg, seed=seed)
    est = drifting_estimate(ref, _scale_fn(case, drift, ref), noise_m=0.02, seed=seed + 1000)
    fixes = gps_fixes(ref, case.sigma_m, case.correlation_s, seed=seed)
    t0 = time.perf_counter()
    res = evaluate_gps(fixes, est, window_m=50.0)
    wall = time.perf_counter() - t0
    out: dict[str, float | None] = {"wall_s": wall}
    w, j = res.drift, res.joint
    out["win"] = w.drift_pct_per_100m if w else None
    out["win_lo"], out["win_hi"] = (w.drift_pct_per_100m_low, w.drift_pct_per_100m_high) if w else (None, None)
    jd = j.drift if j else None
    out["joint"] = jd.drift_pct_per_100m if jd else None
    out["joint_lo"], out["joint_hi"] = jd.ci95_pct_per_100m if jd else (None, None)
    out["n_eff"] = jd.n_effective if jd else None
    out["turn"] = float(j is not None and j.turn is not None)
    if seed < 3 and case.jump is None:
        out["crlb"] = _crlb_sd(case, ref, est)
    if case.return_leg:
        legs = j.legs if j else None
        out["ratio"] = legs.ratio if legs else None
        out["ratio_lo"], out["ratio_hi"] = legs.ci95 if legs else (None, None)
        if legs is not None:
            t, g = _noise_free_fixes(ref)
            truth = case.jump if case.jump is not None else return_outbound_ratio(
                t, g, est.timestamps_s, est.positions, legs.turn_time_s).ratio
            out["ratio_truth"] = truth
    return out


def _summary(err: np.ndarray, lo: np.ndarray, hi: np.ndarray, truth: np.ndarray) -> tuple[float, ...]:
    cover = float(np.mean((lo <= truth) & (truth <= hi)))
    return float(err.mean()), float(err.std(ddof=1)), float(np.sqrt(np.mean(err**2))), cover, float(np.mean(hi - lo))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--drift", type=float, default=-1.87, help="true drift, %% per 100 m")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated: " + ", ".join(CASES))
    args = ap.parse_args()
    cases = [CASES[c] for c in args.cases.split(",")]
    t0 = time.perf_counter()
    work = [(c, s, args.drift) for c in cases for s in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(one, work, chunksize=2))
    by_case: dict[str, list[dict]] = {c.name: [] for c in cases}
    for (c, _, _), r in zip(work, results):
        by_case[c.name].append(r)
    print(f"true drift {args.drift:+.2f} %/100 m, {args.seeds} seeds per case, 1 Hz GPS, 600 m of path; "
          f"units %/100 m (ratio: unitless)")
    head = f"{'case':14s} {'estimator':9s} {'n':>3s} {'bias':>7s} {'std':>6s} {'rmse':>6s} {'cover95':>7s} " \
           f"{'ci width':>8s} {'crlb sd':>7s} {'std/crlb':>8s}"
    print(head)
    print("-" * len(head))
    for c in cases:
        rows = by_case[c.name]
        crlb = [r["crlb"] for r in rows if r.get("crlb") is not None]
        crlb_sd = float(np.mean(crlb)) if crlb else float("nan")
        if c.jump is None:
            for est, key in (("joint", "joint"), ("windowed", "win")):
                ok = [r for r in rows if r[key] is not None]
                v = np.array([r[key] for r in ok])
                lo = np.array([r[key + "_lo"] for r in ok])
                hi = np.array([r[key + "_hi"] for r in ok])
                bias, sd, rmse, cover, width = _summary(v - args.drift, lo, hi, np.full(len(v), args.drift))
                print(f"{c.name:14s} {est:9s} {len(v):3d} {bias:+7.3f} {sd:6.3f} {rmse:6.3f} {cover:7.2f} "
                      f"{width:8.3f} {crlb_sd:7.3f} {sd / crlb_sd:8.2f}")
        if c.return_leg:
            ok = [r for r in rows if r.get("ratio") is not None]
            if ok:
                v = np.array([r["ratio"] for r in ok])
                tr = np.array([r["ratio_truth"] for r in ok])
                lo = np.array([r["ratio_lo"] for r in ok])
                hi = np.array([r["ratio_hi"] for r in ok])
                bias, sd, rmse, cover, width = _summary(v - tr, lo, hi, tr)
                print(f"{c.name:14s} {'ret/out':9s} {len(v):3d} {bias:+7.4f} {sd:6.4f} {rmse:6.4f} {cover:7.2f} "
                      f"{width:8.4f}   (reference ratio {tr.mean():.4f}; found the turn in {len(ok)}/{len(rows)})")
            else:
                print(f"{c.name:14s} ret/out: no turn found in any seed")
        if not c.return_leg:
            print(f"{c.name:14s} {'ret/out':9s} out only: a turn was (wrongly) found in "
                  f"{int(sum(r['turn'] for r in rows))}/{len(rows)} seeds")
    n_eff = [r["n_eff"] for rows in by_case.values() for r in rows if r["n_eff"] is not None]
    walls = [r["wall_s"] for rows in by_case.values() for r in rows]
    print(f"effective fixes per fit (of ~600): median {np.median(n_eff):.1f}; evaluate_gps wall per trail: median "
          f"{np.median(walls):.2f} s; total {time.perf_counter() - t0:.0f} s with {args.jobs} jobs")


if __name__ == "__main__":
    main()
