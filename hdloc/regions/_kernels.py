"""Numba kernels of the region stage: the chamfer distance between two frames (eq. 4.3).

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS


@njit(**NJIT_FLAGS)
def cross_max_dot(a_indptr, a_indices, a_values, colptr, rows, vals, n_b):
    """For two frames A (CSR) and B (its postings), each patch's largest dot with the other
    frame's patches: ``(best_a, best_b)`` — both directions of the chamfer distance (eq. 4.3).

    A patch of A shares a bin with most of B's patches (a frame has few colours), so after
    accumulating its dots over its bins' posting lists the whole row of dots is scanned — one
    branch-free pass over B's patches — rather than keeping a list of the patches touched: twice as
    fast on rendered and real frames, and the same float64 sums in the same order."""
    n_a = a_indptr.shape[0] - 1
    best_a = np.zeros(n_a, np.float64)
    best_b = np.zeros(n_b, np.float64)
    acc = np.zeros(n_b, np.float64)
    for p in range(n_a):
        for j in range(a_indptr[p], a_indptr[p + 1]):
            b = a_indices[j]
            v = np.float64(a_values[j])
            for k in range(colptr[b], colptr[b + 1]):
                acc[rows[k]] += v * vals[k]
        bp = 0.0
        for q in range(n_b):
            d = acc[q]
            if d > bp:
                bp = d
            if d > best_b[q]:
                best_b[q] = d
            acc[q] = 0.0
        best_a[p] = bp
    return best_a, best_b


@njit(**NJIT_FLAGS)
def chamfer_from_best(best_a, best_b):
    """``Σ_q sqrt(2 − 2 best_a) + Σ_q' sqrt(2 − 2 best_b)`` (eq. 4.3)."""
    s = 0.0
    for i in range(best_a.shape[0]):
        s += np.sqrt(max(2.0 - 2.0 * best_a[i], 0.0))
    for i in range(best_b.shape[0]):
        s += np.sqrt(max(2.0 - 2.0 * best_b[i], 0.0))
    return s
