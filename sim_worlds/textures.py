"""Seeded numpy textures with realistic fine variation (paint noise, grout, scuffs), so patch
histograms are not trivially clean. Every texture is ``(size, size, 3)`` uint8 and tiles
seamlessly; ``metres`` says how many metres one repeat spans."""

from __future__ import annotations

import cv2
import numpy as np

from .plan import TileStyle, WallStyle

SIZE = 256


def _smooth_noise(rng: np.random.Generator, size: int, scale: int, amp: float) -> np.ndarray:
    """Tileable low-frequency noise: blur wrapped white noise."""
    n = rng.standard_normal((size, size)).astype(np.float32)
    k = scale | 1
    big = np.pad(n, k, mode="wrap")
    big = cv2.GaussianBlur(big, (0, 0), scale / 2)
    out = big[k:-k, k:-k]
    return out / (out.std() + 1e-6) * amp


def _finish(img: np.ndarray, rng: np.random.Generator, fine: float = 0.02, scuffs: int = 0) -> np.ndarray:
    h, w = img.shape[:2]
    img = img * (1.0 + _smooth_noise(rng, h, 24, 0.03))[..., None]
    img = img + rng.normal(0, fine, img.shape).astype(np.float32)
    for _ in range(scuffs):
        cy, cx = rng.integers(0, h), rng.integers(0, w)
        r = int(rng.integers(2, 6))
        yy, xx = np.ogrid[:h, :w]
        dist = np.hypot(((yy - cy + h // 2) % h) - h // 2, ((xx - cx + w // 2) % w) - w // 2)
        img = img * np.where(dist < r, 0.85, 1.0)[..., None]
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)


def wall_texture(style: WallStyle, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Texture of a wall style and the metres one repeat spans."""
    base = np.array(style.base, np.float32)
    acc = np.array(style.accent, np.float32)
    img = np.ones((SIZE, SIZE, 3), np.float32) * base
    metres = 2.0
    if style.pattern == "panels":
        metres = 2 * style.panel_width
        seam = max(2, SIZE // 80)
        for x0 in (0, SIZE // 2):
            img[:, x0 : x0 + seam] = acc
        img[SIZE // 2 : SIZE // 2 + seam // 2] = base * 0.93
    elif style.pattern == "brick":
        metres = 1.0
        rows = 8
        bh = SIZE // rows
        for r in range(rows):
            img[r * bh : r * bh + 2] = acc
            off = (SIZE // 8) if r % 2 else 0
            for x0 in range(off, SIZE + off, SIZE // 4):
                img[r * bh : (r + 1) * bh, x0 % SIZE : x0 % SIZE + 2] = acc
            img[r * bh + 2 : (r + 1) * bh] *= 1.0 + rng.normal(0, 0.04)
    elif style.pattern == "glass":
        img = img * (1.0 + _smooth_noise(rng, SIZE, 60, 0.08))[..., None]
    return _finish(img, rng, scuffs=3 if style.pattern in ("paint", "stripe") else 0), metres


def tile_texture(style: TileStyle, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Floor tiles with grout and a dark stripe row every ``stripe_every`` tiles."""
    n = min(style.stripe_every, 16) if style.stripe_every < 1000 else 8
    metres = n * style.tile_size
    img = np.ones((SIZE, SIZE, 3), np.float32) * np.array(style.base, np.float32)
    px = SIZE // n
    for i in range(n):
        for j in range(n):
            img[i * px : (i + 1) * px, j * px : (j + 1) * px] *= 1.0 + rng.normal(0, 0.03)
    if style.stripe_every < 1000:  # stripes both ways, so every hallway crosses them
        img[0 : px // 2] = np.array(style.stripe, np.float32)
        img[:, 0 : px // 2] = np.array(style.stripe, np.float32)
    grout = np.array(style.base, np.float32) * 0.75
    for k in range(n):
        img[k * px : k * px + 1] = grout
        img[:, k * px : k * px + 1] = grout
    return _finish(img, rng, fine=0.015, scuffs=4), metres


def ceiling_texture(rgb, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Acoustic ceiling tiles (0.6 m) with a metal grid."""
    img = np.ones((SIZE, SIZE, 3), np.float32) * np.array(rgb, np.float32)
    img += rng.normal(0, 0.03, (SIZE, SIZE, 1)).astype(np.float32)
    for k in (0, SIZE // 2):
        img[k : k + 2] = 0.6
        img[:, k : k + 2] = 0.6
    return _finish(img, rng, fine=0.01), 1.2


def poster_texture(rng: np.random.Generator, bold: bool = True) -> np.ndarray:
    """A poster. ``bold``: saturated colour blocks covering most of it (a grid of 2-3 × 2-4 blocks of
    evenly spread hues, on a thin white margin) — what a colour feature sees at once; otherwise the
    pale kind: six small random blocks on white, mostly white (the ``pale_poster`` object)."""
    img = np.ones((SIZE, SIZE, 3), np.float32) * 0.95
    if not bold:
        for _ in range(6):
            y0, x0 = rng.integers(0, SIZE - 40, 2)
            h, w = rng.integers(20, 120, 2)
            img[y0 : y0 + h, x0 : x0 + w] = rng.uniform(0, 1, 3)
        return _finish(img, rng, fine=0.01)
    import colorsys

    rows, cols = int(rng.integers(2, 4)), int(rng.integers(2, 5))
    margin, gap = SIZE // 24, SIZE // 128
    hue0 = float(rng.uniform(0, 1))
    ys = np.linspace(margin, SIZE - margin, rows + 1).astype(int)
    xs = np.linspace(margin, SIZE - margin, cols + 1).astype(int)
    order = rng.permutation(rows * cols)
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        hue = (hue0 + order[k] / (rows * cols)) % 1.0
        rgb = colorsys.hsv_to_rgb(hue, float(rng.uniform(0.8, 1.0)), float(rng.uniform(0.75, 1.0)))
        img[ys[r] + gap : ys[r + 1] - gap, xs[c] + gap : xs[c + 1] - gap] = rgb
    return _finish(img, rng, fine=0.01)
