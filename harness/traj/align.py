"""Alignment of an estimate onto a reference: Umeyama SE(3) / Sim(3), origin, first-N poses, 4-DoF position + yaw.

Every alignment returns a :class:`Sim3` ``T`` with ``p_ref ~= T(p_est) = scale * R @ p_est + t`` (the scale maps the
estimate onto the reference, as evo's ``align(..., correct_scale=True)``), and :meth:`Sim3.apply` returns the
transformed estimate (positions scaled, rotated and shifted; orientations rotated by R). Nothing is mutated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from harness.errors import TrajectoryError
from harness.traj import quat
from harness.traj.modes import AlignMode
from harness.types.trajectory import Trajectory


@dataclass(frozen=True)
class Sim3:
    """``x -> scale * rotation @ x + translation``; rotation (3,3), translation (3,) metres, scale > 0."""

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0

    @classmethod
    def identity(cls) -> Sim3:
        return cls()

    def matrix(self) -> np.ndarray:
        """4x4 ``[[s R, t], [0, 1]]``."""
        m = np.eye(4)
        m[:3, :3] = self.scale * np.asarray(self.rotation)
        m[:3, 3] = self.translation
        return m

    def apply_points(self, points: np.ndarray) -> np.ndarray:
        """(N,3) points transformed."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1] != 3:
            return self.scale * (p @ np.asarray(self.rotation).T) + self.translation
        return quat.apply_matrix(self.scale * np.asarray(self.rotation), p) + self.translation

    def apply(self, traj: Trajectory) -> Trajectory:
        """The trajectory moved by this transformation (positions scaled first, as evo does); orientations are
        returned normalised."""
        if not len(traj):
            return traj
        q_r = Rotation.from_matrix(self.rotation).as_quat()
        q = quat.mul(q_r, quat.normalize(traj.quat_xyzw))
        return Trajectory(traj.timestamps_s, self.apply_points(traj.positions), q)

    def to_dict(self) -> dict[str, object]:
        return {
            "scale": float(self.scale),
            "rotation": np.asarray(self.rotation).tolist(),
            "translation": np.asarray(self.translation).tolist(),
        }


def umeyama(
    x: np.ndarray, y: np.ndarray, with_scale: bool = False, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares ``R, t, c`` minimising ``sum w_i |y_i - (c R x_i + t)|^2`` for (N,m) point sets.

    Umeyama, "Least-squares estimation of transformation parameters between two point patterns", IEEE PAMI 1991:
    means eq. 34-35, variance eq. 36, covariance eq. 38, S eq. 43, rotation eq. 40, scale eq. 42, translation eq. 41.
    Same rank test and reflection handling as evo's ``umeyama_alignment``. ``x`` is the estimate, ``y`` the reference.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2:
        raise TrajectoryError(f"alignment needs two (N,m) point sets of equal shape, got {x.shape} and {y.shape}")
    n, m = x.shape
    if weights is None:
        w = np.full(n, 1.0 / n)
    else:
        w = np.asarray(weights, dtype=np.float64).reshape(n)
        if np.any(w < 0) or not np.isfinite(w).all() or w.sum() <= 0:
            raise TrajectoryError("alignment weights must be finite, non-negative and not all zero")
        w = w / w.sum()
    mean_x = w @ x
    mean_y = w @ y
    xc = x - mean_x
    yc = y - mean_y
    sigma_x = float(w @ np.einsum("ij,ij->i", xc, xc))
    cov = (yc * w[:, None]).T @ xc
    u, d, vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < m - 1:
        raise TrajectoryError(
            "Umeyama alignment is degenerate: the matched positions are constant or collinear",
            hint="the estimate or the reference barely moves in the matched span: use more poses (eval traj also "
                 "offers --align none or --align origin)",
        )
    s = np.eye(m)
    if np.linalg.det(u) * np.linalg.det(vt) < 0.0:
        s[m - 1, m - 1] = -1.0
    r = u @ s @ vt
    c = float(np.trace(np.diag(d) @ s) / sigma_x) if with_scale else 1.0
    t = mean_y - c * (r @ mean_x)
    return r, t, c


def align_umeyama(
    ref: Trajectory, est: Trajectory, with_scale: bool, n_first: int | None = None, weights: np.ndarray | None = None
) -> Sim3:
    """SE(3) (``with_scale=False``) or Sim(3) alignment of matched ``est`` onto ``ref`` on positions, optionally
    using only the first ``n_first`` poses."""
    _check_matched(ref, est)
    sl = slice(None) if not n_first or n_first < 0 else slice(0, n_first)
    r, t, c = umeyama(est.positions[sl], ref.positions[sl], with_scale, None if weights is None else weights[sl])
    return Sim3(r, t, c)


def align_scale_only(ref: Trajectory, est: Trajectory, n_first: int | None = None) -> Sim3:
    """Only the Umeyama scale (evo's ``correct_only_scale``): ``x -> c x``."""
    c = align_umeyama(ref, est, True, n_first).scale
    return Sim3(np.eye(3), np.zeros(3), c)


def align_origin(ref: Trajectory, est: Trajectory) -> Sim3:
    """Rigid transform putting the first estimate pose onto the first reference pose (evo ``align_origin``)."""
    _check_matched(ref, est)
    r_ref = Rotation.from_quat(ref.quat_xyzw[0]).as_matrix()
    r_est = Rotation.from_quat(est.quat_xyzw[0]).as_matrix()
    r = r_ref @ r_est.T
    return Sim3(r, ref.positions[0] - r @ est.positions[0], 1.0)


def align_posyaw(
    ref: Trajectory | np.ndarray,
    est: Trajectory | np.ndarray,
    with_scale: bool = False,
    n_first: int | None = None,
    weights: np.ndarray | None = None,
) -> Sim3:
    """4-DoF alignment (translation + rotation about z, gravity along z), or 5-DoF with ``with_scale``.

    Closed form: yaw = atan2(sum(x_c × y_c)_z, sum(x_c · y_c)_xy) on centred points, then the scale
    sum(y_c · R x_c) / sum(|x_c|^2) and t = mean_y - s R mean_x. Accepts trajectories or (N,3) positions.
    """
    x = est.positions if isinstance(est, Trajectory) else np.asarray(est, dtype=np.float64)
    y = ref.positions if isinstance(ref, Trajectory) else np.asarray(ref, dtype=np.float64)
    if x.shape != y.shape:
        raise TrajectoryError(f"alignment needs matched positions, got {x.shape} and {y.shape}")
    if n_first and n_first > 0:
        x, y = x[:n_first], y[:n_first]
        weights = None if weights is None else weights[:n_first]
    w = np.full(len(x), 1.0 / len(x)) if weights is None else np.asarray(weights, float) / np.sum(weights)
    mx, my = w @ x, w @ y
    xc, yc = x - mx, y - my
    sin = float(w @ (xc[:, 0] * yc[:, 1] - xc[:, 1] * yc[:, 0]))
    cos = float(w @ (xc[:, 0] * yc[:, 0] + xc[:, 1] * yc[:, 1]))
    if abs(sin) < 1e-15 and abs(cos) < 1e-15:
        raise TrajectoryError("yaw alignment is degenerate: no horizontal motion in the matched span",
                              hint="use more poses or --align sim3")
    yaw = np.arctan2(sin, cos)
    r = Rotation.from_euler("z", yaw).as_matrix()
    s = 1.0
    if with_scale:
        denom = float(w @ np.einsum("ij,ij->i", xc, xc))
        s = float(w @ np.einsum("ij,ij->i", yc, xc @ r.T)) / denom if denom > 0 else 1.0
    return Sim3(r, my - s * (r @ mx), s)


def align(ref: Trajectory, est: Trajectory, mode: AlignMode | str, n_first: int | None = None) -> Sim3:
    """The alignment ``mode`` of matched ``est`` onto ``ref`` (``n_first``: use only the first N poses)."""
    mode = AlignMode(mode)
    if mode is AlignMode.none:
        return Sim3.identity()
    if mode is AlignMode.se3:
        return align_umeyama(ref, est, False, n_first)
    if mode is AlignMode.sim3:
        return align_umeyama(ref, est, True, n_first)
    if mode is AlignMode.scale:
        return align_scale_only(ref, est, n_first)
    if mode is AlignMode.posyaw:
        return align_posyaw(ref, est, False, n_first)
    return align_origin(ref, est)


def _check_matched(ref: Trajectory, est: Trajectory) -> None:
    if len(ref) != len(est):
        raise TrajectoryError(f"alignment needs matched trajectories, got {len(ref)} and {len(est)} poses")
    if len(ref) == 0:
        raise TrajectoryError("cannot align empty trajectories")
