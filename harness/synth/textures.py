"""Procedural, tileable surface textures (albedo in 0..1, float32) with mip pyramids.

Textures are fixed to world surfaces (ground in metres of x/y, bark in metres of arc length/height), so the same
surface point always has the same albedo whatever the viewpoint: what feature trackers need.
"""

from __future__ import annotations

import cv2
import numpy as np


def tileable_noise(rng: np.random.Generator, size: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """Smooth value noise in [0, 1] of shape ``size`` (h, w) with ``cells`` random lattice values, wrapping."""
    ch, cw = cells
    lattice = rng.random((ch, cw)).astype(np.float32)
    tiled = np.tile(lattice, (3, 3))
    h, w = size
    big = cv2.resize(tiled, (3 * w, 3 * h), interpolation=cv2.INTER_CUBIC)
    return np.ascontiguousarray(big[h : 2 * h, w : 2 * w])


def fractal_noise(rng: np.random.Generator, size: tuple[int, int], base_cells: int, octaves: int,
                  aspect: float = 1.0) -> np.ndarray:
    """Sum of octaves of :func:`tileable_noise`, normalised to zero mean and unit standard deviation."""
    out = np.zeros(size, np.float32)
    amp = 1.0
    for k in range(octaves):
        c = base_cells * 2**k
        cells = (max(1, int(round(c * aspect))), c)
        out += amp * tileable_noise(rng, size, cells)
        amp *= 0.55
    out -= out.mean()
    out /= out.std() + 1e-6
    return out


def _draw_wrapped(img: np.ndarray, draw, x: float, y: float, margin: int) -> None:
    """Call ``draw(img, x, y)`` at (x, y) and at its wrapped copies near the edges, so the tile stays seamless."""
    h, w = img.shape[:2]
    xs = [x] + ([x + w] if x < margin else []) + ([x - w] if x > w - margin else [])
    ys = [y] + ([y + h] if y < margin else []) + ([y - h] if y > h - margin else [])
    for yy in ys:
        for xx in xs:
            draw(img, xx, yy)


def leaf_litter(rng: np.random.Generator, size: int, metres: float, contrast: float = 1.0,
                detail: float = 0.0) -> np.ndarray:
    """Forest floor: soil noise under thousands of fallen leaves and twigs, ``size`` px square covering ``metres``.

    ``detail`` (0..1) adds :func:`floor_structure` (fallen branches, roots, moss, low plants); 0 draws nothing more
    and consumes no random numbers, so the texture is the same as without the argument.
    """
    px_per_m = size / metres
    soil = 0.30 + 0.06 * fractal_noise(rng, (size, size), 8, 5)
    img = soil.astype(np.float32)
    _draw_leaves(rng, img, px_per_m, int(metres * metres * 340))
    _draw_twigs(rng, img, px_per_m, int(metres * metres * 6))
    _draw_blobs(rng, img, px_per_m, int(metres * metres * 5))
    if detail > 0:
        floor_structure(rng, img, px_per_m, detail)
    img *= 1.0 + 0.3 * np.clip(fractal_noise(rng, (size, size), 12, 3), -2.5, 2.5)
    img += 0.04 * fractal_noise(rng, (size, size), 64, 2)
    return _finish(img, contrast, 0.35)


def _draw_leaves(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_leaves: int) -> None:
    """Fallen leaves (3-9 cm ellipses, half with a dark rim) into the square tile ``img``, in place."""
    size = img.shape[0]
    margin = int(0.12 * px_per_m)
    xs = rng.random(n_leaves) * size
    ys = rng.random(n_leaves) * size
    lengths = rng.uniform(0.03, 0.09, n_leaves) * px_per_m
    widths = lengths * rng.uniform(0.3, 0.6, n_leaves)
    angles = rng.uniform(0, 180, n_leaves)
    tones = np.clip(rng.normal(0.42, 0.13, n_leaves), 0.08, 0.85)
    edge = rng.random(n_leaves) < 0.5
    for i in range(n_leaves):
        axes = (max(1, int(lengths[i] / 2)), max(1, int(widths[i] / 2)))
        tone = float(tones[i])

        def draw(im: np.ndarray, x: float, y: float, i: int = i, axes: tuple = axes, tone: float = tone) -> None:
            c = (int(x * 4), int(y * 4))
            cv2.ellipse(im, c, (axes[0] * 4, axes[1] * 4), float(angles[i]), 0, 360, tone, -1, cv2.LINE_AA, 2)
            if edge[i]:
                cv2.ellipse(im, c, (axes[0] * 4, axes[1] * 4), float(angles[i]), 0, 360, tone * 0.55, 1,
                            cv2.LINE_AA, 2)

        _draw_wrapped(img, draw, xs[i], ys[i], margin)


def _draw_twigs(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_twigs: int) -> None:
    """Straight dark twigs (8-40 cm) into the square tile ``img``, in place."""
    size = img.shape[0]
    for _ in range(n_twigs):
        x, y = rng.random(2) * size
        length = rng.uniform(0.08, 0.4) * px_per_m
        a = rng.uniform(0, np.pi)
        dx, dy = np.cos(a) * length, np.sin(a) * length
        tone = float(rng.uniform(0.1, 0.25))
        thick = max(1, int(rng.uniform(0.004, 0.012) * px_per_m))

        def draw_twig(im: np.ndarray, x0: float, y0: float, dx: float = dx, dy: float = dy, tone: float = tone,
                      thick: int = thick) -> None:
            cv2.line(im, (int(x0), int(y0)), (int(x0 + dx), int(y0 + dy)), tone, thick, cv2.LINE_AA)

        _draw_wrapped(img, draw_twig, x, y, int(length) + 2)


def _draw_blobs(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_blobs: int) -> None:
    """Moss cushions, stones, bare soil (dark or bright ellipses, 3-14 cm): distinctive mid-scale landmarks."""
    size = img.shape[0]
    for _ in range(n_blobs):
        x, y = rng.random(2) * size
        ax = int(rng.uniform(0.03, 0.14) * px_per_m)
        ay = int(ax * rng.uniform(0.5, 1.0))
        ang = float(rng.uniform(0, 180))
        tone = float(rng.choice([rng.uniform(0.05, 0.15), rng.uniform(0.6, 0.85)]))

        def draw_blob(im: np.ndarray, x0: float, y0: float, ax: int = ax, ay: int = ay, ang: float = ang,
                      tone: float = tone) -> None:
            cv2.ellipse(im, (int(x0), int(y0)), (ax, ay), ang, 0, 360, tone, -1, cv2.LINE_AA)

        _draw_wrapped(img, draw_blob, x, y, ax + 2)


def _polyline(rng: np.random.Generator, x: float, y: float, length_px: float, n_seg: int,
              wiggle: float) -> np.ndarray:
    """(n_seg + 1, 2) points of a meandering line from (x, y), ``length_px`` long, heading wandering by ``wiggle``."""
    a = rng.uniform(0, 2 * np.pi) + np.cumsum(rng.normal(0, wiggle, n_seg))
    steps = np.stack([np.cos(a), np.sin(a)], 1) * (length_px / n_seg)
    return np.concatenate([[[x, y]], [x, y] + np.cumsum(steps, axis=0)])


_SHIFT = 4  # sub-pixel precision of the floor-structure drawing, bits
_SCALE = float(1 << _SHIFT)


def _poly(im: np.ndarray, pts: np.ndarray, tone: float, thick: int) -> None:
    """Anti-aliased open polyline through ``pts`` (pixels, sub-pixel precise)."""
    cv2.polylines(im, [np.round(pts * _SCALE).astype(np.int32)], False, tone, max(1, thick), cv2.LINE_AA, _SHIFT)


def floor_structure(rng: np.random.Generator, img: np.ndarray, px_per_m: float, amount: float) -> None:
    """Draw the floor's larger structure into ``img`` (in place, tileable), as seen from above.

    Per 100 m^2 at ``amount`` = 1: 15 fallen branches (0.6-2.5 m, 2.5-9 cm thick, with a shadow edge, a lit top
    and side twigs), 8 root systems (3-6 meandering roots, 0.5-2 m, tapering), 25 moss carpets (clusters of
    cushions, 0.2-0.7 m across) and 100 low plants (rosettes of 5-9 leaves, 8-25 cm across).
    """
    area = (img.shape[0] / px_per_m) ** 2
    _draw_moss(rng, img, px_per_m, int(area * 0.25 * amount))
    _draw_roots(rng, img, px_per_m, int(area * 0.08 * amount))
    _draw_branches(rng, img, px_per_m, int(area * 0.15 * amount))
    _draw_plants(rng, img, px_per_m, int(area * 1.0 * amount))


def _draw_moss(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_moss: int) -> None:
    """Moss carpets: clusters of 8-19 pale cushions, 0.2-0.7 m across, into ``img`` in place."""
    h, s, S = img.shape[0], _SHIFT, _SCALE
    for _ in range(n_moss):
        x, y = rng.random(2) * h
        r = rng.uniform(0.1, 0.35) * px_per_m
        k = int(rng.integers(8, 20))
        cx = x + rng.normal(0, 0.5, k) * r
        cy = y + rng.normal(0, 0.5, k) * r
        rr = rng.uniform(0.15, 0.45, k) * r
        tones = np.clip(rng.normal(0.62, 0.07, k), 0.4, 0.85)

        def draw_moss(im: np.ndarray, x0: float, y0: float, cx: np.ndarray = cx - x, cy: np.ndarray = cy - y,
                      rr: np.ndarray = rr, tones: np.ndarray = tones) -> None:
            for i in range(len(rr)):
                c = (int((x0 + cx[i]) * S), int((y0 + cy[i]) * S))
                cv2.circle(im, c, int(rr[i] * S), float(tones[i]), -1, cv2.LINE_AA, s)
                cv2.circle(im, c, int(rr[i] * S), float(tones[i] * 0.7), 1, cv2.LINE_AA, s)

        _draw_wrapped(img, draw_moss, x, y, int(2 * r) + 4)


def _draw_roots(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_roots: int) -> None:
    """Root systems: 3-6 meandering, tapering roots (0.5-2 m) from one collar, into ``img`` in place."""
    h = img.shape[0]
    for _ in range(n_roots):
        x, y = rng.random(2) * h
        roots = [(_polyline(rng, 0.0, 0.0, rng.uniform(0.5, 2.0) * px_per_m, 12, 0.25),
                  rng.uniform(0.02, 0.04) * px_per_m, float(rng.uniform(0.16, 0.3)))
                 for _ in range(int(rng.integers(3, 7)))]

        def draw_roots(im: np.ndarray, x0: float, y0: float, roots: list = roots) -> None:
            for pts, w0, tone in roots:
                n = len(pts) - 1
                for i in range(n):  # tapering: thick at the root collar, thin at the tip
                    w = w0 * (1 - 0.8 * i / n)
                    seg = pts[i : i + 2] + [x0, y0]
                    _poly(im, seg + [0.3 * w, 0.3 * w], tone * 0.45, int(w) + 1)
                    _poly(im, seg, tone, int(w))
                    _poly(im, seg - [0.15 * w, 0.15 * w], min(tone * 1.6, 0.9), max(1, int(w * 0.25)))

        _draw_wrapped(img, draw_roots, x, y, int(2.1 * px_per_m))


def _draw_branches(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_branches: int) -> None:
    """Fallen branches (0.6-2.5 m, with side twigs, a shadow edge and a lit top), into ``img`` in place."""
    h = img.shape[0]
    for _ in range(n_branches):
        x, y = rng.random(2) * h
        length = rng.uniform(0.6, 2.5) * px_per_m
        pts = _polyline(rng, 0.0, 0.0, length, 8, 0.12)
        w = rng.uniform(0.025, 0.09) * px_per_m
        tone = float(rng.uniform(0.3, 0.55))
        twigs = []
        for _ in range(int(rng.integers(2, 6))):
            i = int(rng.integers(1, len(pts) - 1))
            twigs.append(_polyline(rng, pts[i, 0], pts[i, 1], rng.uniform(0.15, 0.5) * px_per_m, 4, 0.3))

        def draw_branch(im: np.ndarray, x0: float, y0: float, pts: np.ndarray = pts, w: float = w, tone: float = tone,
                        twigs: list = twigs) -> None:
            off = np.array([x0, y0])
            for tw in twigs:
                _poly(im, tw + off, tone * 0.8, max(1, int(w * 0.3)))
            _poly(im, pts + off + [0.35 * w, 0.35 * w], 0.06, int(w * 1.3) + 1)  # shadow edge
            _poly(im, pts + off, tone, int(w))
            _poly(im, pts + off - [0.2 * w, 0.2 * w], min(tone * 1.5, 0.9), max(1, int(w * 0.3)))  # lit top

        _draw_wrapped(img, draw_branch, x, y, int(length + 0.5 * px_per_m) + 4)


def _draw_plants(rng: np.random.Generator, img: np.ndarray, px_per_m: float, n_plants: int) -> None:
    """Low plants: rosettes of 5-9 leaves, 8-25 cm across, into ``img`` in place."""
    h, s, S = img.shape[0], _SHIFT, _SCALE
    for _ in range(n_plants):
        x, y = rng.random(2) * h
        k = int(rng.integers(5, 10))
        le = rng.uniform(0.04, 0.12) * px_per_m
        a0 = rng.uniform(0, 360)
        tone = float(rng.uniform(0.5, 0.8))

        def draw_plant(im: np.ndarray, x0: float, y0: float, k: int = k, le: float = le, a0: float = a0,
                       tone: float = tone) -> None:
            for i in range(k):
                ang = a0 + 360.0 * i / k
                c = (x0 + 0.5 * le * np.cos(np.radians(ang)), y0 + 0.5 * le * np.sin(np.radians(ang)))
                cc = (int(c[0] * S), int(c[1] * S))
                axes = (int(0.5 * le * S), int(0.18 * le * S) + 1)
                cv2.ellipse(im, cc, axes, ang, 0, 360, tone, -1, cv2.LINE_AA, s)
                cv2.ellipse(im, cc, axes, ang, 0, 360, tone * 0.6, 1, cv2.LINE_AA, s)
            cv2.circle(im, (int(x0 * S), int(y0 * S)), int(0.12 * le * S) + 1, tone * 0.4, -1, cv2.LINE_AA, s)

        _draw_wrapped(img, draw_plant, x, y, int(le) + 4)


def bark(rng: np.random.Generator, width: int, height: int, contrast: float = 1.0) -> np.ndarray:
    """Bark: vertical ridges and fissures with lichen blotches, tileable; ``width`` wraps round the trunk."""
    ridges = fractal_noise(rng, (height, width), 10, 4, aspect=0.25)
    fissures = np.abs(fractal_noise(rng, (height, width), 24, 3, aspect=0.12))
    img = 0.33 + 0.07 * ridges - 0.09 * np.exp(-fissures * 3.0)
    img += 0.035 * fractal_noise(rng, (height, width), 48, 2)
    n_knots = int(width * height / 60000)
    for _ in range(n_knots):
        x, y = rng.random(2) * (width, height)
        ax, ay = int(rng.uniform(6, 22)), int(rng.uniform(4, 12))
        tone = float(rng.uniform(0.05, 0.15))

        def draw_knot(im: np.ndarray, x0: float, y0: float, ax: int = ax, ay: int = ay, tone: float = tone) -> None:
            cv2.ellipse(im, (int(x0), int(y0)), (ax, ay), 0, 0, 360, tone, -1, cv2.LINE_AA)
            cv2.ellipse(im, (int(x0), int(y0)), (ax + 3, ay + 3), 0, 0, 360, tone + 0.25, 2, cv2.LINE_AA)

        _draw_wrapped(img, draw_knot, x, y, 30)
    n_lichen = int(width * height / 4000)
    for _ in range(n_lichen):
        x, y = rng.random(2) * (width, height)
        r = int(rng.uniform(3, 22))
        tone = float(rng.uniform(0.45, 0.75))

        def draw(im: np.ndarray, x0: float, y0: float, r: int = r, tone: float = tone) -> None:
            cv2.circle(im, (int(x0), int(y0)), r, tone, -1, cv2.LINE_AA)

        _draw_wrapped(img, draw, x, y, 20)
    return _finish(img.astype(np.float32), contrast, 0.33)


def foliage(rng: np.random.Generator, size: int, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """A shrub or branch spray: (albedo, alpha) of ``size`` px square; alpha 1 on leaves, 0 between them."""
    albedo = np.zeros((size, size), np.float32)
    alpha = np.zeros((size, size), np.float32)
    if kind == "fern":
        n_fronds = rng.integers(5, 9)
        for _ in range(n_fronds):
            a = rng.uniform(np.pi * 0.15, np.pi * 0.85)
            length = rng.uniform(0.55, 0.95) * size
            x0, y0 = size / 2 + rng.normal(0, size * 0.04), size - 1
            pts = 24
            for k in range(pts):
                f = k / pts
                x = x0 + np.cos(a) * length * f
                y = y0 - np.sin(a) * length * f + 0.25 * length * f * f
                leaf = (1 - f) * size * 0.06 + 2
                tone = float(np.clip(rng.normal(0.45, 0.12), 0.15, 0.8))
                for side in (-1, 1):
                    ang = np.degrees(-a) + side * 60
                    c = (int(x), int(y))
                    cv2.ellipse(albedo, c, (int(leaf), max(1, int(leaf * 0.35))), ang, 0, 360, tone, -1, cv2.LINE_AA)
                    cv2.ellipse(alpha, c, (int(leaf), max(1, int(leaf * 0.35))), ang, 0, 360, 1.0, -1, cv2.LINE_AA)
    else:  # "leaves": a branch spray of broad leaves
        n = int(rng.integers(140, 260))
        cx, cy = size / 2, size / 2
        for _ in range(n):
            r = abs(rng.normal(0, 0.22)) * size
            t = rng.uniform(0, 2 * np.pi)
            x, y = cx + r * np.cos(t), cy + r * np.sin(t) * 0.9
            if not (0 <= x < size and 0 <= y < size):
                continue
            le = rng.uniform(0.025, 0.06) * size
            tone = float(np.clip(rng.normal(0.5, 0.14), 0.12, 0.9))
            ang = float(rng.uniform(0, 180))
            axes = (int(le), max(1, int(le * 0.5)))
            cv2.ellipse(albedo, (int(x), int(y)), axes, ang, 0, 360, tone, -1, cv2.LINE_AA)
            cv2.ellipse(albedo, (int(x), int(y)), axes, ang, 0, 360, tone * 0.6, 1, cv2.LINE_AA)
            cv2.ellipse(alpha, (int(x), int(y)), axes, ang, 0, 360, 1.0, -1, cv2.LINE_AA)
        for _ in range(int(rng.integers(3, 7))):
            t = rng.uniform(0, 2 * np.pi)
            cv2.line(albedo, (int(cx), int(cy)), (int(cx + np.cos(t) * size * 0.4), int(cy + np.sin(t) * size * 0.4)),
                     0.2, max(1, size // 120), cv2.LINE_AA)
            cv2.line(alpha, (int(cx), int(cy)), (int(cx + np.cos(t) * size * 0.4), int(cy + np.sin(t) * size * 0.4)),
                     1.0, max(1, size // 120), cv2.LINE_AA)
    albedo += 0.05 * fractal_noise(rng, (size, size), 32, 2) * (alpha > 0)
    return np.clip(albedo, 0.02, 1.0), alpha


def remap_points(src: np.ndarray, mx: np.ndarray, my: np.ndarray, border: int) -> np.ndarray:
    """Bilinear samples of ``src`` at N scattered points (float32 coordinates) -> (N,) or (N, channels)."""
    n = mx.size
    cols = 1024
    rows = max(1, -(-n // cols))
    pad = rows * cols - n
    fx = np.concatenate([mx.reshape(-1), np.zeros(pad, np.float32)]).astype(np.float32).reshape(rows, cols)
    fy = np.concatenate([my.reshape(-1), np.zeros(pad, np.float32)]).astype(np.float32).reshape(rows, cols)
    out = cv2.remap(src, fx, fy, cv2.INTER_LINEAR, borderMode=border)
    out = out.reshape(rows * cols, -1)[:n]
    return out if src.ndim == 3 else out.reshape(-1)


def _finish(img: np.ndarray, contrast: float, mean: float) -> np.ndarray:
    img = mean + (img - img.mean()) * contrast
    return np.clip(img, 0.02, 1.0).astype(np.float32)


def pyramid(img: np.ndarray, levels: int) -> list[np.ndarray]:
    """Mip levels 0..levels-1 (each half the size of the previous), wrapping at the borders."""
    out = [np.ascontiguousarray(img)]
    for _ in range(levels - 1):
        prev = out[-1]
        if min(prev.shape[:2]) < 8:
            break
        out.append(_down(prev))
    return out


def _down(img: np.ndarray) -> np.ndarray:
    """Halve with a wrap-around box filter (pyrDown has no wrap border)."""
    h, w = img.shape[:2]
    h2, w2 = h // 2 * 2, w // 2 * 2
    a = img[:h2, :w2]
    return np.ascontiguousarray(0.25 * (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]))
