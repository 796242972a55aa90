"""Error metrics on matched (and already aligned) trajectories: APE, RPE, KITTI relative errors, statistics.

Conventions follow evo 1.38: APE translation error = |p_est - p_ref|; APE rotation = angle of R_est^-1 R_ref;
RPE error pose E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) (Q reference, P estimate; TUM RGB-D benchmark notation), with
the index pairs chosen on the estimate (evo's default) by frame delta or by path distance. Statistics: rmse, mean,
median, std (population, ddof=0), min, max, sse. All vectorised over poses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from harness.errors import TrajectoryError
from harness.traj import quat
from harness.traj.modes import DeltaUnit
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class Stats:
    """Summary of an error array (same unit as the errors)."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    sse: float

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def stats(errors: np.ndarray) -> Stats:
    """rmse, mean, median, std (population), min, max, sse of ``errors`` (evo's ``get_all_statistics``)."""
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if e.size == 0:
        raise TrajectoryError("no errors to summarise (zero matched poses or pairs)")
    sq = np.power(e, 2)
    return Stats(
        rmse=float(np.sqrt(np.mean(sq))),
        mean=float(np.mean(e)),
        median=float(np.median(e)),
        std=float(np.std(e)),
        min=float(np.min(e)),
        max=float(np.max(e)),
        sse=float(np.sum(sq)),
    )


def ape_translation(ref: Trajectory, est: Trajectory) -> np.ndarray:
    """(N,) |p_est - p_ref| in metres."""
    _check(ref, est)
    return np.linalg.norm(est.positions - ref.positions, axis=1)


def ape_rotation_deg(ref: Trajectory, est: Trajectory) -> np.ndarray:
    """(N,) rotation angle of R_est^-1 R_ref in degrees."""
    _check(ref, est)
    return np.rad2deg(quat.angle(quat.mul(quat.conj(quat.normalize(est.quat_xyzw)), quat.normalize(ref.quat_xyzw))))


def rpe_pairs(
    est: Trajectory,
    delta: float = 1,
    unit: DeltaUnit | str = DeltaUnit.frames,
    all_pairs: bool = False,
    rel_tol: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) for the RPE, chosen on ``est``'s poses with evo's rules.

    frames: consecutive = (0, d), (d, 2d), ...; all pairs = (i, i + d) for every i. metres: consecutive = from the
    last chosen pose, the first pose whose accumulated step length reaches ``delta``; all pairs = for every i, the
    j > i whose path distance from i is closest to ``delta`` (the first on ties), kept if within
    ``delta * rel_tol``. Raises TrajectoryError when no pair exists.
    """
    unit = DeltaUnit(unit)
    n = len(est)
    if delta <= 0:
        raise TrajectoryError(f"RPE delta must be positive, got {delta}", field="delta")
    if unit is DeltaUnit.frames:
        if float(delta) != int(delta):
            raise TrajectoryError(f"RPE delta in frames must be an integer, got {delta}", field="delta")
        d = int(delta)
        if all_pairs:
            i = np.arange(max(n - d, 0))
            j = i + d
        else:
            ids = np.arange(0, n, d)
            i, j = ids[:-1], ids[1:]
    elif all_pairs:
        i, j = _path_pairs_all(est.distances_m(), float(delta), float(delta) * rel_tol)
    else:
        i, j = _path_pairs_consecutive(est.step_lengths_m(), float(delta))
    if len(i) == 0:
        raise TrajectoryError(
            f"RPE delta = {delta} ({unit.value}) gives no pose pairs among {n} matched poses",
            field="delta",
            hint="use a smaller --delta",
        )
    return i.astype(np.int64), j.astype(np.int64)


def _path_pairs_consecutive(steps: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """evo ``filter_pairs_by_path`` (consecutive): restart the accumulated length at each chosen pose.

    Loops once per chosen pair (not per pose); each step sums the step lengths from the last chosen pose with a
    sequential cumulative sum, so the threshold test is evaluated on exactly evo's floating-point sums.
    """
    dist = np.concatenate(([0.0], np.cumsum(steps)))
    ids = [0]
    n = len(dist)
    cur = 0
    while True:
        guess = int(np.searchsorted(dist, dist[cur] + delta, side="left"))
        hi = min(n, guess + 3)
        local = np.cumsum(steps[cur:hi - 1]) if hi - 1 > cur else np.zeros(0)
        hit = np.flatnonzero(local >= delta)
        if len(hit) == 0:
            if hi >= n:
                break
            local = np.cumsum(steps[cur:])
            hit = np.flatnonzero(local >= delta)
            if len(hit) == 0:
                break
        cur = cur + int(hit[0]) + 1
        ids.append(cur)
    arr = np.asarray(ids)
    return arr[:-1], arr[1:]


def _path_pairs_all(dist: np.ndarray, delta: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """evo ``filter_pairs_by_path`` (all pairs), vectorised: for every i the argmin over j > i of
    |(d_j - d_i) - delta| (first index on ties), kept if <= tol. ``dist`` is non-decreasing, so the minimum lies at
    the crossing; a few candidates around it (mapped to the start of their plateau of equal distances) are checked
    with evo's exact expression."""
    n = len(dist)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i = np.arange(n - 1)
    k = np.searchsorted(dist, dist[i] + delta, side="left")
    cands = np.stack([k - 2, k - 1, k, k + 1], axis=1)
    cands = np.clip(cands, (i + 1)[:, None], n - 1)
    starts = np.searchsorted(dist, dist[cands], side="left")
    cands = np.maximum(starts, (i + 1)[:, None])
    err = np.abs((dist[cands] - dist[i][:, None]) - delta)
    best = err.min(axis=1)
    is_best = err == best[:, None]
    j = np.where(is_best, cands, n).min(axis=1)
    keep = best <= tol
    return i[keep], j[keep]


@dataclass(frozen=True)
class RpeErrors:
    """Per pair: translation error (metres) and rotation angle (degrees) of E_ij, with the pair indices."""

    i: np.ndarray
    j: np.ndarray
    translation_m: np.ndarray
    rotation_deg: np.ndarray


def rpe(ref: Trajectory, est: Trajectory, i: np.ndarray, j: np.ndarray) -> RpeErrors:
    """Relative pose errors of the pairs (i, j) on matched ``ref`` and ``est`` (see module docstring)."""
    _check(ref, est)
    qq, qp = quat.normalize(ref.quat_xyzw), quat.normalize(est.quat_xyzw)
    qq_i_inv, qp_i_inv = quat.conj(qq[i]), quat.conj(qp[i])
    qq_rel = quat.mul(qq_i_inv, qq[j])
    qp_rel = quat.mul(qp_i_inv, qp[j])
    tq_rel = quat.rotate(qq_i_inv, ref.positions[j] - ref.positions[i])
    tp_rel = quat.rotate(qp_i_inv, est.positions[j] - est.positions[i])
    # E = Q_rel^-1 P_rel: rotation Rq_rel^T Rp_rel, translation Rq_rel^T (tp_rel - tq_rel)
    qq_rel_inv = quat.conj(qq_rel)
    e_t = quat.rotate(qq_rel_inv, tp_rel - tq_rel)
    e_r = quat.angle(quat.mul(qq_rel_inv, qp_rel))
    return RpeErrors(i, j, np.linalg.norm(e_t, axis=1), np.rad2deg(e_r))


@dataclass(frozen=True)
class KittiErrors:
    """KITTI odometry relative errors: for each sub-trajectory length (m), the mean translation error in % of the
    length and the mean rotation error in deg per 100 m, over segments starting every ``step_frames`` frames."""

    lengths_m: tuple[float, ...]
    n_segments: tuple[int, ...]
    t_err_pct: tuple[float, ...]
    r_err_deg_per_100m: tuple[float, ...]
    t_err_pct_mean: float
    r_err_deg_per_100m_mean: float

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


KITTI_LENGTHS_M: tuple[float, ...] = (100, 200, 300, 400, 500, 600, 700, 800)


def kitti_relative_errors(
    ref: Trajectory, est: Trajectory, lengths_m: tuple[float, ...] = KITTI_LENGTHS_M, step_frames: int = 10
) -> KittiErrors:
    """KITTI devkit ``calcSequenceErrors`` vectorised: for first frames 0, step, 2 step, ... and each length L, the
    last frame is the first whose reference path distance exceeds d_first + L; error pose = (Q_f^-1 Q_l)^-1
    (P_f^-1 P_l); t_err = |t(E)| / L, r_err = angle(E) / L. Means are over all segments of all lengths (devkit)."""
    _check(ref, est)
    dist = ref.distances_m()
    first = np.arange(0, len(ref), step_frames)
    all_t, all_r, per_t, per_r, counts = [], [], [], [], []
    for length in lengths_m:
        last = np.searchsorted(dist, dist[first] + length, side="right")
        ok = last < len(ref)
        f, lst = first[ok], last[ok]
        if len(f):
            e = rpe(ref, est, f, lst)
            t_pct = e.translation_m / length * 100.0
            r_100 = e.rotation_deg / length * 100.0
            all_t.append(t_pct)
            all_r.append(r_100)
            per_t.append(float(t_pct.mean()))
            per_r.append(float(r_100.mean()))
        else:
            per_t.append(float("nan"))
            per_r.append(float("nan"))
        counts.append(len(f))
    if not all_t:
        raise TrajectoryError(
            f"the reference path ({dist[-1]:.1f} m) is shorter than the shortest KITTI length {min(lengths_m)} m",
            hint="the KITTI lengths are the benchmark's (100..800 m): score a longer path, or leave the KITTI errors "
                 "out",
        )
    t_all, r_all = np.concatenate(all_t), np.concatenate(all_r)
    return KittiErrors(tuple(float(x) for x in lengths_m), tuple(counts), tuple(per_t), tuple(per_r),
                       float(t_all.mean()), float(r_all.mean()))


def _check(ref: Trajectory, est: Trajectory) -> None:
    if len(ref) != len(est):
        raise TrajectoryError(f"metrics need matched trajectories, got {len(ref)} and {len(est)} poses")
