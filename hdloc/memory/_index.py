"""The inverted-file index of the patch memories (beyond the thesis): its settings, its spherical
k-means centroids, and each row's list."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..features.extract import PatchFeatures
from ..percepts._kernels import nearest_mean
from ..percepts.learning import stack_features

__all__ = ["assign_lists", "learn_centroids"]


def assign_lists(indptr, indices, values, cent_t, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """The nearest centroid (column of ``cent_t``) of rows ``[lo, hi)``."""
    labels = np.zeros(indptr.shape[0] - 1, np.int32)
    best = np.zeros(indptr.shape[0] - 1, np.float64)
    if hi > lo:
        nearest_mean(indptr, indices, values, cent_t, labels, best, lo, hi)
    return labels[lo:hi], best[lo:hi]


def learn_centroids(features: Sequence[PatchFeatures], index, remembered: bool = False) -> np.ndarray:
    """Spherical k-means centroids (unit rows, float32) of up to ``index.sample`` patches drawn
    from ``features`` (seeded: the same frames give the same index)."""
    from ..percepts.learning import kmeans_sparse

    rng = np.random.default_rng(0)
    sizes = np.array([f.n_patches for f in features])
    total = int(sizes.sum())
    pick = np.sort(rng.choice(total, size=min(total, index.sample), replace=False))
    starts = np.concatenate([[0], np.cumsum(sizes)])
    keep = [pick[(pick >= a) & (pick < b)] - a for a, b in zip(starts[:-1], starts[1:])]
    ip, ix, vv = stack_features(list(features), keep)
    k = min(index.n_lists(total, remembered), pick.size)
    means = kmeans_sparse(ip, ix, vv, features[0].n_features, k, rng, max_iter=index.iterations, threads=2)[0]
    norm = np.linalg.norm(means, axis=1, keepdims=True)
    return (means / np.where(norm > 0, norm, 1.0)).astype(np.float32)
