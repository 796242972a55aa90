"""Which appearance statistics predict the next loss of track: a per-frame logistic regression over runs.

For each run's ``frames.csv`` (per-frame tracking state joined with the appearance statistics), frame t is *at
risk* when it is tracked (valid pose) and at least ``horizon`` frames follow it; it is *positive* when tracking is
lost on any of the frames t+1..t+horizon. Its features are the means of the statistics over frames t-window..t
(clipped at the first frame, NaN cells ignored), standardised over all rows (mean 0, SD 1), so a coefficient is the
change in log-odds of a loss within ``horizon`` frames per standard deviation of that statistic, all others held
fixed.

The fit is a ridge-penalised logistic regression by Newton's method (IRLS; the penalty ``ridge * |beta|^2 / 2``
spares the intercept and keeps separable data finite). Frames within a run are strongly correlated, so the 95 %
intervals that rank and plot the effects are a **cluster bootstrap over runs** (runs resampled with replacement,
percentile intervals); the Wald interval from the inverse Hessian treats frames as independent and is given beside
it for reference only (it is too narrow when frames are correlated).

Two checks go with every fit. **Collinearity**: the variance inflation factor of every predictor (VIF_j, the j-th
diagonal element of the inverse correlation matrix of the predictors: 1 / (1 - R^2_j) of predictor j regressed on
the others) and the condition number of the standardised design (sqrt of the largest over the smallest eigenvalue
of that correlation matrix; Belsley, Kuh & Welsch 1980); predictors with VIF above :data:`VIF_FLAG` or in a pair
correlated beyond :data:`CORRELATION_FLAG` are flagged: their separate coefficients, and their order against each
other, are not identified by the data. **Stability of the ranking**: in every bootstrap resample the statistic with
the largest |coefficient| is counted; ``first_share`` is the fraction of resamples in which each ranks first.

Camera motion (:data:`MOTION_FEATURES`, from the ground truth by :func:`harness.traj.motion.camera_motion`) enters
as covariates beside the appearance statistics where a run's sequence has ground truth (:func:`with_motion`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import expit
from scipy.stats import norm

from harness.appearance.names import PAPER_STATISTICS
from harness.errors import ExperimentError, TrajectoryError
from harness.traj.motion import camera_motion
from harness.types.trajectory import Trajectory

#: The statistics used as features by default (frames.csv columns written by harness.run): the paper's.
FEATURES: tuple[str, ...] = PAPER_STATISTICS
#: Camera-motion covariates per frame, from the ground-truth poses: rotation rate (deg/s) and speed (m/s).
MOTION_FEATURES: tuple[str, ...] = ("rotation_rate_deg_s", "speed_m_s")
#: A predictor whose variance inflation factor exceeds this is flagged as collinear (a common rule: 5; 10 is lax).
VIF_FLAG = 5.0
#: A pair of predictors correlated beyond this (|Pearson r| over the rows) is flagged.
CORRELATION_FLAG = 0.8
DEFAULT_HORIZON = 5
DEFAULT_WINDOW = 5
DEFAULT_RIDGE = 1.0
DEFAULT_BOOTSTRAP = 1000
#: Fewest frames of the rarer class (losses, or frames that stay tracked) per statistic for a fit: the usual
#: ten events per variable. Below it the coefficients are set by the ridge and the bootstrap, not by the data.
MIN_EVENTS_PER_STATISTIC = 10


@dataclass(frozen=True)
class RunTable:
    """One run's frames: ``tracked`` (bool, valid pose) and the statistics (float, NaN where empty), in fed order."""

    run_id: str
    tracked: np.ndarray
    stats: dict[str, np.ndarray]
    timestamps_s: np.ndarray | None = None  # (N,) seconds, the dataset's clock; None when not known


@dataclass
class Design:
    """Rows of the regression: raw features (n, p), labels (n,), and the run index (cluster) of every row."""

    features: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray
    cluster: np.ndarray
    run_ids: list[str]
    n_dropped_nan: int = 0

    @property
    def n_rows(self) -> int:
        return len(self.y)


@dataclass(frozen=True)
class LogisticFit:
    """Coefficients (intercept first), the penalised Hessian at the optimum and the convergence facts."""

    beta: np.ndarray
    hessian: np.ndarray
    converged: bool
    n_iter: int
    log_likelihood: float


@dataclass
class Effect:
    """One statistic's standardised coefficient with its intervals (log-odds per SD) and per-unit slope."""

    statistic: str
    rank: int
    coef: float
    ci_low: float
    ci_high: float
    wald_low: float
    wald_high: float
    se_wald: float
    per_unit: float  # coef / SD of the raw feature: log-odds per unit of the statistic (window mean)
    sd: float
    mean: float
    odds_ratio: float
    excludes_zero: bool
    vif: float = math.nan  # variance inflation factor among the model's predictors
    first_share: float = math.nan  # fraction of bootstrap resamples in which this statistic ranks first


@dataclass
class LossModel:
    """The fitted model and what it was fitted on (``loss_model.json``)."""

    horizon: int
    window: int
    ridge: float
    n_runs: int
    n_rows: int
    n_events: int
    n_dropped_nan: int
    intercept: float
    effects: list[Effect]
    interval: str
    n_bootstrap: int
    n_bootstrap_used: int
    converged: bool
    correlation: dict[str, dict[str, float]] = field(default_factory=dict)
    condition_number: float = math.nan
    collinear: list[str] = field(default_factory=list)  # predictors flagged (VIF or a correlated pair)
    correlated_pairs: list[tuple[str, str, float]] = field(default_factory=list)  # |r| > CORRELATION_FLAG
    note: str = ""

    def ranking(self) -> list[str]:
        return [e.statistic for e in sorted(self.effects, key=lambda e: e.rank)]

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["ranking"] = self.ranking()
        return out


# -- rows ----------------------------------------------------------------------------------------------------


def loss_labels(tracked: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """(at_risk, positive) per frame: at risk = tracked at t with ``horizon`` frames after it; positive = at risk
    and some frame of t+1..t+horizon not tracked."""
    if horizon < 1:
        raise ExperimentError(f"horizon must be >= 1 frame, got {horizon}", field="horizon")
    tr = np.asarray(tracked, dtype=bool)
    n = len(tr)
    at_risk = np.zeros(n, dtype=bool)
    positive = np.zeros(n, dtype=bool)
    if n <= horizon:
        return at_risk, positive
    lost = (~tr).astype(np.int64)
    csum = np.concatenate([[0], np.cumsum(lost)])
    t = np.arange(n - horizon)
    ahead = csum[t + horizon + 1] - csum[t + 1]  # untracked frames among t+1..t+horizon
    at_risk[t] = tr[t]
    positive[t] = tr[t] & (ahead > 0)
    return at_risk, positive


def window_means(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of ``values`` over frames t-window..t for every t (clipped at 0; NaN ignored; NaN if all NaN)."""
    if window < 0:
        raise ExperimentError(f"window must be >= 0 frames, got {window}", field="window")
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v)
    s = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    c = np.concatenate([[0], np.cumsum(ok)])
    t = np.arange(len(v))
    lo = np.maximum(t - window, 0)
    count = c[t + 1] - c[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (s[t + 1] - s[lo]) / np.maximum(count, 1), np.nan)


def build_design(
    runs: Sequence[RunTable], features: Sequence[str] = FEATURES, horizon: int = DEFAULT_HORIZON,
    window: int = DEFAULT_WINDOW,
) -> Design:
    """Stack the at-risk frames of every run; rows with a feature NaN over the whole window are dropped (counted)."""
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    cs: list[np.ndarray] = []
    ids: list[str] = []
    dropped = 0
    for run in runs:
        missing = [f for f in features if f not in run.stats]
        if missing:
            raise ExperimentError(f"run {run.run_id} has no column {missing[0]}", field="features",
                                  expected=", ".join(features))
        at_risk, positive = loss_labels(run.tracked, horizon)
        if not at_risk.any():
            continue
        x = np.column_stack([window_means(run.stats[f], window) for f in features])[at_risk]
        y = positive[at_risk]
        keep = np.isfinite(x).all(axis=1)
        dropped += int((~keep).sum())
        if not keep.any():
            continue
        xs.append(x[keep])
        ys.append(y[keep].astype(np.float64))
        cs.append(np.full(int(keep.sum()), len(ids)))
        ids.append(run.run_id)
    p = len(features)
    return Design(
        features=tuple(features),
        x=np.vstack(xs) if xs else np.zeros((0, p)),
        y=np.concatenate(ys) if ys else np.zeros(0),
        cluster=np.concatenate(cs) if cs else np.zeros(0, dtype=np.int64),
        run_ids=ids,
        n_dropped_nan=dropped,
    )


def read_run_table(run_dir: Path, run_id: str | None = None) -> RunTable:
    """A run directory's frames.csv as a :class:`RunTable` (tracked = ``pose_valid`` 1; every other numeric
    column as a statistic). ExperimentError when the file or its ``pose_valid`` column is missing."""
    from harness.run.folder import RunFolder

    folder = RunFolder(Path(run_dir))
    path = folder.frames_path
    try:
        table = folder.frames(poses=False)
    except TrajectoryError as exc:
        raise ExperimentError(exc.message, file=path, field=exc.field) from None
    if table.reported_valid is None:
        raise ExperimentError("column 'pose_valid' is missing", file=path, field="pose_valid")
    tracked = table.reported_valid
    stats = {"n_tracked_points": table.n_tracked_points, "process_ms": table.process_ms, **table.extra}
    return RunTable(run_id=run_id or Path(run_dir).name, tracked=tracked, stats=stats, timestamps_s=table.timestamps_s)


def with_motion(run: RunTable, reference: Trajectory) -> RunTable:
    """``run`` with :data:`MOTION_FEATURES` added from ``reference`` (ground truth, world-from-camera) at its frame
    times; ExperimentError when the run has no timestamps or none of its frames lies inside the reference."""
    if run.timestamps_s is None:
        raise ExperimentError(f"run {run.run_id} has no frame timestamps for the camera motion", field="timestamp")
    motion = camera_motion(reference, run.timestamps_s)
    if not np.isfinite(motion.speed_m_s).any():
        raise ExperimentError(f"run {run.run_id}: no frame time lies inside the ground truth's "
                              f"{reference.timestamps_s[0]:.3f}..{reference.timestamps_s[-1]:.3f} s",
                              field="timestamp")  # fmt: skip
    extra = {"rotation_rate_deg_s": motion.rotation_rate_deg_s, "speed_m_s": motion.speed_m_s}
    return RunTable(run.run_id, run.tracked, {**run.stats, **extra}, run.timestamps_s)


# -- collinearity --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Collinearity:
    """VIF per predictor, the condition number of the standardised design, the correlated pairs, the flagged."""

    vif: dict[str, float]
    condition_number: float
    correlated_pairs: list[tuple[str, str, float]]
    flagged: list[str]
    correlation: dict[str, dict[str, float]]


def collinearity(x: np.ndarray, features: Sequence[str]) -> Collinearity:
    """The collinearity of the columns of ``x`` (n, p): VIF_j = [R^-1]_jj of their correlation matrix R (inf when R
    is singular), condition number sqrt(max/min eigenvalue of R), pairs with |r| > :data:`CORRELATION_FLAG`, and
    the predictors flagged by either (in ``features`` order). A constant column has correlation 0 with the others."""
    x = np.asarray(x, dtype=np.float64)
    p = len(features)
    if x.shape[0] > 1 and p > 1:
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = np.corrcoef(x, rowvar=False)
        corr = np.where(np.isfinite(corr), corr, 0.0)
        np.fill_diagonal(corr, 1.0)
    else:
        corr = np.eye(p)
    eig = np.linalg.eigvalsh(corr)
    condition = float(math.sqrt(eig[-1] / eig[0])) if eig[0] > 1e-12 * max(eig[-1], 1.0) else math.inf
    if math.isfinite(condition):
        vif_values = np.diag(np.linalg.inv(corr))
    else:
        vif_values = np.full(p, math.inf)
    vif = {f: float(v) for f, v in zip(features, vif_values)}
    pairs = [(features[i], features[k], float(corr[i, k])) for i in range(p) for k in range(i + 1, p)
             if abs(corr[i, k]) > CORRELATION_FLAG]  # fmt: skip
    in_pair = {f for a, b, _ in pairs for f in (a, b)}
    flagged = [f for f in features if vif[f] > VIF_FLAG or f in in_pair]
    correlation = {a: {b: float(corr[i, k]) for k, b in enumerate(features)} for i, a in enumerate(features)}
    return Collinearity(vif, condition, pairs, flagged, correlation)


def first_shares(boot: np.ndarray, features: Sequence[str]) -> dict[str, float]:
    """Per statistic, the fraction of bootstrap coefficient vectors ``boot`` (B, 1 + p; intercept first) in which
    its |coefficient| is the largest; NaN for every statistic without resamples."""
    if len(boot) == 0:
        return {f: math.nan for f in features}
    top = np.argmax(np.abs(boot[:, 1:]), axis=1)
    counts = np.bincount(top, minlength=len(features))
    return {f: float(c / len(boot)) for f, c in zip(features, counts)}


# -- fitting -------------------------------------------------------------------------------------------------


def _penalised_loglik(eta: np.ndarray, y: np.ndarray, beta: np.ndarray, ridge: float) -> float:
    """sum(y eta - log(1 + e^eta)) - ridge |beta[1:]|^2 / 2 (log(1 + e^eta) computed stably)."""
    return float(y @ eta - np.logaddexp(0.0, eta).sum()) - 0.5 * ridge * float(beta[1:] @ beta[1:])


def fit_logistic(
    x: np.ndarray, y: np.ndarray, ridge: float = DEFAULT_RIDGE, beta0: np.ndarray | None = None,
    max_iter: int = 100, tol: float = 1e-9,
) -> LogisticFit:
    """Maximise sum(y eta - log(1 + e^eta)) - ridge |beta[1:]|^2 / 2 with eta = beta0 + x beta by Newton's
    method with step halving. ``x`` (n, p) without the intercept column. Returns the Hessian of the negative
    penalised log-likelihood at the optimum (its inverse is the Wald covariance)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n, p = x.shape
    x1 = np.column_stack([np.ones(n), x])
    penalty = np.full(p + 1, float(ridge))
    penalty[0] = 0.0
    if beta0 is not None:
        beta = np.array(beta0, dtype=np.float64)
    else:
        rate = min(max(float(y.mean()), 1e-6), 1 - 1e-6) if n else 0.5
        beta = np.zeros(p + 1)
        beta[0] = math.log(rate / (1 - rate))
    eta = x1 @ beta
    current = _penalised_loglik(eta, y, beta, ridge)
    converged = False
    n_iter = 0
    for _ in range(max_iter):
        n_iter += 1
        mu = expit(eta)
        grad = x1.T @ (y - mu) - penalty * beta
        hessian = (x1 * (mu * (1.0 - mu))[:, None]).T @ x1 + np.diag(penalty)
        try:
            step = np.linalg.solve(hessian, grad)
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(hessian, grad, rcond=None)[0]
        scale = 1.0
        while True:  # the penalised log-likelihood is concave: halving is a safeguard, rarely taken
            trial = beta + scale * step
            eta_trial = x1 @ trial
            value = _penalised_loglik(eta_trial, y, trial, ridge)
            if value >= current - 1e-12 or scale < 1e-8:
                break
            scale *= 0.5
        beta, eta, current = trial, eta_trial, value
        if float(np.max(np.abs(scale * step))) < tol:
            converged = True
            break
    mu = expit(eta)
    hessian = (x1 * (mu * (1.0 - mu))[:, None]).T @ x1 + np.diag(penalty)
    return LogisticFit(beta=beta, hessian=hessian, converged=converged, n_iter=n_iter, log_likelihood=current)


def fit_loss_model(
    design: Design, ridge: float = DEFAULT_RIDGE, n_bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0,
    horizon: int = DEFAULT_HORIZON, window: int = DEFAULT_WINDOW,
) -> LossModel:
    """Standardise, fit, and bound every coefficient by a cluster bootstrap over runs (percentile 95 %).

    Raises ExperimentError when there is nothing to fit (no at-risk rows, or no loss / no non-loss event)."""
    n_events = int(design.y.sum())
    rarer = min(n_events, design.n_rows - n_events)
    needed = MIN_EVENTS_PER_STATISTIC * len(design.features)
    if rarer < needed:
        raise ExperimentError(
            f"no loss model: {design.n_rows} at-risk frames with {n_events} losses within {horizon} frames "
            f"in {len(design.run_ids)} run(s); the rarer outcome has {rarer} frames, fewer than the {needed} "
            f"needed for {len(design.features)} statistics",
            field="loss_model",
            hint="more or longer runs, with both tracked stretches that end in a loss and stretches that stay tracked",
        )
    mean = design.x.mean(axis=0)
    sd = design.x.std(axis=0)
    sd = np.where(sd > 0, sd, 1.0)
    z = (design.x - mean) / sd
    full = fit_logistic(z, design.y, ridge)
    try:
        cov = np.linalg.inv(full.hessian)
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        se = np.full(len(full.beta), np.nan)
    boot = _cluster_bootstrap(z, design.y, design.cluster, ridge, n_bootstrap, seed, full.beta)
    q = norm.ppf(0.975)
    n_clusters = len(design.run_ids)
    if len(boot) >= 20 and n_clusters >= 2:
        lo, hi = np.percentile(boot, [2.5, 97.5], axis=0)
        interval = f"cluster bootstrap over {n_clusters} runs ({len(boot)} resamples, percentile 95 %)"
    else:
        lo, hi = full.beta - q * se, full.beta + q * se
        interval = "Wald 95 % from the inverse Hessian (too few runs for a bootstrap: frames treated as independent)"
    order = np.argsort(-np.abs(full.beta[1:]), kind="stable")
    ranks = np.empty(len(order), dtype=int)
    ranks[order] = np.arange(1, len(order) + 1)
    check = collinearity(design.x, design.features)
    shares = first_shares(boot, design.features)
    effects = []
    for j, name in enumerate(design.features):
        b = float(full.beta[j + 1])
        effects.append(Effect(
            statistic=name, rank=int(ranks[j]), coef=b, ci_low=float(lo[j + 1]), ci_high=float(hi[j + 1]),
            wald_low=float(b - q * se[j + 1]), wald_high=float(b + q * se[j + 1]), se_wald=float(se[j + 1]),
            per_unit=float(b / sd[j]), sd=float(sd[j]), mean=float(mean[j]), odds_ratio=float(math.exp(b)),
            excludes_zero=bool(lo[j + 1] > 0 or hi[j + 1] < 0), vif=check.vif[name], first_share=shares[name],
        ))
    return LossModel(
        horizon=horizon, window=window, ridge=ridge, n_runs=n_clusters, n_rows=design.n_rows, n_events=n_events,
        n_dropped_nan=design.n_dropped_nan, intercept=float(full.beta[0]),
        effects=sorted(effects, key=lambda e: e.rank), interval=interval, n_bootstrap=n_bootstrap,
        n_bootstrap_used=len(boot), converged=full.converged, correlation=check.correlation,
        condition_number=check.condition_number, collinear=check.flagged, correlated_pairs=check.correlated_pairs,
    )


def _cluster_bootstrap(
    z: np.ndarray, y: np.ndarray, cluster: np.ndarray, ridge: float, n_boot: int, seed: int, start: np.ndarray
) -> np.ndarray:
    """Coefficients refitted on runs drawn with replacement; resamples with no event (or only events) skipped."""
    ids = np.unique(cluster)
    if len(ids) < 2 or n_boot <= 0:
        return np.zeros((0, z.shape[1] + 1))
    rows_of = [np.flatnonzero(cluster == c) for c in ids]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_boot):
        pick = rng.integers(0, len(ids), len(ids))
        rows = np.concatenate([rows_of[i] for i in pick])
        yb = y[rows]
        if yb.sum() == 0 or yb.sum() == len(yb):
            continue
        out.append(fit_logistic(z[rows], yb, ridge, beta0=start, max_iter=50, tol=1e-7).beta)
    return np.array(out) if out else np.zeros((0, z.shape[1] + 1))


def loss_model_from_runs(
    runs: Sequence[RunTable], features: Sequence[str] = FEATURES, horizon: int = DEFAULT_HORIZON,
    window: int = DEFAULT_WINDOW, ridge: float = DEFAULT_RIDGE, n_bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0,
) -> LossModel:
    """:func:`build_design` then :func:`fit_loss_model`."""
    design = build_design(runs, features, horizon, window)
    return fit_loss_model(design, ridge=ridge, n_bootstrap=n_bootstrap, seed=seed, horizon=horizon, window=window)
