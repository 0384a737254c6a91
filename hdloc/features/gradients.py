"""A frame's grey structure as per-cell histograms of gradient orientation (beyond the thesis): for
frames without colour (night cameras), where the place recogniser cannot use hue and saturation."""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

__all__ = ["cell_map", "gradient_histograms", "GRADIENT_CELLS"]

#: the cells (rows, cols) of the place recogniser's grey descriptor
GRADIENT_CELLS = (6, 8)


def cell_map(shape: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """(H, W) int32: the cell of every pixel, cells of equal size row by row."""
    h, w = shape
    r = np.arange(h)[:, None] * cells[0] // h
    c = np.arange(w)[None, :] * cells[1] // w
    return np.ascontiguousarray(r * cells[1] + c, np.int32)


@lru_cache(maxsize=16)
def _cells(shape: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """:func:`cell_map`, made once per frame size (read only)."""
    m = cell_map(shape, cells).astype(np.int64)
    m.flags.writeable = False
    return m


def gradient_histograms(
    frame: np.ndarray, cells: tuple[int, int] = GRADIENT_CELLS, bins: int = 8, width: int = 120
) -> np.ndarray:
    """Per image cell (``cells``: rows, cols), the histogram of the luminance's gradient orientations
    (``bins`` over 0..180°, unsigned: a dark-to-light edge and a light-to-dark one count alike),
    each pixel weighted by its gradient magnitude; the luminance is first resized to ``width`` pixels
    (area averaging; a narrower frame is kept as it is) and differentiated by 3×3 Sobel filters. Each
    cell's histogram is square-rooted and scaled to unit length, the whole to unit length (float32,
    flat): brightness and contrast drop out, and an edge that moves within its cell — a robot a lane
    over, a camera a little higher — moves no weight (a thumbnail's pixels would)."""
    g = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    if g.shape[1] > width:
        g = cv2.resize(g, (width, max(1, round(g.shape[0] * width / g.shape[1]))), interpolation=cv2.INTER_AREA)
    g = g.astype(np.float32)
    gx, gy = cv2.Sobel(g, cv2.CV_32F, 1, 0), cv2.Sobel(g, cv2.CV_32F, 0, 1)
    angle = np.mod(np.arctan2(gy, gx), np.pi)
    b = np.minimum((angle * (bins / np.pi)).astype(np.int64), bins - 1)
    cell = _cells(g.shape, tuple(cells))
    hist = np.bincount((cell * bins + b).ravel(), np.hypot(gx, gy).ravel(), cells[0] * cells[1] * bins)
    hist = np.sqrt(hist.reshape(-1, bins)).astype(np.float32)
    hist /= np.linalg.norm(hist, axis=1, keepdims=True) + 1e-6
    out = hist.ravel()
    return out / max(float(np.linalg.norm(out)), 1e-12)
