"""Procedural textures of the synthetic street (albedo in 0..1, float32, tileable): building facades in brick or
plaster with windows and doors, and a paved ground of stone setts.

A facade tile is one bay of one storey (``FACADE_TILE_M`` wide and high), repeated along the wall and up it; the
ground tile is ``PAVING_TILE_M`` square of the world's x/y, as the forest floor is.
"""

from __future__ import annotations

import cv2
import numpy as np

from harness.synth.textures import _finish, fractal_noise, pyramid

FACADE_TILE_M = (3.2, 3.0)  # width along the wall, height of one storey, m
FACADE_PX_PER_M = 160
PAVING_TILE_M = 8.0
PAVING_PX = 2048  # = the forest floor's GROUND_PX: the renderer samples both alike
N_FACADE_TEX = 4  # brick, plaster, brick with a door, plaster with a door


def _brick(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """Running-bond brick courses (0.065 m bricks, 0.01 m mortar joints) with per-brick tone."""
    img = np.full((h, w), 0.55, np.float32)  # mortar
    course = FACADE_PX_PER_M * 0.075
    brick = FACADE_PX_PER_M * 0.225
    for row in range(int(np.ceil(h / course))):
        y0 = int(round(row * course))
        offset = 0.5 * brick * (row % 2)
        for k in range(-1, int(np.ceil(w / brick)) + 1):
            x0 = int(round(k * brick + offset))
            tone = float(rng.uniform(0.26, 0.46))
            cv2.rectangle(img, (x0 + 1, y0 + 1), (int(round(x0 + brick)) - 2, int(round(y0 + course)) - 2),
                          tone, -1)
    return img + 0.03 * fractal_noise(rng, (h, w), 40, 2)


def _plaster(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """Smooth render with faint stains and a fine grain."""
    base = 0.58 + 0.05 * fractal_noise(rng, (h, w), 4, 3)
    return (base + 0.015 * fractal_noise(rng, (h, w), 64, 2)).astype(np.float32)


def _opening(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, glass: float) -> None:
    """A window or door: a pale frame round dark glass (or a panel) with mullions."""
    cv2.rectangle(img, (x0 - 6, y0 - 6), (x1 + 6, y1 + 8), 0.75, -1)
    cv2.rectangle(img, (x0, y0), (x1, y1), glass, -1)
    cx, cy = (x0 + x1) // 2, (y0 + y1) // 2
    cv2.line(img, (cx, y0), (cx, y1), 0.7, 4)
    cv2.line(img, (x0, cy), (x1, cy), 0.7, 4)


def facade(rng: np.random.Generator, kind: int, contrast: float = 1.0) -> np.ndarray:
    """One facade tile (one bay of one storey, image row 0 at the top of the storey): brick (kinds 0, 2) or
    plaster (1, 3) with a window; kinds 2 and 3 have a door instead (the ground floor's)."""
    w, h = (int(round(v * FACADE_PX_PER_M)) for v in FACADE_TILE_M)
    img = _brick(rng, h, w) if kind % 2 == 0 else _plaster(rng, h, w)
    if kind >= 2:  # a door 1.1 m wide, 2.3 m high, standing on the ground
        x0, x1 = int(w / 2 - 0.55 * FACADE_PX_PER_M), int(w / 2 + 0.55 * FACADE_PX_PER_M)
        _opening(img, x0, int(h - 2.3 * FACADE_PX_PER_M), x1, h - 8, float(rng.uniform(0.12, 0.25)))
    else:  # a window 1.3 m wide, 1.5 m high, its sill 0.9 m above the floor
        x0, x1 = int(w / 2 - 0.65 * FACADE_PX_PER_M), int(w / 2 + 0.65 * FACADE_PX_PER_M)
        _opening(img, x0, int(h - 2.4 * FACADE_PX_PER_M), x1, int(h - 0.9 * FACADE_PX_PER_M),
                 float(rng.uniform(0.08, 0.16)))
    cv2.rectangle(img, (0, 0), (w, 5), 0.68, -1)  # the floor's cornice band
    return _finish(img.astype(np.float32), contrast, float(img.mean()))


def paving(rng: np.random.Generator, contrast: float = 1.0) -> np.ndarray:
    """Concrete flagstones (0.6 x 0.6 m, staggered rows) with thin dark joints, wear and stains, tileable."""
    size = PAVING_PX
    px = size / PAVING_TILE_M
    img = np.full((size, size), 0.36, np.float32)  # the joints
    stone = 0.6 * px
    n = int(round(size / stone))
    stone = size / n  # a whole number of stones per tile: seamless
    for row in range(n):
        y0 = int(round(row * stone))
        off = 0.5 * stone * (row % 2)
        for k in range(-1, n + 1):
            x0 = int(round(k * stone + off))
            tone = float(rng.uniform(0.47, 0.53))
            cv2.rectangle(img, (max(x0 + 2, 0), y0 + 2), (min(int(round(x0 + stone)) - 2, size - 1),
                                                          int(round(y0 + stone)) - 2), tone, -1)
    img *= 1.0 + 0.08 * np.clip(fractal_noise(rng, (size, size), 6, 3), -2.5, 2.5)
    img += 0.015 * fractal_noise(rng, (size, size), 96, 2)
    return _finish(img, contrast, 0.45)


def street_textures(seed: int, contrast: float) -> tuple[list[np.ndarray], list[list[np.ndarray]]]:
    """Mip pyramids of the paved ground and of the :data:`N_FACADE_TEX` facade tiles, from their own random
    stream."""
    rng = np.random.default_rng([seed, 0x57EE7])
    ground = pyramid(paving(rng, contrast), 8)
    facades = [pyramid(facade(rng, k, contrast), 7) for k in range(N_FACADE_TEX)]
    return ground, facades
