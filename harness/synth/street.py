"""The synthetic street (scene kind ``street``): a paved road between rows of building facades, for the study's
structured reference (the paper's SFU Road and KITTI stand for such scenes).

Along the camera's path (ENU world, metres, the ground z = 0) the road is ``2 * ROAD_HALF_WIDTH_M`` wide between
kerbs ``KERB_H_M`` high; behind a pavement ``PAVEMENT_M`` wide stand buildings 6-14 m wide and 7-16 m high, each
set back 0-1 m (side walls join the setbacks: corners), faced in brick or plaster with a window per 3.2 m bay and
storey and doors on the ground floor. Facades and kerbs are opaque vertical quads; the sky is open (no canopy, no
cast shadows). The road follows the path, extended straight at both ends by the visibility.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.synth.motion import CameraMotion
from harness.synth.presets import SynthParams
from harness.synth.street_textures import FACADE_PX_PER_M, FACADE_TILE_M, PAVING_PX, PAVING_TILE_M, street_textures

WALL = 5  # the renderer's hit kind of a facade or kerb pixel
ROAD_HALF_WIDTH_M = 4.0
KERB_H_M = 0.15
PAVEMENT_M = 2.5
KERB_CHORD_M = 3.0
F32 = np.float32


@dataclass
class Walls:
    """Opaque vertical quads: bottom edge from (ax, ay) to (bx, by), m; ``height`` m; unit normal (nx, ny)
    towards the road; facade texture ``tex`` (-1: kerb stone); texture offset ``u0`` along the wall, m; albedo
    gain ``tone``; and the facade textures' mip pyramids."""

    ax: np.ndarray
    ay: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    height: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    tex: np.ndarray
    u0: np.ndarray
    tone: np.ndarray
    facades: list[list[np.ndarray]]

    def __len__(self) -> int:
        return len(self.ax)

    def corners(self) -> np.ndarray:
        """(N, 4, 3) world corners: bottom a, bottom b, top a, top b."""
        q = np.zeros((len(self), 4, 3))
        q[:, 0, :2] = q[:, 2, :2] = np.stack([self.ax, self.ay], 1)
        q[:, 1, :2] = q[:, 3, :2] = np.stack([self.bx, self.by], 1)
        q[:, 2, 2] = q[:, 3, 2] = self.height
        return q


def _extended_path(params: SynthParams, motion: CameraMotion) -> tuple[np.ndarray, np.ndarray]:
    """The outbound path sampled every 0.5 m, extended straight by the visibility at both ends: points (K, 2) and
    unit left normals (K, 2)."""
    path = motion.path_xy(0.5)
    if params.motion.return_leg:
        path = path[: int(params.motion.length_m / 0.5) + 1]
    ext = params.scene.visibility_m
    d0 = path[1] - path[0]
    d1 = path[-1] - path[-2]
    d0, d1 = d0 / np.linalg.norm(d0), d1 / np.linalg.norm(d1)
    steps = np.arange(0.5, ext + 0.25, 0.5)[:, None]
    pts = np.concatenate([path[0] - d0 * steps[::-1], path, path[-1] + d1 * steps])
    tangent = np.gradient(pts, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return pts, np.stack([-tangent[:, 1], tangent[:, 0]], 1)


def _quad(rows: list[tuple], a: np.ndarray, b: np.ndarray, height: float, toward: np.ndarray, tex: int,
          u0: float, tone: float) -> None:
    """Append the quad from ``a`` to ``b`` with its normal on the side of the point ``toward``."""
    e = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)
    n = np.array([-e[1], e[0]])
    if np.dot(toward - a, n) < 0:
        n = -n
    rows.append((a[0], a[1], b[0], b[1], height, n[0], n[1], tex, u0, tone))


def _side(rng: np.random.Generator, pts: np.ndarray, left: np.ndarray, sign: float, rows: list[tuple]) -> None:
    """The kerb and the row of buildings on one side of the road (``sign`` +1 left, -1 right)."""
    k_step = int(KERB_CHORD_M / 0.5)
    kerb = pts + sign * ROAD_HALF_WIDTH_M * left
    for i in range(0, len(pts) - k_step, k_step):
        _quad(rows, kerb[i], kerb[i + k_step], KERB_H_M, pts[i], -1, 0.0, 1.0)
    i, prev_end = 0, None
    while i < len(pts) - 2:
        j = min(i + int(rng.uniform(6.0, 14.0) / 0.5), len(pts) - 1)
        off = ROAD_HALF_WIDTH_M + PAVEMENT_M + float(rng.choice([0.0, 0.4, 1.0]))
        a, b = pts[i] + sign * off * left[i], pts[j] + sign * off * left[j]
        height = float(rng.uniform(7.0, 16.0))
        tex = int(rng.random() < 0.7)  # plaster (1) more often than brick (0)
        tone = float(rng.uniform(0.8, 1.2))
        _quad(rows, a, b, height, pts[i], tex, float(rng.uniform(0, FACADE_TILE_M[0])), tone)
        if prev_end is not None and np.linalg.norm(prev_end[0] - a) > 0.05:  # the corner between the setbacks
            p_end, p_height = prev_end
            toward = pts[i] + sign * ROAD_HALF_WIDTH_M * left[i]
            _quad(rows, p_end, a, max(p_height, height), toward, tex, 0.0, tone)
        prev_end = (b, height)
        i = j


def build_walls(params: SynthParams, motion: CameraMotion) -> tuple[Walls, list[np.ndarray]]:
    """The street's walls along ``motion``'s path and the paved ground's mip pyramid (deterministic in
    ``params.seed``)."""
    rng = np.random.default_rng([params.seed, 0x57EE1])
    pts, left = _extended_path(params, motion)
    rows: list[tuple] = []
    for sign in (1.0, -1.0):
        _side(rng, pts, left, sign, rows)
    ax, ay, bx, by, height, nx, ny, tex, u0, tone = (np.array(c, np.float64) for c in zip(*rows))
    ground, facades = street_textures(params.seed, params.scene.texture_contrast)
    walls = Walls(ax=ax, ay=ay, bx=bx, by=by, height=height, nx=nx, ny=ny, tex=tex.astype(np.int64), u0=u0,
                  tone=tone, facades=facades)
    return walls, ground


BoxesFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
QUAD_EDGES = np.array([[0, 1], [1, 3], [3, 2], [2, 0]])


def hit_walls(walls: Walls, corners: np.ndarray, boxes: BoxesFn, rays: tuple, depth: np.ndarray,
              kind: np.ndarray, reach_m: float) -> np.ndarray:
    """Intersect the walls in place into ``depth``/``kind`` (the renderer's camera-z ray parameter); the wall
    index per pixel (-1 elsewhere). ``rays`` is (R, o, Dx, Dy, Dz); ``boxes`` the renderer's pixel boxes."""
    R, o, Dx, Dy, Dz = rays
    wid = np.full(depth.shape, -1, np.int32)
    mx, my = 0.5 * (walls.ax + walls.bx), 0.5 * (walls.ay + walls.by)
    half = 0.5 * np.hypot(walls.bx - walls.ax, walls.by - walls.ay)
    near = np.flatnonzero(np.hypot(mx - o[0], my - o[1]) < reach_m + half)
    box, vis = boxes(corners[near], QUAD_EDGES, R, o)
    for j, (x0, y0, x1, y1) in zip(near[vis], box[vis]):
        sl = (slice(y0, y1), slice(x0, x1))
        nx, ny = F32(walls.nx[j]), F32(walls.ny[j])
        den = nx * Dx[sl] + ny * Dy[sl]
        num = F32(nx * (walls.ax[j] - o[0]) + ny * (walls.ay[j] - o[1]))
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = num / den
        px = F32(o[0] - walls.ax[j]) + tt * Dx[sl]
        py = F32(o[1] - walls.ay[j]) + tt * Dy[sl]
        zz = F32(o[2]) + tt * Dz[sl]
        length = F32(2 * half[j])
        s = (F32(walls.bx[j] - walls.ax[j]) * px + F32(walls.by[j] - walls.ay[j]) * py) / length  # along, m
        db = depth[sl]
        mm = (tt > 0.05) & (tt < db) & (zz >= 0) & (zz <= F32(walls.height[j])) & (s >= 0) & (s <= length)
        if mm.any():
            db[mm] = tt[mm]
            kind[sl][mm] = WALL
            wid[sl][mm] = j
    return wid


def wall_albedo(walls: Walls, ground: list[np.ndarray], wid: np.ndarray, sel: np.ndarray, P: tuple,
                footprint_m: np.ndarray, sample: Callable) -> tuple[np.ndarray, np.ndarray]:
    """Albedo of the wall pixels ``sel`` (flat indices) at world hit points ``P`` whose pixel footprint is
    ``footprint_m`` (m), via the renderer's trilinear ``sample``; and the walls' normals (nx, ny) per pixel."""
    j = wid.ravel()[sel]
    px, py, pz = (c.ravel()[sel] for c in P)
    ex, ey = (walls.bx - walls.ax)[j], (walls.by - walls.ay)[j]
    length = np.hypot(ex, ey)
    ex, ey = (ex / length).astype(F32), (ey / length).astype(F32)
    u_m = ex * (px - walls.ax[j].astype(F32)) + ey * (py - walls.ay[j].astype(F32)) + walls.u0[j].astype(F32)
    out = np.empty(len(sel), F32)
    tex = walls.tex[j] + 2 * ((walls.tex[j] >= 0) & (pz < FACADE_TILE_M[1]))  # doors on the ground floor
    for t in np.unique(tex):
        m = tex == t
        if t < 0:  # kerb stone: the paving texture across its face
            k = F32(PAVING_PX / PAVING_TILE_M)
            out[m] = F32(1.15) * sample(ground, u_m[m] * k, pz[m] * k, footprint_m[m] * k)
        else:
            k = F32(FACADE_PX_PER_M)
            out[m] = sample(walls.facades[int(t)], u_m[m] * k, -pz[m] * k, footprint_m[m] * k)
    return out * walls.tone[j].astype(F32), np.stack([walls.nx[j], walls.ny[j]]).astype(F32)
