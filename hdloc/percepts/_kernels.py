"""Numba kernels of the percept stage: thinning (nearest other patch), sparse k-means,
nearest-mean segmentation (eq. 4.1/4.2) and per-label sums.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS
from .._core.sparse import gather_dots


@njit(**NJIT_FLAGS)
def nearest_mean(indptr, indices, values, means_t, labels, best, lo=0, hi=-1):
    """Label of the largest dot product ``x_i · y_p`` (eq. 4.1/4.2) and that dot, per patch
    (patches ``[lo, hi)``; ``hi = -1``: to the last).

    ``means_t`` is ``(n_features, K)`` C-contiguous float32. Ties go to the lowest label.
    """
    n = indptr.shape[0] - 1 if hi < 0 else hi
    k = means_t.shape[1]
    dots = np.empty(k, np.float64)
    for q in range(lo, n):
        gather_dots(indptr, indices, values, means_t, q, dots)
        bi = 0
        bv = dots[0]
        for i in range(1, k):
            if dots[i] > bv:
                bv = dots[i]
                bi = i
        labels[q] = bi
        best[q] = bv


@njit(**NJIT_FLAGS)
def label_sums(indptr, indices, values, labels, n_labels, n_features):
    """Dense per-label sums of the patch vectors and per-label counts."""
    sums = np.zeros((n_labels, n_features), np.float64)
    counts = np.zeros(n_labels, np.int64)
    n = indptr.shape[0] - 1
    for q in range(n):
        lab = labels[q]
        counts[lab] += 1
        for j in range(indptr[q], indptr[q + 1]):
            sums[lab, indices[j]] += values[j]
    return sums, counts


@njit(**NJIT_FLAGS)
def nearest_other_dot(indptr, indices, values, colptr, rows, vals):
    """Per patch, the largest dot product with any *other* patch of the same frame (thinning,
    Costello (2011), Ch. IV §III.C–F.1). Each pair is visited once: ``p`` accumulates only over ``q > p``,
    then scans that whole run of dots (most patches share a bin with ``p``: a branch-free scan beats a
    list of the patches touched; the same float64 sums)."""
    n = indptr.shape[0] - 1
    best = np.zeros(n, np.float64)
    acc = np.zeros(n, np.float64)
    lo = colptr[:-1].copy()  # entries before lo[b] belong to patches already done
    hi = colptr[1:]
    for p in range(n):
        for j in range(indptr[p], indptr[p + 1]):
            b = indices[j]
            lo[b] += 1  # skip p itself: it is the first entry left in each of its lists
            v = np.float64(values[j])
            for k in range(lo[b], hi[b]):
                acc[rows[k]] += v * vals[k]
        bp = best[p]
        for q in range(p + 1, n):
            d = acc[q]
            if d > bp:
                bp = d
            if d > best[q]:
                best[q] = d
            acc[q] = 0.0
        best[p] = bp
    return best


@njit(**NJIT_FLAGS)
def kmeans_assign(indptr, indices, values, means_t, sqnorms, labels, start, stop):
    """Assign rows ``[start, stop)`` to the mean minimising ``‖m‖² − 2 x·m`` (Euclidean).
    Returns the number of rows whose label changed."""
    k = means_t.shape[1]
    dots = np.empty(k, np.float64)
    changed = 0
    for q in range(start, stop):
        gather_dots(indptr, indices, values, means_t, q, dots)
        bi = 0
        bv = sqnorms[0] - 2.0 * dots[0]
        for i in range(1, k):
            c = sqnorms[i] - 2.0 * dots[i]
            if c < bv:
                bv = c
                bi = i
        if labels[q] != bi:
            changed += 1
            labels[q] = bi
    return changed


@njit(**NJIT_FLAGS)
def kmeans_sums(indptr, indices, values, labels, k, n_features, start, stop):
    sums = np.zeros((k, n_features), np.float64)
    counts = np.zeros(k, np.int64)
    for q in range(start, stop):
        lab = labels[q]
        counts[lab] += 1
        for j in range(indptr[q], indptr[q + 1]):
            sums[lab, indices[j]] += values[j]
    return sums, counts
