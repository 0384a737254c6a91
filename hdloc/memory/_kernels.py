"""Numba kernels of the memories: greedy leader selection of remembered patches, DTW alignment.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS
from .._core.sparse import sparse_dot


@njit(**NJIT_FLAGS)
def greedy_leaders(indptr, indices, values, cand, min_dot):
    """Leader selection inside one frame: walk the candidate rows in order and keep a row
    unless its dot with a row already kept is at least ``min_dot``; returns a bool per candidate."""
    n = cand.shape[0]
    keep = np.zeros(n, np.bool_)
    kept = np.empty(n, np.int64)
    m = 0
    for t in range(n):
        p = cand[t]
        pi = indices[indptr[p] : indptr[p + 1]]
        pv = values[indptr[p] : indptr[p + 1]]
        ok = True
        for s in range(m):
            q = kept[s]
            if sparse_dot(indices[indptr[q] : indptr[q + 1]], values[indptr[q] : indptr[q + 1]], pi, pv) >= min_dot:
                ok = False
                break
        if ok:
            keep[t] = True
            kept[m] = p
            m += 1
    return keep


@njit(**NJIT_FLAGS)
def dtw_alignment(dist):
    """Dynamic time warping of a tour (rows) onto a remembered tour (columns) over ``dist``
    (T × N): the monotone path from (0, 0) to (T−1, N−1), steps (1, 1), (1, 0), (0, 1),
    minimising the summed distance. Returns, for every row, the column of least distance among
    those the path visits on it (int64, T; the first of equals); path ties prefer the diagonal,
    then (1, 0)."""
    t, n = dist.shape
    cost = np.empty((t, n), np.float64)
    cost[0, 0] = dist[0, 0]
    for j in range(1, n):
        cost[0, j] = cost[0, j - 1] + dist[0, j]
    for i in range(1, t):
        cost[i, 0] = cost[i - 1, 0] + dist[i, 0]
        for j in range(1, n):
            a, b, c = cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1]
            m = a if (a <= b and a <= c) else (b if b <= c else c)
            cost[i, j] = dist[i, j] + m
    out = np.empty(t, np.int64)
    i, j = t - 1, n - 1
    out[i] = j
    while i > 0 or j > 0:
        row = i
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            a, b, c = cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1]
            if a <= b and a <= c:
                i -= 1
                j -= 1
            elif b <= c:
                i -= 1
            else:
                j -= 1
        if i != row or dist[i, j] <= dist[i, out[i]]:  # walking back: a row's columns come last to first
            out[i] = j
    return out
