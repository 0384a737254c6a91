"""Numba kernels of the region stage: the chamfer distance between two frames (eq. 4.3).

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS
from .._core.sparse import accumulate


@njit(**NJIT_FLAGS)
def cross_max_dot(a_indptr, a_indices, a_values, colptr, rows, vals, n_b):
    """For two frames A (CSR) and B (its postings), each patch's largest dot with the other
    frame's patches: ``(best_a, best_b)`` — both directions of the chamfer distance (eq. 4.3)."""
    n_a = a_indptr.shape[0] - 1
    best_a = np.zeros(n_a, np.float64)
    best_b = np.zeros(n_b, np.float64)
    acc = np.zeros(n_b, np.float64)
    touched = np.empty(n_b, np.int32)
    lo, hi = colptr[:-1], colptr[1:]
    for p in range(n_a):
        m = accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched)
        bp = 0.0
        for t in range(m):
            q = touched[t]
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
