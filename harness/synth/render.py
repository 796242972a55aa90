"""CPU ray caster for the synthetic forest (numpy + OpenCV, one core).

Per frame: one world ray per ideal pixel; nearest hit of the ground plane, the canopy plane, every trunk (vertical
cylinder) and every foliage billboard (alpha-tested quad) in its screen bounding box; then texturing (mip-mapped,
fixed to the world surfaces), sun patches and shadow fill, haze, motion blur along the per-pixel image motion
implied by the ground-truth poses, lens softness, distortion, exposure, sensor noise, the tone curve and 8-bit
quantisation.

The result of ``render(i)`` depends only on the world and ``i`` (random draws come from ``(seed, i)``), so frames
can be rendered in any order or in several processes and the bytes stay the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from harness.synth.camera import SynthCamera
from harness.synth.scene import (
    BARK_H_M,
    BARK_PX,
    BARK_W_M,
    FOLIAGE_PX,
    GROUND_PX,
    GROUND_TILE_M,
    MACRO_TILE_M,
    World,
)
from harness.synth.street import WALL, hit_walls, wall_albedo
from harness.synth.textures import remap_points

FAR, GROUND, CANOPY, TRUNK, FOLIAGE = 0, 1, 2, 3, 4
NEAR_M = 0.05
F32 = np.float32

_BOX_EDGES = np.array([[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4], [0, 4], [1, 5], [2, 6], [3, 7]])
_QUAD_EDGES = np.array([[0, 1], [1, 3], [3, 2], [2, 0]])


@dataclass
class RenderOutput:
    """Sensor image (uint8, H x W grey) and, for checks, the ideal-grid depth (z in the camera, metres) and kind."""

    image: np.ndarray
    depth: np.ndarray
    kind: np.ndarray


HitPoints = tuple[np.ndarray, np.ndarray, np.ndarray]  # world x, y, z of the hit per ideal pixel, metres


@dataclass(frozen=True)
class Effects:
    """Which effects the renderer applies; all on for every dataset. A change effect turned off is frozen at its
    state at t = 0 s (the scene stays as lit and as displaced, it just stops changing); a camera effect turned off
    is skipped. The switches exist to measure each effect's share of the frame-to-frame change
    (:mod:`harness.synth.realism`)."""

    sensor_noise: bool = True  # read and shot noise (``noise``)
    exposure_swing: bool = True  # the auto-exposure's swings (``lighting``)
    clouds: bool = True  # clouds dimming the sun (``lighting``)
    canopy_drift: bool = True  # the canopy layers' drift and sway: sun patches move (``lighting``)
    canopy_shimmer: bool = True  # shaking canopy leaves move the sun flecks (``wind``)
    foliage_sway: bool = True  # shrubs and branch sprays bend and flutter (``wind``)
    leaf_flicker: bool = True  # turning leaves flicker in brightness (``wind``)
    motion_blur: bool = True  # the shutter's integration along the image motion (``blur``)
    lens_softness: bool = True  # the Gaussian lens / anti-aliasing softness (``blur``)


@dataclass(frozen=True)
class _Clock:
    """The time (s) each change effect of one frame sees: the frame's time, or 0 where the effect is frozen."""

    drift: float
    shimmer: float
    cloud: float
    sway: float
    flicker: float

    @classmethod
    def at(cls, t: float, fx: Effects) -> _Clock:
        return cls(t if fx.canopy_drift else 0.0, t if fx.canopy_shimmer else 0.0, t if fx.clouds else 0.0,
                   t if fx.foliage_sway else 0.0, t if fx.leaf_flicker else 0.0)


@dataclass(frozen=True)
class _Rays:
    """The rays of one frame: world-from-camera rotation ``R`` and centre ``o`` (float64, and ``ox, oy, oz`` as
    float32), and the world direction components per ideal pixel, scaled so the camera z component is 1."""

    R: np.ndarray
    o: np.ndarray
    ox: np.floating
    oy: np.floating
    oz: np.floating
    Dx: np.ndarray
    Dy: np.ndarray
    Dz: np.ndarray


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer curve: linear signal (0..1, clipped) to encoded value (0..1)."""
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055).astype(F32)


def srgb_decode(v: float) -> float:
    """Inverse of :func:`srgb_encode` for one value in 0..1."""
    return v / 12.92 if v <= 0.04045 else float(((v + 0.055) / 1.055) ** 2.4)


def _sample(pyr: list[np.ndarray], u0: np.ndarray, v0: np.ndarray, level: np.ndarray, wrap: bool) -> np.ndarray:
    """Bilinear samples of a mip pyramid at level-0 texel coordinates, each at its own integer level."""
    ch = pyr[0].shape[2] if pyr[0].ndim == 3 else 1
    out = np.empty((len(u0), ch), F32) if ch > 1 else np.empty(len(u0), F32)
    border = cv2.BORDER_WRAP if wrap else cv2.BORDER_CONSTANT
    for lv in np.unique(level):
        sel = level == lv
        s = F32(0.5**lv)
        off = F32((2.0**lv - 1) / 2.0)
        out[sel] = remap_points(pyr[int(lv)], (u0[sel] - off) * s, (v0[sel] - off) * s, border)
    return out


def _sample_trilinear(pyr: list[np.ndarray], u0: np.ndarray, v0: np.ndarray,
                      footprint_texels: np.ndarray) -> np.ndarray:
    """Trilinear (mip-blended) samples of a wrapping single-channel pyramid: no popping between levels."""
    lv = np.clip(np.log2(np.maximum(footprint_texels, 1e-6)), 0, len(pyr) - 1.001)
    lo = np.floor(lv).astype(np.int8)
    frac = (lv - lo).astype(F32)
    a = _sample(pyr, u0, v0, lo, wrap=True)
    b = _sample(pyr, u0, v0, (lo + 1).astype(np.int8), wrap=True)
    return a + frac * (b - a)


def _levels(footprint_texels: np.ndarray, n_levels: int) -> np.ndarray:
    lv = np.floor(np.log2(np.maximum(footprint_texels, 1e-6)) + 0.5)
    return np.clip(lv, 0, n_levels - 1).astype(np.int8)


class Renderer:
    """Renders frame ``i`` of a world through a camera. Holds only read-only state after construction."""

    def __init__(self, world: World, camera: SynthCamera, effects: Effects | None = None):
        self.world = world
        self.cam = camera
        self.effects = effects or Effects()
        p = world.params
        self.fps = p.fps
        rays = camera.ray_grid()
        self.rx = np.ascontiguousarray(rays[..., 0])
        self.ry = np.ascontiguousarray(rays[..., 1])
        self.ray_len = np.sqrt(self.rx**2 + self.ry**2 + 1.0).astype(F32)
        self.vis = F32(p.scene.visibility_m)
        self.far_t = (self.vis / self.ray_len).astype(F32)
        self.dist_maps = camera.distortion_maps()
        hc = p.scene.canopy_height_m
        # trunk bounding boxes (8 corners) and billboard quads (4 corners) in the world
        tx, ty, tr = world.tree_xy[:, 0], world.tree_xy[:, 1], world.tree_r
        cx = np.stack([tx - tr, tx + tr], 1)
        cy = np.stack([ty - tr, ty + tr], 1)
        corners = np.zeros((len(tr), 8, 3))
        for k in range(8):
            corners[:, k, 0] = cx[:, k & 1]
            corners[:, k, 1] = cy[:, (k >> 1) & 1]
            corners[:, k, 2] = 0.0 if k < 4 else hc
        self.tree_corners = corners
        b = world.billboards
        self.b_n = np.stack([np.cos(b.yaw), np.sin(b.yaw)], 1)
        self.b_e = np.stack([-np.sin(b.yaw), np.cos(b.yaw)], 1)
        self.max_sway = 0.3 * p.wind * b.stiffness * b.width
        half = b.width / 2 + self.max_sway
        q = np.zeros((len(b), 4, 3))
        for k in range(4):
            sgn = -1 if k & 1 == 0 else 1
            q[:, k, 0] = b.x + sgn * half * self.b_e[:, 0]
            q[:, k, 1] = b.y + sgn * half * self.b_e[:, 1]
            q[:, k, 2] = b.z0 + (0 if k < 2 else b.height)
        self.bill_corners = q
        self.wall_corners = world.walls.corners() if world.walls is not None else None
        light = world.light
        a = light.ambient_fill
        typical = 0.33 * (a + (1 - a) * 0.9 * p.scene.canopy_openness * (1 - 0.3 * p.lighting))
        # the nominal exposure maps a typical shaded view to about 115 DN after the tone curve
        target = 115.0 if p.camera.response == "linear" else 255.0 * srgb_decode(115.0 / 255.0)
        self.gain = target / typical * p.camera.exposure

    # -- geometry ---------------------------------------------------------------------------------------------

    def _boxes(self, corners_w: np.ndarray, edges: np.ndarray, R: np.ndarray,
               o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel bounding boxes (x0, y0, x1, y1 exclusive) on the ideal grid of convex objects; and a visible mask."""
        n = len(corners_w)
        if n == 0:
            return np.zeros((0, 4), np.int64), np.zeros(0, bool)
        pc = (corners_w - o) @ R  # camera coordinates (R is world-from-camera)
        z = pc[..., 2]
        a, b = pc[:, edges[:, 0]], pc[:, edges[:, 1]]
        za, zb = a[..., 2], b[..., 2]
        cross = (za - NEAR_M) * (zb - NEAR_M) < 0
        s = np.where(cross, (NEAR_M - za) / np.where(cross, zb - za, 1.0), 0.0)
        cp = a + s[..., None] * (b - a)
        pts = np.concatenate([pc, cp], axis=1)
        valid = np.concatenate([z >= NEAR_M, cross], axis=1)
        zz = np.where(valid, np.maximum(pts[..., 2], NEAR_M), 1.0)
        u = self.cam.fx * pts[..., 0] / zz + self.cam.render_cx
        v = self.cam.fy * pts[..., 1] / zz + self.cam.render_cy
        big = 1e9
        x0 = np.where(valid, u, big).min(1)
        x1 = np.where(valid, u, -big).max(1)
        y0 = np.where(valid, v, big).min(1)
        y1 = np.where(valid, v, -big).max(1)
        W, H = self.cam.render_width, self.cam.render_height
        box = np.stack([np.floor(x0) - 1, np.floor(y0) - 1, np.ceil(x1) + 2, np.ceil(y1) + 2], 1)
        box = np.clip(box, [0, 0, 0, 0], [W, H, W, H]).astype(np.int64)
        vis = valid.any(1) & (box[:, 2] > box[:, 0]) & (box[:, 3] > box[:, 1])
        return box, vis

    def _ground_t(self, t_flat: np.ndarray, o: np.ndarray, Dx: np.ndarray, Dy: np.ndarray,
                  Dz: np.ndarray) -> np.ndarray:
        """Ray parameter of the hit on the undulating floor, by fixed-point iteration from the flat-plane hit.

        t <- (h(o + t D) - o_z) / D_z contracts by |grad h . D_xy / D_z| (under 0.5 for the survey's relief and
        view); 5 steps leave millimetres.
        """
        idx = np.flatnonzero(np.isfinite(t_flat))
        if not len(idx):
            return t_flat
        dx, dy, dz = Dx.ravel()[idx], Dy.ravel()[idx], Dz.ravel()[idx]
        ox, oy, oz = (F32(v) for v in o)
        tt = t_flat.ravel()[idx]
        for _ in range(5):
            tt = (self.world.ground_height(ox + tt * dx, oy + tt * dy) - oz) / dz
        out = t_flat.copy()
        out.ravel()[idx] = np.maximum(tt, F32(NEAR_M))
        return out

    def radiance(self, pose: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, HitPoints]:
        """Linear radiance on the ideal grid, camera depth, hit kind, and the world hit points (Px, Py, Pz)."""
        clock = _Clock.at(t, self.effects)
        rays = self._rays(pose)
        depth, kind = self._hit_planes(rays)
        tid = self._hit_trunks(rays, depth, kind)
        albedo = self._hit_foliage(rays, depth, kind, clock)
        walls = self.world.walls
        wid = None if walls is None or self.wall_corners is None else hit_walls(
            walls, self.wall_corners, self._boxes, (rays.R, rays.o, rays.Dx, rays.Dy, rays.Dz), depth, kind,
            float(self.vis))
        P = (rays.ox + depth * rays.Dx, rays.oy + depth * rays.Dy, rays.oz + depth * rays.Dz)
        dist = depth * self.ray_len
        ndl = np.zeros(depth.shape, F32)  # cosine of the sun on the surface over that of the flat floor
        self._shade_ground(rays, kind, P, dist, albedo, ndl)
        self._shade_trunks(rays, kind, tid, P, dist, albedo, ndl)
        if wid is not None:
            self._shade_walls(rays, kind, wid, P, dist, albedo, ndl)
        ndl[kind == FOLIAGE] = 0.8
        rad = self._direct_light(kind, P, albedo, ndl, clock)
        self._shade_canopy(kind, P, dist, rad, clock)
        return self._haze(kind, dist, rad, clock), depth, kind, P

    # -- ray casting ---------------------------------------------------------------------------------------------

    def _rays(self, pose: np.ndarray) -> _Rays:
        """World ray directions of the ideal grid for the world-from-camera ``pose`` (4x4, metres)."""
        R, o = pose[:3, :3].astype(np.float64), pose[:3, 3].astype(np.float64)
        ox, oy, oz = (F32(v) for v in o)
        Rf = R.astype(F32)
        rx, ry = self.rx, self.ry
        Dx = Rf[0, 0] * rx + Rf[0, 1] * ry + Rf[0, 2]
        Dy = Rf[1, 0] * rx + Rf[1, 1] * ry + Rf[1, 2]
        Dz = Rf[2, 0] * rx + Rf[2, 1] * ry + Rf[2, 2]
        return _Rays(R, o, ox, oy, oz, Dx, Dy, Dz)

    def _hit_planes(self, rays: _Rays) -> tuple[np.ndarray, np.ndarray]:
        """Ray parameter (camera depth, m) and kind of the nearest of the floor, the canopy plane and the haze."""
        Dx, Dy, Dz, oz = rays.Dx, rays.Dy, rays.Dz, rays.oz
        depth = self.far_t.copy()
        kind = np.zeros(depth.shape, np.uint8)
        hc = F32(self.world.params.scene.canopy_height_m)
        with np.errstate(divide="ignore", invalid="ignore"):
            tg = np.where(Dz < 0, -oz / Dz, np.inf).astype(F32)
            tc = np.where(Dz > 0, (hc - oz) / Dz, np.inf).astype(F32)
        if self.world.relief is not None:
            tg = self._ground_t(tg, rays.o, Dx, Dy, Dz)
        m = tg < depth
        depth[m] = tg[m]
        kind[m] = GROUND
        m = np.isfinite(tc) & (tc * self.ray_len < 3 * self.vis)
        depth[m] = tc[m]
        kind[m] = CANOPY
        return depth, kind

    def _hit_trunks(self, rays: _Rays, depth: np.ndarray, kind: np.ndarray) -> np.ndarray:
        """Intersect the trunks (vertical cylinders) in place into ``depth``/``kind``; the tree index per pixel."""
        w = self.world
        o, oz, Dx, Dy, Dz = rays.o, rays.oz, rays.Dx, rays.Dy, rays.Dz
        hc = F32(w.params.scene.canopy_height_m)
        tid = np.full(depth.shape, -1, np.int32)
        A = Dx * Dx + Dy * Dy
        dxy = np.hypot(w.tree_xy[:, 0] - o[0], w.tree_xy[:, 1] - o[1])
        near = np.flatnonzero(dxy < self.vis + w.tree_r)
        boxes, vis = self._boxes(self.tree_corners[near], _BOX_EDGES, rays.R, o)
        for j, (x0, y0, x1, y1) in zip(near[vis], boxes[vis]):
            sl = (slice(y0, y1), slice(x0, x1))
            ocx, ocy = F32(o[0] - w.tree_xy[j, 0]), F32(o[1] - w.tree_xy[j, 1])
            r = F32(w.tree_r[j])
            a = A[sl]
            bh = ocx * Dx[sl] + ocy * Dy[sl]
            disc = bh * bh - a * (ocx * ocx + ocy * ocy - r * r)
            hit = disc > 0
            if not hit.any():
                continue
            with np.errstate(invalid="ignore", divide="ignore"):
                tt = (-bh - np.sqrt(np.maximum(disc, 0))) / a
            zz = oz + tt * Dz[sl]
            db = depth[sl]
            mm = hit & (tt > NEAR_M) & (zz >= 0) & (zz <= hc) & (tt < db)
            if mm.any():
                db[mm] = tt[mm]
                kind[sl][mm] = TRUNK
                tid[sl][mm] = j
        return tid

    def _hit_foliage(self, rays: _Rays, depth: np.ndarray, kind: np.ndarray, clock: _Clock) -> np.ndarray:
        """Intersect the foliage billboards (alpha-tested) in place into ``depth``/``kind``; their albedo per pixel."""
        b = self.world.billboards
        albedo = np.zeros(depth.shape, F32)
        dxy = np.hypot(b.x - rays.o[0], b.y - rays.o[1])
        # beyond 0.75 * visibility a shrub is >= 64 % haze and a few pixels tall: not drawn
        near = np.flatnonzero(dxy < F32(0.75) * self.vis)
        boxes, vis = self._boxes(self.bill_corners[near], _QUAD_EDGES, rays.R, rays.o)
        for j, (x0, y0, x1, y1) in zip(near[vis], boxes[vis]):
            self._hit_billboard(rays, int(j), (slice(y0, y1), slice(x0, x1)), depth, kind, albedo, clock)
        return albedo

    def _hit_billboard(self, rays: _Rays, j: int, sl: tuple[slice, slice], depth: np.ndarray, kind: np.ndarray,
                       albedo: np.ndarray, clock: _Clock) -> None:
        """Billboard ``j`` over the pixel box ``sl``: sway, texture lookup, alpha test, nearer-hit write."""
        w = self.world
        b = w.billboards
        o, Dx, Dy, Dz = rays.o, rays.Dx, rays.Dy, rays.Dz
        wind = w.params.wind
        nx, ny = F32(self.b_n[j, 0]), F32(self.b_n[j, 1])
        den = nx * Dx[sl] + ny * Dy[sl]
        num = F32(nx * (b.x[j] - o[0]) + ny * (b.y[j] - o[1]))
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = num / den
        db = depth[sl]
        cand = (tt > NEAR_M) & (tt < db)
        if not cand.any():
            return
        iy, ix = np.nonzero(cand)
        tq = tt[iy, ix]
        px = F32(o[0] - b.x[j]) + tq * Dx[sl][iy, ix]
        py = F32(o[1] - b.y[j]) + tq * Dy[sl][iy, ix]
        hz = F32(o[2] - b.z0[j]) + tq * Dz[sl][iy, ix]
        s = F32(self.b_e[j, 0]) * px + F32(self.b_e[j, 1]) * py
        hgt = F32(b.height[j])
        f = np.clip(hz / hgt, 0, 1)
        ph = b.sway_phase[j]
        om = 2 * np.pi * b.sway_freq[j] * clock.sway
        om_flicker = 2 * np.pi * b.sway_freq[j] * clock.flicker
        if wind > 0:  # sway grows with height on the plant (cantilever), gusts plus leaf flutter
            amp = F32(0.3 * wind * b.stiffness[j] * b.width[j])
            gust = np.sin(om + ph) * 0.65 + 0.35 * np.sin(2.3 * om + 1.7 * ph)
            flutter = F32(0.25) * np.sin(F32(2.9 * om + ph) + F32(9.0) * hz + F32(5.0) * s)
            s = s - amp * f * f * (F32(gust) + flutter)
        wid = F32(b.width[j])
        u0 = (s / wid + F32(0.5)) * F32(FOLIAGE_PX) - F32(0.5)
        v0 = (F32(1.0) - hz / hgt) * F32(FOLIAGE_PX) - F32(0.5)
        inside = (u0 > -1) & (u0 < FOLIAGE_PX) & (v0 > -1) & (v0 < FOLIAGE_PX)
        if not inside.any():
            return
        iy, ix, tq, u0, v0 = iy[inside], ix[inside], tq[inside], u0[inside], v0[inside]
        hz, s = hz[inside], s[inside]
        dist = float(np.hypot(b.x[j] - o[0], b.y[j] - o[1])) + 0.3
        texel = b.width[j] / FOLIAGE_PX
        lv = _levels(np.array([dist / self.cam.fx / texel]), len(w.foliage[b.tex[j]]))[0]
        pyr = w.foliage[b.tex[j]]
        val = _sample(pyr, u0, v0, np.full(len(u0), lv, np.int8), wrap=False)
        keep = val[:, 1] > 0.5
        if not keep.any():
            return
        alb = val[keep, 0]
        if wind > 0:  # fluttering leaves turn their paler undersides: ripples of brightness across the spray
            alb = alb * (F32(1) + F32(0.45 * wind) * np.sin(F32(3.7 * om_flicker + 2 * ph) + F32(11.0) * hz[keep]
                                                             + F32(7.0) * s[keep]))
        iy, ix = iy[keep], ix[keep]
        db[iy, ix] = tq[keep]
        kind[sl][iy, ix] = FOLIAGE
        albedo[sl][iy, ix] = alb

    # -- shading -------------------------------------------------------------------------------------------------

    def _shade_ground(self, rays: _Rays, kind: np.ndarray, P: HitPoints, dist: np.ndarray, albedo: np.ndarray,
                      ndl: np.ndarray) -> None:
        """Albedo of the floor pixels (trilinear leaf litter times the macro modulation); the floor faces up."""
        gi = np.flatnonzero(kind == GROUND)
        if not len(gi):
            return
        w = self.world
        gx, gy = P[0].ravel()[gi], P[1].ravel()[gi]
        k = F32(GROUND_PX / w.ground_tile_m)
        cos_i = np.maximum(-rays.Dz.ravel()[gi] / self.ray_len.ravel()[gi], 0.03)
        fp = dist.ravel()[gi] / F32(self.cam.fx) / cos_i ** F32(0.3) * k
        tex = _sample_trilinear(w.ground, gx * k, gy * k, fp)
        km = F32(w.macro.shape[0] / MACRO_TILE_M)
        mac = remap_points(w.macro, gx * km, gy * km, cv2.BORDER_WRAP)
        albedo.ravel()[gi] = tex * mac
        ndl.ravel()[gi] = 1.0

    def _shade_trunks(self, rays: _Rays, kind: np.ndarray, tid: np.ndarray, P: HitPoints, dist: np.ndarray,
                      albedo: np.ndarray, ndl: np.ndarray) -> None:
        """Albedo (bark wrapped round the cylinder, per-tree tone) and sun cosine of the trunk pixels."""
        ti = np.flatnonzero(kind == TRUNK)
        if not len(ti):
            return
        w = self.world
        light = w.light
        j = tid.ravel()[ti]
        r = w.tree_r[j].astype(F32)
        nx = (P[0].ravel()[ti] - w.tree_xy[j, 0].astype(F32)) / r
        ny = (P[1].ravel()[ti] - w.tree_xy[j, 1].astype(F32)) / r
        ang = np.arctan2(ny, nx)
        k_u = F32(BARK_PX[0] / BARK_W_M)
        k_v = F32(BARK_PX[1] / BARK_H_M)
        u_m = (ang * F32(1 / (2 * np.pi)) + F32(0.5)) * w.tree_wraps[j].astype(F32) * F32(BARK_W_M) + \
            w.tree_u0[j].astype(F32)
        v_m = -(P[2].ravel()[ti] + w.tree_v0[j].astype(F32))
        cos_i = np.maximum(-(nx * rays.Dx.ravel()[ti] + ny * rays.Dy.ravel()[ti]) / self.ray_len.ravel()[ti], 0.15)
        stretch = (2 * np.pi * r) / (w.tree_wraps[j] * BARK_W_M)
        fp = dist.ravel()[ti] / F32(self.cam.fx) / np.sqrt(cos_i) * k_v / np.minimum(stretch, 1).astype(F32)
        tex = _sample_trilinear(w.bark, u_m * k_u, v_m * k_v, fp)
        albedo.ravel()[ti] = tex * w.tree_tone[j].astype(F32)
        ldx, ldy = F32(light.sun_dir[0]), F32(light.sun_dir[1])
        ndl.ravel()[ti] = np.maximum(nx * ldx + ny * ldy, 0) / F32(light.sun_dir[2])

    def _shade_walls(self, rays: _Rays, kind: np.ndarray, wid: np.ndarray, P: HitPoints, dist: np.ndarray,
                     albedo: np.ndarray, ndl: np.ndarray) -> None:
        """Albedo (facade or kerb texture, fixed to the wall) and sun cosine of the street's wall pixels."""
        wi = np.flatnonzero(kind == WALL)
        walls = self.world.walls
        if not len(wi) or walls is None:
            return
        sun = self.world.light.sun_dir
        sel_nx, sel_ny = walls.nx[wid.ravel()[wi]].astype(F32), walls.ny[wid.ravel()[wi]].astype(F32)
        cos_i = np.maximum(np.abs(sel_nx * rays.Dx.ravel()[wi] + sel_ny * rays.Dy.ravel()[wi])
                           / self.ray_len.ravel()[wi], 0.15)
        footprint_m = dist.ravel()[wi] / F32(self.cam.fx) / np.sqrt(cos_i)
        alb, (nx, ny) = wall_albedo(walls, self.world.ground, wid, wi, P, footprint_m, _sample_trilinear)
        albedo.ravel()[wi] = alb
        ndl.ravel()[wi] = np.maximum(nx * F32(sun[0]) + ny * F32(sun[1]), 0) / F32(sun[2])

    def _direct_light(self, kind: np.ndarray, P: HitPoints, albedo: np.ndarray, ndl: np.ndarray,
                      clock: _Clock) -> np.ndarray:
        """Radiance of the lit surfaces (floor, trunks, foliage): albedo times shadow fill plus the visible sun."""
        light = self.world.light
        amb = F32(light.ambient_fill)
        lit = (kind == GROUND) | (kind == TRUNK) | (kind == FOLIAGE) | (kind == WALL)
        li = np.flatnonzero(lit)
        vis_sun = np.zeros(kind.shape, F32)
        if self.world.open_sky:
            vis_sun.ravel()[li] = 1.0
        elif len(li):
            vis_sun.ravel()[li] = light.sun_visibility(P[0].ravel()[li], P[1].ravel()[li], P[2].ravel()[li],
                                                       clock.drift, clock.shimmer)
        irr = amb + (F32(1) - amb) * F32(light.sun_strength(clock.cloud)) * vis_sun * ndl
        return albedo * irr

    def _shade_canopy(self, kind: np.ndarray, P: HitPoints, dist: np.ndarray, rad: np.ndarray,
                      clock: _Clock) -> None:
        """Radiance of the canopy pixels in place: sky (or closed canopy) through the gaps, lit leaves elsewhere."""
        ci = np.flatnonzero(kind == CANOPY)
        if not len(ci):
            return
        w = self.world
        light = w.light
        sun = light.sun_strength(clock.cloud)
        amb = F32(light.ambient_fill)
        cx, cy = P[0].ravel()[ci], P[1].ravel()[ci]
        if w.open_sky:
            rad.ravel()[ci] = F32(1.25 * (0.7 + 0.3 * sun))
            return
        gap = light.gap(cx, cy, clock.drift, clock.shimmer)
        k = F32(GROUND_PX / GROUND_TILE_M * 2.0)
        fp = dist.ravel()[ci] / F32(self.cam.fx) * k
        leaf = _sample(w.ground, cx * k, cy * k, _levels(fp, len(w.ground)), wrap=True)
        leaf_rad = leaf * F32(0.45) * (amb + (F32(1) - amb) * F32(0.5 * sun))
        if w.params.scene.sky:
            sky_rad: np.ndarray | np.floating = F32(1.25 * (0.7 + 0.3 * sun))
        else:
            sky_rad = F32(0.4) * leaf_rad / F32(0.45) + F32(0.1)
        rad.ravel()[ci] = gap * sky_rad + (F32(1) - gap) * leaf_rad

    def _haze(self, kind: np.ndarray, dist: np.ndarray, rad: np.ndarray, clock: _Clock) -> np.ndarray:
        """Blend towards the haze radiance with distance (full at the visibility); the background is all haze."""
        light = self.world.light
        amb = F32(light.ambient_fill)
        fog_rad = F32(0.28) * (amb + (F32(1) - amb) * F32(0.6 * light.sun_strength(clock.cloud)))
        fd = np.where(kind == CANOPY, dist * F32(0.9), dist)
        fog = np.clip((fd - F32(0.3) * self.vis) / (F32(0.7) * self.vis), 0, 1)
        rad = rad + fog * (fog_rad - rad)
        rad[kind == FAR] = fog_rad
        return rad

    # -- camera effects ----------------------------------------------------------------------------------------

    def _project(self, pose: np.ndarray, P: HitPoints) -> tuple[np.ndarray, np.ndarray]:
        R, o = pose[:3, :3].astype(F32), pose[:3, 3].astype(F32)
        X, Y, Z = P[0] - o[0], P[1] - o[1], P[2] - o[2]
        xc = R[0, 0] * X + R[1, 0] * Y + R[2, 0] * Z
        yc = R[0, 1] * X + R[1, 1] * Y + R[2, 1] * Z
        zc = np.maximum(R[0, 2] * X + R[1, 2] * Y + R[2, 2] * Z, F32(NEAR_M))
        u = F32(self.cam.fx) * xc / zc + F32(self.cam.render_cx)
        return u, F32(self.cam.fy) * yc / zc + F32(self.cam.render_cy)

    def _motion_blur(self, rad: np.ndarray, P: HitPoints, t: float) -> np.ndarray:
        p = self.world.params
        expo = 0.5 * p.blur / p.fps  # shutter open for half the frame interval at blur = 1
        if expo <= 0 or not self.effects.motion_blur:
            return rad
        poses = self.world.motion.poses_world_from_cam(np.array([t - expo / 2, t + expo / 2]))
        u0, v0 = self._project(poses[0], P)
        u1, v1 = self._project(poses[1], P)
        du, dv = u1 - u0, v1 - v0
        span = float(np.sqrt(np.max(du * du + dv * dv)))
        if span < 0.3:
            return rad
        n = int(np.clip(np.ceil(span / 1.5) + 1, 2, 9))
        H, W = rad.shape
        gx = np.arange(W, dtype=F32)[None, :]
        gy = np.arange(H, dtype=F32)[:, None]
        acc = np.zeros_like(rad)
        for k in range(n):
            f = F32(k / (n - 1) - 0.5)
            acc += cv2.remap(rad, gx + f * du, gy + f * dv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return acc * F32(1.0 / n)

    def render(self, index: int, with_depth: bool = False, *, time_s: float | None = None,
               pose: np.ndarray | None = None) -> RenderOutput:
        """Frame ``index`` (time index / fps) as the camera records it. ``time_s`` and ``pose`` (4x4
        world-from-camera, metres) replace the frame's time and ground-truth pose (the noise stays that of
        ``index``), for measurements of what the camera's motion contributes."""
        w = self.world
        p = w.params
        t = index / p.fps if time_s is None else time_s
        if pose is None:
            pose = w.motion.poses_world_from_cam(np.array([t]))[0]
        rad, depth, kind, P = self.radiance(pose, t)
        rad = self._motion_blur(rad, P, t)
        if p.blur > 0 and self.effects.lens_softness:
            sigma = 1.5 * p.blur  # lens / anti-aliasing softness, pixels
            rad = cv2.GaussianBlur(rad, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        if self.dist_maps is not None:
            rad = cv2.remap(rad, self.dist_maps[0], self.dist_maps[1], cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
        dn = rad * F32(self.gain * w.light.exposure(t if self.effects.exposure_swing else 0.0))
        if p.noise > 0 and self.effects.sensor_noise:
            rng = np.random.default_rng([p.seed, 0xF4A3E, index])
            read = 4.0 * p.noise
            shot = 0.25 * p.noise
            sigma = np.sqrt(F32(read * read) + F32(shot) * np.clip(dn, 0, 255))
            dn = dn + sigma * rng.standard_normal(dn.shape, dtype=F32)
        if p.camera.response == "srgb":
            dn = F32(255) * srgb_encode(dn * F32(1 / 255))
        image = np.clip(dn + F32(0.5), 0, 255).astype(np.uint8)
        if not with_depth:
            return RenderOutput(image, np.empty(0, F32), np.empty(0, np.uint8))
        return RenderOutput(image, depth, kind)
