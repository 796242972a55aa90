"""Scale drift from every GPS fix at once: one Sim(3) whose scale varies smoothly with the distance travelled.

Model. The estimate (positions ``e_j`` at times ``tau_j``, estimate units, time order) is integrated step by step
with a scale ``s_j`` per step, mapped path ``P(t) = sum_{steps before t} s_j (e_{j+1} - e_j)`` (linear within the
step containing ``t``), and every fix ``g_i`` (ENU metres at time ``t_i``, on the estimate's clock) is modelled as
``g_i = T + R P(t_i) + eps_i``: one rotation R and translation T for the whole trajectory, the scale applied to the
steps (a drifting scale stretches the path from where it drifts, it does not rescale positions about an origin).

Scale models (``u`` = the estimate's own path length, block-smoothed, estimate units; ``D`` = GPS metres
travelled, with ``dD/du = s``):

- ``drift``: ``log s = log s0 + kappa D / 100`` (kappa = change of log-scale per 100 m). ``dD/du = s0 exp(kappa D
  / 100)`` integrates in closed form to ``s(u) = s0 / (1 - kappa s0 u / 100)``, so no GPS distance (noisy) enters
  the regressor. Drift = ``100 (exp(kappa) - 1)`` % per 100 m, the same unit as the windowed estimate.
- ``legs``: ``s = s_out`` before a turning point and ``s_out * rho`` after it: ``rho`` is the return/outbound
  scale ratio (> 1: the estimate's return leg is shorter than its outbound leg, it needs a larger factor to reach
  GPS metres). Under a steady drift the legs differ by about ``exp(kappa L / 100)``, L = one leg's length.

Fit. Residuals weighted by ``sqrt(w_i / mean(w))`` (``w`` = inverse-variance accuracy weights), started from a
constant-scale Umeyama alignment, solved by ``scipy.optimize.least_squares`` first with a squared loss, then with a
Huber loss (``c = 1.345`` robust sigmas, 95 % Gaussian efficiency; sigma = 1.4826 MAD of the first fit's residual
components) by iteratively reweighted least squares, so that fixes the outlier filter missed pull less. Both use
MINPACK's Levenberg-Marquardt (its own QR: the threaded LAPACK SVD of the trust-region solver is slow on a busy
machine).

Interval. GPS errors are correlated over tens of seconds (a Gauss-Markov process under canopy), so the fixes are
far from independent and the textbook ``sigma^2 (J^T J)^-1`` is several times too narrow. We use the Huber
sandwich ``A^-1 B A^-1`` (``A = J^T diag(psi') J``, ``B = J^T diag(psi^2) J``) multiplied by the integrated
autocorrelation time ``tau`` of the clipped residuals (Geyer's initial positive sequence over lags in fix periods,
pairs found by time so dropouts do not shift lags), i.e. an effective sample size ``n_eff = n_fixes / tau``; the
residual variance corrected by ``n_eff / (n_eff - n_params)`` (the fit absorbs ``n_params * tau`` fixes' worth of
correlated error, not ``n_params``), and a Student t quantile with ``n_eff - n_params`` degrees of freedom. The
``tau`` factor is the exact variance inflation for regressors that vary slowly against the error's correlation
time, which is the case here (the scale terms change over hundreds of metres, the GPS error over ~15-30 s); it
needs no refits, unlike a block bootstrap (hundreds of fits), and has less variance than a kernel (Newey-West)
estimator whose bandwidth must span several correlation times. It is approximate: ``tau`` estimated from ~600
fitted residuals comes out low, and the geometry matters (out-only intervals come out conservative, out-and-back
ones near nominal); coverage is measured by ``tests/benchmarks/bench_scale_drift.py`` (docs/evaluation.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation
from scipy.stats import t as student_t

from harness.errors import TrajectoryError
from harness.traj.align import umeyama
from harness.traj.scale_drift import smoothed_path_distance

ScaleModel = Literal["drift", "legs"]

HUBER_C = 1.345
MAX_IRLS = 20
MIN_FIXES = 10


@dataclass(frozen=True)
class JointFit:
    """A fitted joint model. ``params`` = [rotation (3 rotvec about the start rotation, or 1 angle in 2-D),
    translation (m), scale parameters (2)]; ``cov`` their covariance (correlation-inflated, see module docstring).
    ``rotation``/``translation`` map the mapped path P (estimate -> GPS ENU), ``scale_params`` = (log s0, kappa)
    for ``drift`` or (log s_out, log rho) for ``legs``; ``jacobian`` lets a caller propagate another error
    covariance (e.g. a known GPS error model) to the parameters."""

    model: ScaleModel
    params: np.ndarray
    cov: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    scale_params: np.ndarray
    scale_cov: np.ndarray  # (2, 2) covariance of scale_params
    residual_rms_m: float
    robust_sigma_m: float
    n_fixes: int
    autocorr_time_fixes: float
    n_effective: float
    dof: float
    jacobian: np.ndarray = field(repr=False)  # (n*m, p) of the weighted residuals at the solution

    def interval(self, index: int, level: float = 0.95) -> tuple[float, float]:
        """Student-t interval of ``scale_params[index]``."""
        q = float(student_t.ppf(0.5 + level / 2.0, self.dof))
        sd = float(np.sqrt(max(self.scale_cov[index, index], 0.0)))
        v = float(self.scale_params[index])
        return v - q * sd, v + q * sd


@dataclass(frozen=True)
class JointScaleDrift:
    """Joint scale drift: % change of scale (estimate -> GPS metres) per 100 m of GPS path, its 95 % interval,
    the scale at the start, and the fit's effective sample size."""

    drift_pct_per_100m: float
    ci95_pct_per_100m: tuple[float, float]
    scale_start: float
    n_fixes: int
    n_effective: float
    autocorr_time_fixes: float
    residual_rms_m: float
    method: str = "joint"

    def to_dict(self) -> dict[str, object]:
        return {
            "drift_pct_per_100m": self.drift_pct_per_100m,
            "ci95_pct_per_100m": list(self.ci95_pct_per_100m),
            "scale_start": self.scale_start,
            "n_fixes": self.n_fixes,
            "n_effective": self.n_effective,
            "autocorr_time_fixes": self.autocorr_time_fixes,
            "residual_rms_m": self.residual_rms_m,
            "method": self.method,
        }


def _pct(kappa: float) -> float:
    """Percent scale change per 100 m of a log-scale drift ``kappa``; inf for a degenerate fit (|kappa| beyond
    what a float holds), which the callers report as no estimate."""
    with np.errstate(over="ignore"):
        return float(100.0 * np.expm1(kappa))


@dataclass(frozen=True)
class _Problem:
    """Precomputed geometry: estimate steps and, per fix, the step it falls in and the fraction along it."""

    steps: np.ndarray  # (N_e-1, m)
    u_mid: np.ndarray  # (N_e-1,) estimate path length at the step midpoints
    step_of_fix: np.ndarray  # (n,)
    frac: np.ndarray  # (n,)
    fixes: np.ndarray  # (n, m)
    sqrt_w: np.ndarray  # (n,)
    r0: np.ndarray  # (m, m) starting rotation

    def step_scales(self, model: ScaleModel, beta: np.ndarray, u_turn: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Scale per step (N_e-1,) and its derivatives (N_e-1, 2) by the two scale parameters."""
        if model == "drift":
            s0 = np.exp(beta[0])
            den = np.maximum(1.0 - beta[1] * s0 * self.u_mid / 100.0, 1e-6)
            s = s0 / den
            return s, np.column_stack((s0 / den**2, s0**2 * self.u_mid / (100.0 * den**2)))
        after = (self.u_mid >= u_turn).astype(np.float64)
        s = np.exp(beta[0] + beta[1] * after)
        return s, np.column_stack((s, s * after))

    def rotation(self, rot: np.ndarray) -> np.ndarray:
        m = self.r0.shape[0]
        if m == 3:
            return Rotation.from_rotvec(rot).as_matrix() @ self.r0
        c, s = np.cos(rot[0]), np.sin(rot[0])
        return np.array([[c, -s], [s, c]]) @ self.r0

    def _path_at_fixes(self, step_values: np.ndarray) -> np.ndarray:
        """sum over the steps before each fix of ``step_values`` (N_e-1, m), linear within the fix's step."""
        m = step_values.shape[1]
        cum = np.vstack((np.zeros((1, m)), np.cumsum(step_values, axis=0)))
        return cum[self.step_of_fix] + self.frac[:, None] * step_values[self.step_of_fix]

    def mapped(self, x: np.ndarray, model: ScaleModel, u_turn: float | None) -> np.ndarray:
        m = self.r0.shape[0]
        nr = 3 if m == 3 else 1
        rot, trans, beta = x[:nr], x[nr:nr + m], x[nr + m:]
        s, _ = self.step_scales(model, beta, u_turn)
        return trans + self._path_at_fixes(s[:, None] * self.steps) @ self.rotation(rot).T

    def residuals(self, x: np.ndarray, model: ScaleModel, u_turn: float | None) -> np.ndarray:
        return ((self.mapped(x, model, u_turn) - self.fixes) * self.sqrt_w[:, None]).ravel()

    def jacobian(self, x: np.ndarray, model: ScaleModel, u_turn: float | None) -> np.ndarray:
        """(n*m, p) analytic Jacobian of :meth:`residuals` (rotation by the left Jacobian of SO(3))."""
        m = self.r0.shape[0]
        nr = 3 if m == 3 else 1
        rot, beta = x[:nr], x[nr + m:]
        s, ds = self.step_scales(model, beta, u_turn)
        r = self.rotation(rot)
        rp = self._path_at_fixes(s[:, None] * self.steps) @ r.T
        n = len(rp)
        jac = np.zeros((n, m, len(x)))
        if m == 3:
            theta = float(np.linalg.norm(rot))
            k = _skew(rot)
            if theta < 1e-8:
                jl = np.eye(3) + 0.5 * k
            else:
                jl = (np.eye(3) + (1.0 - np.cos(theta)) / theta**2 * k
                      + (theta - np.sin(theta)) / theta**3 * (k @ k))
            # d(exp(w) v)/dw = -[exp(w) v]x J_l(w)
            skew_rp = np.zeros((n, 3, 3))
            skew_rp[:, 0, 1], skew_rp[:, 0, 2] = -rp[:, 2], rp[:, 1]
            skew_rp[:, 1, 0], skew_rp[:, 1, 2] = rp[:, 2], -rp[:, 0]
            skew_rp[:, 2, 0], skew_rp[:, 2, 1] = -rp[:, 1], rp[:, 0]
            jac[:, :, :3] = -skew_rp @ jl
        else:
            jac[:, 0, 0], jac[:, 1, 0] = -rp[:, 1], rp[:, 0]
        jac[:, :, nr:nr + m] = np.eye(m)
        for j in range(2):
            jac[:, :, nr + m + j] = self._path_at_fixes(ds[:, j:j + 1] * self.steps) @ r.T
        return (jac * self.sqrt_w[:, None, None]).reshape(n * m, len(x))


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def autocorrelation_time(
    timestamps_s: np.ndarray, values: np.ndarray, max_lag: int | None = None
) -> float:
    """Integrated autocorrelation time, in fix periods (median spacing), of the (n,) or (n,k) series ``values``
    (components pooled) sampled at ``timestamps_s``: ``-1 + 2 sum_k (rho(2k) + rho(2k+1))`` over Geyer's initial
    positive sequence (stop at the first non-positive pair; lags up to ``max_lag``, default n/3). The samples are
    placed on a grid of fix periods, so dropouts do not shift lags; autocovariances by FFT over the occupied grid
    cells. 1 for white noise; (1 + phi)/(1 - phi) for AR(1)."""
    t = np.asarray(timestamps_s, dtype=np.float64).reshape(-1)
    v = np.asarray(values, dtype=np.float64).reshape(len(t), -1)
    n = len(t)
    if n < 4:
        return 1.0
    v = v - v.mean(axis=0)
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        return 1.0
    cell = np.round((t - t[0]) / dt).astype(np.int64)
    size = int(cell[-1]) + 1
    grid = np.zeros((size, v.shape[1]))
    occ = np.zeros(size)
    np.add.at(grid, cell, v)
    np.add.at(occ, cell, 1.0)
    nfft = 1 << int(np.ceil(np.log2(2 * size)))
    fv = np.fft.rfft(grid, nfft, axis=0)
    acov = np.fft.irfft((fv * fv.conj()).sum(axis=1), nfft)[:size]
    fo = np.fft.rfft(occ, nfft)
    npairs = np.fft.irfft(fo * fo.conj(), nfft)[:size]
    lmax = min(size - 1, max(2, n // 3 if max_lag is None else int(max_lag)))
    good = npairs[: lmax + 1] > 1.5
    lags = np.flatnonzero(good)
    last = int(lags[np.flatnonzero(np.diff(lags) > 1)[0]]) if np.any(np.diff(lags) > 1) else int(lags[-1])
    g = acov[: last + 1] / npairs[: last + 1]
    if g[0] <= 0:
        return 1.0
    rho = g / g[0]
    if len(rho) % 2:
        rho = rho[:-1]
    pairs = rho[0::2] + rho[1::2]
    stop = np.flatnonzero(pairs <= 0)
    if len(stop):
        pairs = pairs[: stop[0]]
    return float(max(1.0, -1.0 + 2.0 * pairs.sum()))


def _prepare(
    fix_t: np.ndarray, fix_pos: np.ndarray, est_t: np.ndarray, est_pos: np.ndarray,
    weights: np.ndarray | None, est_distance: np.ndarray | None, max_gap_s: float | None, smooth_s: float,
) -> tuple[_Problem, np.ndarray, np.ndarray]:
    """The problem, the kept fixes' mask and the estimate path length (N,) at the estimate poses."""
    ft = np.asarray(fix_t, dtype=np.float64).reshape(-1)
    fp = np.asarray(fix_pos, dtype=np.float64)
    et = np.asarray(est_t, dtype=np.float64).reshape(-1)
    ep = np.asarray(est_pos, dtype=np.float64)
    if fp.ndim != 2 or fp.shape[1] not in (2, 3) or ep.shape != (len(et), fp.shape[1]) or len(fp) != len(ft):
        raise TrajectoryError(f"joint scale fit needs (n,m) fixes and (N,m) estimate positions with m in (2, 3), "
                              f"got {fp.shape} and {ep.shape}")
    if len(et) < 2 or np.any(np.diff(et) <= 0):
        raise TrajectoryError("joint scale fit needs >= 2 estimate poses with increasing timestamps")
    u = (smoothed_path_distance(ep, et, smooth_s) if est_distance is None
         else np.asarray(est_distance, dtype=np.float64).reshape(-1))
    a = np.clip(np.searchsorted(et, ft, side="right") - 1, 0, len(et) - 2)
    keep = (ft >= et[0]) & (ft <= et[-1])
    if max_gap_s is not None:
        keep &= (et[a + 1] - et[a]) <= max_gap_s
    w = np.ones(len(ft)) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    keep &= np.isfinite(fp).all(axis=1) & np.isfinite(w) & (w > 0)
    if keep.sum() < MIN_FIXES:
        raise TrajectoryError(f"joint scale fit needs >= {MIN_FIXES} GPS fixes inside the estimate's time span, "
                              f"got {int(keep.sum())}", hint="check both use the same clock, or pass --t-offset")
    a = a[keep]
    frac = np.clip((ft[keep] - et[a]) / (et[a + 1] - et[a]), 0.0, 1.0)
    wk = w[keep] / w[keep].mean()
    prob = _Problem(np.diff(ep, axis=0), 0.5 * (u[1:] + u[:-1]), a, frac, fp[keep], np.sqrt(wk), np.eye(fp.shape[1]))
    return prob, keep, u


def fit_joint(
    fix_t: np.ndarray,
    fix_pos: np.ndarray,
    est_t: np.ndarray,
    est_pos: np.ndarray,
    model: ScaleModel = "drift",
    *,
    weights: np.ndarray | None = None,
    turn_time_s: float | None = None,
    est_distance: np.ndarray | None = None,
    max_gap_s: float | None = None,
    smooth_s: float = 1.0,
) -> JointFit:
    """Fit the joint model (module docstring) of the estimate ``est_pos`` (N,m) at ``est_t`` (N,) s onto the GPS
    fixes ``fix_pos`` (n,m) ENU metres at ``fix_t`` (n,) s (same clock), m = 3 or 2 (east/north of an estimate
    already rotated to the ENU tilt). ``weights`` (n,) inverse variances; ``turn_time_s`` the time of the turning
    point (``legs`` only; the estimate's clock); ``est_distance`` (N,) overrides the estimate's path length
    (default: measured on ``smooth_s`` s block means, so that pose jitter does not lengthen it); fixes in estimate
    gaps longer than ``max_gap_s`` are skipped."""
    if model == "legs" and turn_time_s is None:
        raise TrajectoryError("the legs model needs the turning point", field="turn_time_s")
    prob, keep, u = _prepare(fix_t, fix_pos, est_t, est_pos, weights, est_distance, max_gap_s, smooth_s)
    u_turn = None if turn_time_s is None else float(np.interp(turn_time_s, np.asarray(est_t, float), u))
    m = prob.fixes.shape[1]
    ft = np.asarray(fix_t, dtype=np.float64).reshape(-1)[keep]
    # start: constant-scale Umeyama of the interpolated estimate onto the fixes
    ep = np.asarray(est_pos, dtype=np.float64)
    e_fix = ep[prob.step_of_fix] + prob.frac[:, None] * prob.steps[prob.step_of_fix]
    r0, t0, c0 = umeyama(e_fix, prob.fixes, True, prob.sqrt_w ** 2)
    prob = _Problem(prob.steps, prob.u_mid, prob.step_of_fix, prob.frac, prob.fixes, prob.sqrt_w, r0)
    nr = 3 if m == 3 else 1
    x0 = np.concatenate((np.zeros(nr), t0 + c0 * (r0 @ ep[0]), [np.log(c0), 0.0]))

    def fun(x: np.ndarray) -> np.ndarray:
        return prob.residuals(x, model, u_turn)

    def jac(x: np.ndarray) -> np.ndarray:
        return prob.jacobian(x, model, u_turn)

    first = least_squares(fun, x0, jac=jac, method="lm", x_scale="jac")
    res1 = first.fun
    sigma = float(1.4826 * np.median(np.abs(res1 - np.median(res1))))
    if not np.isfinite(sigma) or sigma <= 0:
        sigma = float(np.sqrt(np.mean(res1 ** 2))) or 1.0
    c = HUBER_C * sigma
    x = first.x
    for _ in range(MAX_IRLS):  # Huber by iteratively reweighted least squares (MINPACK's LM: no LAPACK SVD)
        sw = np.sqrt(np.minimum(1.0, c / np.maximum(np.abs(fun(x)), 1e-300)))
        nxt = least_squares(lambda z, sw=sw: sw * fun(z), x, jac=lambda z, sw=sw: sw[:, None] * jac(z),
                            method="lm", x_scale="jac").x
        done = np.allclose(nxt, x, rtol=1e-6, atol=1e-7)
        x = nxt
        if done:
            break
    r = fun(x)
    jm = jac(x)
    inside = np.abs(r) <= c
    psi = np.clip(r, -c, c)
    a_mat = jm[inside].T @ jm[inside]
    b_mat = (jm * psi[:, None]).T @ (jm * psi[:, None])
    p = len(x)
    try:
        a_inv = np.linalg.inv(a_mat)
    except np.linalg.LinAlgError as exc:
        raise TrajectoryError("the joint scale fit is degenerate (the path is too straight or too short)") from exc
    n = len(ft)
    tau = autocorrelation_time(ft, psi.reshape(n, m))
    n_eff = n / tau
    dof = max(n_eff - p, 1.0)
    # E[RSS] = sigma^2 (n - p tau) with correlated errors (each parameter absorbs tau fixes' worth of error), so the
    # residual variance is corrected by n_eff / (n_eff - p) instead of n / (n - p)
    cov = tau * (a_inv @ b_mat @ a_inv) * n_eff / dof
    rot = prob.rotation(x[:nr])
    return JointFit(
        model=model, params=x, cov=cov, rotation=rot, translation=x[nr:nr + m], scale_params=x[nr + m:],
        scale_cov=cov[nr + m:, nr + m:], residual_rms_m=float(np.sqrt(np.mean((r / np.repeat(prob.sqrt_w, m)) ** 2))),
        robust_sigma_m=sigma, n_fixes=n, autocorr_time_fixes=tau, n_effective=n_eff, dof=dof, jacobian=jm,
    )


def joint_scale_drift(
    fix_t: np.ndarray,
    fix_pos: np.ndarray,
    est_t: np.ndarray,
    est_pos: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    est_distance: np.ndarray | None = None,
    max_gap_s: float | None = None,
    smooth_s: float = 1.0,
) -> JointScaleDrift:
    """Drift (% per 100 m of GPS path) of the ``drift`` model fitted to all fixes (see :func:`fit_joint`)."""
    fit = fit_joint(fix_t, fix_pos, est_t, est_pos, "drift", weights=weights, est_distance=est_distance,
                    max_gap_s=max_gap_s, smooth_s=smooth_s)
    lo, hi = fit.interval(1)
    return JointScaleDrift(
        drift_pct_per_100m=_pct(fit.scale_params[1]), ci95_pct_per_100m=(_pct(lo), _pct(hi)),
        scale_start=float(np.exp(fit.scale_params[0])), n_fixes=fit.n_fixes, n_effective=fit.n_effective,
        autocorr_time_fixes=fit.autocorr_time_fixes, residual_rms_m=fit.residual_rms_m,
    )


@dataclass(frozen=True)
class LegScaleRatio:
    """The return leg's length over the outbound leg's in the estimate, each relative to the reference's: ``1 / rho``
    where ``rho`` is the scale (estimate -> reference metres) fitted on the return leg over the scale on the
    outbound leg, one Sim(3) for both legs (``legs`` model of :func:`fit_joint`), with its 95 % interval.
    < 1: the estimate's return leg appears shorter than its outbound leg."""

    ratio: float
    ci95: tuple[float, float]
    turn_time_s: float
    n_fixes: int
    n_effective: float

    def to_dict(self) -> dict[str, object]:
        return {"ratio": self.ratio, "ci95": list(self.ci95), "turn_time_s": self.turn_time_s,
                "n_fixes": self.n_fixes, "n_effective": self.n_effective}


def return_outbound_ratio(
    fix_t: np.ndarray,
    fix_pos: np.ndarray,
    est_t: np.ndarray,
    est_pos: np.ndarray,
    turn_time_s: float,
    *,
    weights: np.ndarray | None = None,
    est_distance: np.ndarray | None = None,
    max_gap_s: float | None = None,
    smooth_s: float = 1.0,
) -> LegScaleRatio:
    """Return/outbound length ratio (:class:`LegScaleRatio`) of the ``legs`` model, split at ``turn_time_s`` (s;
    see :func:`fit_joint`)."""
    et = np.asarray(est_t, dtype=np.float64)
    if not (et[0] < turn_time_s < et[-1]):
        raise TrajectoryError("the turning point lies outside the estimate's time span: no return leg to score")
    fit = fit_joint(fix_t, fix_pos, est_t, est_pos, "legs", weights=weights, turn_time_s=turn_time_s,
                    est_distance=est_distance, max_gap_s=max_gap_s, smooth_s=smooth_s)
    lo, hi = fit.interval(1)  # of log rho: the ratio is exp(-log rho), its interval the inverted one
    return LegScaleRatio(float(np.exp(-fit.scale_params[1])), (float(np.exp(-hi)), float(np.exp(-lo))),
                         float(turn_time_s), fit.n_fixes, fit.n_effective)
