"""The procedural forest: flat ground (z = 0, ENU world, metres), trunks, foliage billboards, textures, light.

Everything is drawn from one ``numpy.random.Generator`` seeded by ``params.seed``, so a world is a pure function of
its parameters. Trunks and billboards are kept ``trail_clearance_m`` away from the camera path.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from harness.synth import textures
from harness.synth.light import LightField, build_light
from harness.synth.motion import CameraMotion, build_motion
from harness.synth.presets import SceneParams, SynthParams
from harness.synth.street import Walls, build_walls
from harness.synth.street_textures import PAVING_TILE_M

GROUND_TILE_M = 8.0
GROUND_PX = 2048
BARK_W_M, BARK_H_M = 1.0, 4.0
BARK_PX = (512, 2048)
MACRO_TILE_M = 37.0
RELIEF_TILE_M = 24.0
RELIEF_PX = 256
FOLIAGE_PX = 256
N_FOLIAGE_TEX = 6


@dataclass
class Billboards:
    """Vertical alpha-textured quads: bottom-centre (x, y, z0), width/height (m), normal yaw, texture, sway."""

    x: np.ndarray
    y: np.ndarray
    z0: np.ndarray
    width: np.ndarray
    height: np.ndarray
    yaw: np.ndarray  # plane normal direction (rad from +x)
    tex: np.ndarray  # index into World.foliage
    sway_freq: np.ndarray  # Hz
    sway_phase: np.ndarray
    stiffness: np.ndarray  # relative sway amplitude

    def __len__(self) -> int:
        return len(self.x)


@dataclass
class World:
    params: SynthParams
    motion: CameraMotion
    light: LightField
    tree_xy: np.ndarray  # (N,2)
    tree_r: np.ndarray  # (N,)
    tree_u0: np.ndarray  # bark texture offset round the trunk, m
    tree_v0: np.ndarray  # bark texture offset up the trunk, m
    tree_wraps: np.ndarray  # bark tiles round the circumference
    tree_tone: np.ndarray  # per-tree albedo gain
    billboards: Billboards
    ground: list[np.ndarray]  # mip pyramid of leaf litter, GROUND_TILE_M square
    macro: np.ndarray  # large-scale albedo modulation, MACRO_TILE_M square
    bark: list[np.ndarray]
    foliage: list[list[np.ndarray]]  # per texture: mip pyramid of (H,W,2) albedo+alpha
    ground_tile_m: float = GROUND_TILE_M  # side of the ground texture tile, m (GROUND_PX texels)
    relief: np.ndarray | None = None  # (RELIEF_PX, RELIEF_PX) floor height over RELIEF_TILE_M, m; None = flat
    walls: Walls | None = None  # the street's facades and kerbs; None in a forest

    @property
    def open_sky(self) -> bool:
        """No canopy: the sky fills every gap and the sun reaches every surface (the street)."""
        return self.params.scene.kind == "street"

    def ground_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Floor height (m, z up) at world points (x, y); zeros on the flat floor."""
        if self.relief is None:
            return np.zeros(np.shape(x), np.float32)
        k = np.float32(RELIEF_PX / RELIEF_TILE_M)
        shape = np.shape(x)
        flat_x = np.asarray(x, np.float32).reshape(-1) * k
        flat_y = np.asarray(y, np.float32).reshape(-1) * k
        return textures.remap_points(self.relief, flat_x, flat_y, cv2.BORDER_WRAP).reshape(shape)

    @property
    def canopy_height_m(self) -> float:
        return self.params.scene.canopy_height_m


@functools.lru_cache(maxsize=4)
def _textures(seed: int, contrast: float, ground_tile_m: float = GROUND_TILE_M, floor_detail: float = 0.0) -> tuple:
    rng = np.random.default_rng([seed, 0x7E47])
    ground = textures.pyramid(textures.leaf_litter(rng, GROUND_PX, ground_tile_m, contrast, floor_detail), 8)
    macro = 0.8 + 0.2 * textures.fractal_noise(rng, (256, 256), 4, 3)
    macro = np.clip(macro, 0.5, 1.4).astype(np.float32)
    bark = textures.pyramid(textures.bark(rng, BARK_PX[0], BARK_PX[1], contrast), 8)
    fol = []
    for k in range(N_FOLIAGE_TEX):
        albedo, alpha = textures.foliage(rng, FOLIAGE_PX, "fern" if k % 2 == 0 else "leaves")
        fol.append(textures.pyramid(np.dstack([albedo, alpha]).astype(np.float32), 6))
    return ground, macro, bark, fol


def _scatter(rng: np.random.Generator, n: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return lo + rng.random((n, 2)) * (hi - lo)


def build_world(params: SynthParams) -> World:
    """Build the world, its camera path and its light field from ``params`` (deterministic)."""
    rng = np.random.default_rng([params.seed, 0x5CE7E])
    sc = params.scene
    motion = build_motion(params, np.random.default_rng([params.seed, 0x3071]))
    light = build_light(params, np.random.default_rng([params.seed, 0x119]))
    if sc.kind == "street":
        return _street_world(params, motion, light)
    path = motion.path_xy(0.1)
    path_tree = cKDTree(path)
    margin = sc.visibility_m + 5.0
    lo, hi = path.min(axis=0) - margin, path.max(axis=0) + margin
    tree_xy, tree_r = _place_trunks(rng, sc, path_tree, lo, hi)
    n = len(tree_r)
    circumference = 2 * np.pi * tree_r
    wraps = np.maximum(1, np.round(circumference / BARK_W_M)).astype(np.int64)
    bill, n_shrubs = _place_billboards(rng, sc, path_tree, lo, hi, tree_xy, tree_r)
    ground, macro, bark, fol = _textures(params.seed, sc.texture_contrast, sc.ground_tile_m, sc.floor_detail)
    relief = _relief(params.seed, sc.ground_relief_m)
    if relief is not None and n_shrubs:  # shrubs stand on the floor
        k = np.float32(RELIEF_PX / RELIEF_TILE_M)
        s_x, s_y = bill.x[:n_shrubs], bill.y[:n_shrubs]
        hs = textures.remap_points(relief, (s_x * k).astype(np.float32), (s_y * k).astype(np.float32),
                                   cv2.BORDER_WRAP)
        bill.z0[:n_shrubs] = hs - 0.05
    return World(
        params=params,
        motion=motion,
        light=light,
        tree_xy=tree_xy,
        tree_r=tree_r,
        tree_u0=rng.uniform(0, BARK_W_M, n),
        tree_v0=rng.uniform(0, BARK_H_M, n),
        tree_wraps=wraps,
        tree_tone=rng.uniform(0.75, 1.2, n),
        billboards=bill,
        ground=ground,
        macro=macro,
        bark=bark,
        foliage=fol,
        ground_tile_m=sc.ground_tile_m,
        relief=relief,
    )


def _street_world(params: SynthParams, motion: CameraMotion, light: LightField) -> World:
    """The street: walls and paving, no trunks or foliage (the forest's random streams untouched)."""
    walls, ground = build_walls(params, motion)
    none = np.zeros(0)
    bill = Billboards(none, none, none, none, none, none, np.zeros(0, np.int64), none, none, none)
    macro = np.ones((8, 8), np.float32)
    return World(params=params, motion=motion, light=light, tree_xy=np.zeros((0, 2)), tree_r=none, tree_u0=none,
                 tree_v0=none, tree_wraps=np.zeros(0, np.int64), tree_tone=none, billboards=bill, ground=ground,
                 macro=macro, bark=[], foliage=[], ground_tile_m=PAVING_TILE_M, walls=walls)


def _place_trunks(rng: np.random.Generator, sc: SceneParams, path_tree: cKDTree, lo: np.ndarray,
                  hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trunk centres (N, 2) and radii (N,), m: log-uniform radii, 0.4 m apart at least, clear of the path."""
    area = float(np.prod(hi - lo))
    n_cand = int(area * sc.trees_per_100m2 / 100.0 * 1.6)
    xy = _scatter(rng, n_cand, lo, hi)
    r_lo, r_hi = sc.trunk_radius_m
    radius = np.exp(rng.uniform(np.log(r_lo), np.log(r_hi), n_cand))
    d_path, _ = path_tree.query(xy)
    ok = d_path > sc.trail_clearance_m + radius
    xy, radius = xy[ok], radius[ok]
    n_target = int(area * sc.trees_per_100m2 / 100.0 * (ok.mean() if len(ok) else 1.0))
    keep: list[int] = []
    kept = np.empty((len(xy), 2))
    kept_r = np.empty(len(xy))
    for i in range(len(xy)):
        if len(keep) >= n_target:
            break
        k = len(keep)
        if k and (np.hypot(kept[:k, 0] - xy[i, 0], kept[:k, 1] - xy[i, 1]) - kept_r[:k] - radius[i]).min() < 0.4:
            continue
        kept[k], kept_r[k] = xy[i], radius[i]
        keep.append(i)
    return xy[keep], radius[keep]


def _place_billboards(rng: np.random.Generator, sc: SceneParams, path_tree: cKDTree, lo: np.ndarray,
                      hi: np.ndarray, tree_xy: np.ndarray, tree_r: np.ndarray) -> tuple[Billboards, int]:
    """Ground shrubs/ferns (first, with z0 = 0) then low branch sprays on the trunks; and the number of shrubs."""
    area = float(np.prod(hi - lo))
    n = len(tree_r)
    n_shrub = int(area * sc.undergrowth_per_100m2 / 100.0)
    s_xy = _scatter(rng, n_shrub, lo, hi)
    s_d, _ = path_tree.query(s_xy)
    s_xy = s_xy[s_d > sc.trail_clearance_m + 0.3]
    ns = len(s_xy)
    s_w = rng.uniform(0.7, 2.0, ns)
    s_h = s_w * rng.uniform(0.6, 1.0, ns)
    s_z0 = np.zeros(ns)
    n_spray = int(n * sc.foliage_per_tree)
    host = rng.integers(0, max(n, 1), n_spray) if n else np.zeros(0, np.int64)
    ang = rng.uniform(0, 2 * np.pi, n_spray)
    off = tree_r[host] + rng.uniform(0.25, 0.7, n_spray) if n else np.zeros(0)
    b_xy = (tree_xy[host] + np.stack([np.cos(ang), np.sin(ang)], axis=1) * off[:, None]) if n else np.zeros((0, 2))
    b_d = path_tree.query(b_xy)[0] if len(b_xy) else np.zeros(0)
    sel = b_d > sc.trail_clearance_m + 0.5
    b_xy, ang = b_xy[sel], ang[sel]
    nb = len(b_xy)
    b_w = rng.uniform(0.8, 1.8, nb)
    b_h = b_w * rng.uniform(0.7, 1.0, nb)
    b_z0 = rng.uniform(0.8, min(4.5, sc.canopy_height_m - 2.0), nb)
    nt = ns + nb
    bill = Billboards(
        x=np.concatenate([s_xy[:, 0], b_xy[:, 0]]),
        y=np.concatenate([s_xy[:, 1], b_xy[:, 1]]),
        z0=np.concatenate([s_z0, b_z0]),
        width=np.concatenate([s_w, b_w]),
        height=np.concatenate([s_h, b_h]),
        yaw=np.concatenate([rng.uniform(0, np.pi, ns), ang + rng.normal(0, 0.4, nb)]),
        tex=np.concatenate([rng.choice(np.arange(0, N_FOLIAGE_TEX, 2), ns),
                            rng.choice(np.arange(1, N_FOLIAGE_TEX, 2), nb)]).astype(np.int64),
        sway_freq=rng.uniform(0.5, 1.4, nt),
        sway_phase=rng.uniform(0, 2 * np.pi, nt),
        stiffness=np.concatenate([rng.uniform(0.6, 1.0, ns), rng.uniform(0.8, 1.3, nb)]),
    )
    return bill, ns


def _relief(seed: int, relief_m: float) -> np.ndarray | None:
    """Floor height over one RELIEF_TILE_M tile, m (RELIEF_PX square); None for a flat floor. Its own random
    stream: a flat world draws nothing more."""
    if relief_m <= 0:
        return None
    noise = textures.fractal_noise(np.random.default_rng([seed, 0x4E11EF]), (RELIEF_PX, RELIEF_PX), 6, 3)
    return (noise * np.float32(relief_m)).astype(np.float32)
