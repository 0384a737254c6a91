"""Slow, obviously right numpy references of the numba kernels (after stumpy's tests/naive.py)."""

from __future__ import annotations

import cv2
import numpy as np


def bin_image(frame: np.ndarray, hue_bins=100, sat_bins=10, val_bins=10, achromatic_saturation=None) -> np.ndarray:
    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL).astype(np.float64) / 255.0
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]

    def q(x, n):
        return np.minimum(np.floor(x * n), n - 1).astype(np.int64)

    hb, sb, vb = q(h, hue_bins), q(s, sat_bins), q(v, val_bins)
    if achromatic_saturation is not None:
        hb = np.where(s < achromatic_saturation, 0, hb)
    return hb * sat_bins * val_bins + sb * val_bins + vb


def patch_features_dense(
    frame: np.ndarray, patch=15, hop=10, hue_bins=100, sat_bins=10, val_bins=10, achromatic_saturation=None
) -> np.ndarray:
    """Dense (Q, n_bins) matrix of L2-normalised patch pdfs, row-major over the grid."""
    codes = bin_image(frame, hue_bins, sat_bins, val_bins, achromatic_saturation)
    n_bins = hue_bins * sat_bins * val_bins
    rows = (frame.shape[0] - patch) // hop + 1
    cols = (frame.shape[1] - patch) // hop + 1
    out = np.zeros((rows * cols, n_bins))
    for r in range(rows):
        for c in range(cols):
            block = codes[r * hop : r * hop + patch, c * hop : c * hop + patch].ravel()
            pdf = np.bincount(block, minlength=n_bins) / block.size
            out[r * cols + c] = pdf / np.linalg.norm(pdf)
    return out


def nearest_mean(dense: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dots = dense.astype(np.float64) @ means.astype(np.float64).T
    labels = np.argmax(dots, axis=1)
    best = dots[np.arange(dots.shape[0]), labels]
    return labels, np.sqrt(np.maximum(2 - 2 * best, 0))


def image_percept_means(dense: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    out = np.zeros((k, dense.shape[1]))
    for i in range(k):
        sel = dense[labels == i]
        if len(sel):
            m = sel.mean(axis=0)
            out[i] = m / np.linalg.norm(m)
    return out


def nearest_other_dot(dense: np.ndarray) -> np.ndarray:
    g = dense.astype(np.float64) @ dense.astype(np.float64).T
    np.fill_diagonal(g, -np.inf)
    return np.maximum(g.max(axis=1), 0.0) if len(g) > 1 else np.zeros(len(g))


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric chamfer distance between two sets of unit vectors, by brute force (eq. 4.3)."""
    d = np.sqrt(np.maximum(((a[:, None, :].astype(np.float64) - b[None, :, :]) ** 2).sum(-1), 0))
    return float(d.min(axis=1).sum() + d.min(axis=0).sum())


def area_distance(dense: np.ndarray, local_means: np.ndarray) -> float:
    """Eq. 4.5 for one region, by the book: segment, average per label, normalise, sum distances."""
    labels, _ = nearest_mean(dense, local_means)
    total = 0.0
    for i in np.unique(labels):
        y = dense[labels == i].mean(axis=0)
        y = y / np.linalg.norm(y)
        total += np.linalg.norm(local_means[i].astype(np.float64) - y)
    return total


def kmeans_step(dense: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = ((dense[:, None, :] - means[None]) ** 2).sum(-1)
    labels = d.argmin(axis=1)
    new = means.copy()
    for i in range(len(means)):
        if (labels == i).any():
            new[i] = dense[labels == i].mean(axis=0)
    return labels, new


def dtw_paths(dist: np.ndarray) -> tuple[float, list[list[tuple[int, int]]]]:
    """Every minimum-cost monotone path (steps (1,1), (1,0), (0,1)) from (0,0) to the far corner,
    by exhaustive recursion — for tiny matrices only. Returns the cost and the paths."""
    t, n = dist.shape
    best: list = [np.inf, []]

    def walk(i, j, cost, path):
        cost += dist[i, j]
        path = path + [(i, j)]
        if cost > best[0] + 1e-12:
            return
        if (i, j) == (t - 1, n - 1):
            if cost < best[0] - 1e-12:
                best[0], best[1] = cost, [path]
            else:
                best[1].append(path)
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            if i + di < t and j + dj < n:
                walk(i + di, j + dj, cost, path)

    walk(0, 0, 0.0, [])
    return best[0], best[1]


def best_column_per_row(path: list[tuple[int, int]], dist: np.ndarray) -> np.ndarray:
    """Per row, the path's column of least distance on it (the first of equals)."""
    out = np.full(dist.shape[0], -1)
    for i, j in path:
        if out[i] < 0 or dist[i, j] < dist[i, out[i]]:
            out[i] = j
    return out
