"""Vectorised unit-quaternion algebra (x, y, z, w order), elementwise numpy only (no per-pose Python, no BLAS
calls, which are slow for (N,3)x(3,3) products on a busy machine)."""

from __future__ import annotations

import numpy as np


def normalize(q: np.ndarray) -> np.ndarray:
    """(N,4) quaternions scaled to unit norm."""
    q = np.asarray(q, dtype=np.float64)
    return q / norm(q)[..., None]


def conj(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (rotation b first, then a); broadcasts over leading dimensions."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack((
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ), axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), axis=-1)


def norm(v: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norm of (..., 3) or (..., 4) arrays."""
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (N,3) vectors by unit quaternions (N,4) (or one quaternion): v + 2w (u x v) + 2 u x (u x v)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * cross(u, v)
    return v + w * t + cross(u, t)


def angle(q: np.ndarray) -> np.ndarray:
    """Rotation angle in [0, pi] of unit quaternions, radians (2 atan2(|xyz|, |w|), accurate near 0 and pi)."""
    q = np.asarray(q, dtype=np.float64)
    return 2.0 * np.arctan2(norm(q[..., :3]), np.abs(q[..., 3]))


def apply_matrix(r: np.ndarray, points: np.ndarray) -> np.ndarray:
    """One (3,3) matrix applied to (N,3) points, as three elementwise column updates."""
    p = np.asarray(points, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    return p[:, 0:1] * r[:, 0] + p[:, 1:2] * r[:, 1] + p[:, 2:3] * r[:, 2]


def slerp(q0: np.ndarray, q1: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions (N,4) at ``frac`` (N,) in [0, 1], shortest arc."""
    q0 = normalize(q0)
    rel = mul(conj(q0), normalize(q1))
    rel = np.where(rel[..., 3:4] < 0, -rel, rel)  # shortest path
    s = norm(rel[..., :3])
    half = np.arctan2(s, rel[..., 3])  # half the rotation angle
    axis = np.where(s[..., None] > 1e-300, rel[..., :3] / np.where(s > 1e-300, s, 1.0)[..., None], 0.0)
    f = np.asarray(frac, dtype=np.float64)
    step = np.concatenate((axis * np.sin(f * half)[..., None], np.cos(f * half)[..., None]), axis=-1)
    return mul(q0, step)
