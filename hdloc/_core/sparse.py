"""Sparse building blocks shared by every stage: the inverted index (postings) of a set of
sparse rows, gathered dot products against dense means, exact nearest rows.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .numba_config import NJIT_FLAGS


@njit(inline="always", **NJIT_FLAGS)  # called once per patch: a call costs as much as K=1's work
def gather_dots(indptr, indices, values, means_t, q, dots):
    """``dots[i] = Σ_j values[j] · means_t[indices[j], i]`` over patch ``q``'s non-zeros (float64)."""
    for i in range(dots.shape[0]):
        dots[i] = 0.0
    k = dots.shape[0]
    for j in range(indptr[q], indptr[q + 1]):
        v = np.float64(values[j])
        b = indices[j]
        for i in range(k):  # indexed in place: a row view per non-zero costs a third of the time
            dots[i] += v * means_t[b, i]


@njit(**NJIT_FLAGS)
def accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched):
    """``acc[q] += a_p · b_q`` over B's posting lists, entries ``[lo[b], hi[b])`` of each bin b of
    row p of A; the rows touched are listed in ``touched``; returns how many."""
    m = 0
    for j in range(a_indptr[p], a_indptr[p + 1]):
        b = a_indices[j]
        v = np.float64(a_values[j])
        for k in range(lo[b], hi[b]):
            q = rows[k]
            if acc[q] == 0.0:
                touched[m] = q
                m += 1
            acc[q] += v * vals[k]
    return m


@njit(**NJIT_FLAGS)
def postings(indptr, indices, values, n_features):
    """CSC (per-bin lists of ``(patch, value)``, patches ascending) of a CSR frame."""
    return ordered_postings(indptr, indices, values, n_features, np.arange(indptr.shape[0] - 1))


@njit(**NJIT_FLAGS)
def ordered_postings(indptr, indices, values, n_features, order):
    """CSC of a CSR matrix with each bin's entries in the row order ``order`` (a permutation)."""
    nnz = indptr[indptr.shape[0] - 1]
    colptr = np.zeros(n_features + 1, np.int64)
    for j in range(nnz):
        colptr[indices[j] + 1] += 1
    for b in range(n_features):
        colptr[b + 1] += colptr[b]
    fill = colptr[:-1].copy()
    rows = np.empty(nnz, np.int32)
    vals = np.empty(nnz, np.float32)
    for t in range(order.shape[0]):
        q = order[t]
        for j in range(indptr[q], indptr[q + 1]):
            b = indices[j]
            k = fill[b]
            rows[k] = q
            vals[k] = values[j]
            fill[b] = k + 1
    return colptr, rows, vals


@njit(**NJIT_FLAGS)
def nearest_neighbour(a_indptr, a_indices, a_values, colptr, rows, vals, n_b):
    """Exact nearest neighbour in B (by postings) of every row of A: ``(index, dot)``.
    Ties go to the lowest index; rows sharing no bin with any of B get index 0, dot 0."""
    n_a = a_indptr.shape[0] - 1
    best_i = np.zeros(n_a, np.int64)
    best_d = np.zeros(n_a, np.float64)
    acc = np.zeros(n_b, np.float64)
    touched = np.empty(n_b, np.int32)
    lo, hi = colptr[:-1], colptr[1:]
    for p in range(n_a):
        m = accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched)
        best_i[p], best_d[p] = best_touched(acc, touched, m)
    return best_i, best_d


@njit(**NJIT_FLAGS)
def best_touched(acc, touched, m):
    """The largest of the ``m`` accumulated dots ``acc[touched[:m]]`` (ties: the lowest row; none: row 0,
    dot 0), resetting them to 0 for the next query."""
    bi = 0
    bd = 0.0
    for t in range(m):
        q = touched[t]
        d = acc[q]
        if d > bd or (d == bd and q < bi):
            bd = d
            bi = q
        acc[q] = 0.0
    return bi, bd


@njit(**NJIT_FLAGS)
def sparse_dot(ai, av, bi, bv):
    """Dot product of two sparse vectors with sorted indices (merge)."""
    i = 0
    j = 0
    s = 0.0
    while i < ai.shape[0] and j < bi.shape[0]:
        if ai[i] == bi[j]:
            s += np.float64(av[i]) * bv[j]
            i += 1
            j += 1
        elif ai[i] < bi[j]:
            i += 1
        else:
            j += 1
    return s
