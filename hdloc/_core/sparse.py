"""Sparse building blocks shared by every stage: the inverted index (postings) of a set of
sparse rows, gathered dot products against dense means, exact nearest rows.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

from typing import NamedTuple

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


#: a query whose dots would cost more than this share of walking its whole lists is accumulated
#: instead: little is lost on a patch like no remembered one (Gardens Point, day_right against
#: day_left, one run, before the look-ups: 0.1, 0.2, 0.4 and 1.0 gave 1.05, 1.08, 1.10 and 0.94x the
#: plain search's speed; 1.51, 1.53, 1.47 and 1.18x on frames of the remembered traversal)
_BUDGET = 0.2
_LOOK = 2  # how many of the query's next bins a row's bound looks up before its dot is computed
_SLACK = 1e-6  # bounds are widened by this much, so rounding never prunes a row that could win or tie


@njit(**NJIT_FLAGS)
def row_norms2(indptr, values):
    """Each CSR row's squared L2 length (float64)."""
    n = indptr.shape[0] - 1
    out = np.zeros(n, np.float64)
    for q in range(n):
        s = 0.0
        for j in range(indptr[q], indptr[q + 1]):
            s += np.float64(values[j]) * values[j]
        out[q] = s
    return out


@njit(**NJIT_FLAGS)
def by_value(colptr, rows, vals):
    """Postings with each bin's entries by value, largest first (ties: the lower row first)."""
    v_rows, v_vals = rows.copy(), vals.copy()
    for b in range(colptr.shape[0] - 1):
        lo, hi = colptr[b], colptr[b + 1]
        if hi - lo > 1:
            o = np.argsort(-vals[lo:hi], kind="mergesort")  # stable: rows stay ascending among equal values
            v_rows[lo:hi] = rows[lo:hi][o]
            v_vals[lo:hi] = vals[lo:hi][o]
    return v_rows, v_vals


class RowIndex(NamedTuple):
    """What :func:`nearest_rows` searches: a CSR matrix's rows, their postings in row order and in
    value order, and the largest squared row length."""

    colptr: np.ndarray
    rows: np.ndarray
    vals: np.ndarray
    v_rows: np.ndarray
    v_vals: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    max_norm2: float
    n_rows: int


def row_index(indptr, indices, values, n_features: int) -> RowIndex:
    """The :class:`RowIndex` of CSR rows (int64 ``indptr``, int32 ``indices``, float32 ``values``)."""
    colptr, rows, vals = postings(indptr, indices, values, n_features)
    n = indptr.shape[0] - 1
    top = float(row_norms2(indptr, values).max()) if n else 1.0
    return RowIndex(colptr, rows, vals, *by_value(colptr, rows, vals), indptr, indices, values, top, n)


def nearest_rows(a_indptr, a_indices, a_values, index: RowIndex, floor: float = 0.0, enough: bool = False):
    """The nearest row (largest dot; ties: the lowest) of ``index`` for every CSR row of A, exact where
    it reaches ``floor`` (:func:`nearest_by_value`; ``enough``: stop at the first row reaching it).
    Returns (rows int64, dots float64).

    The index holds B's postings in row order and in value order, largest first (:func:`by_value`),
    its CSR rows and their largest squared length.
    A query's bins are taken largest value first. A row of B whose first bin among those taken is
    bin j (query value ``a``, row value ``y``) has a dot of at most ``a·y + c·sqrt(|b|² − y²)``, ``c``
    the length of the query over the bins after j; rows in none of the bins taken, at most
    ``c·|b|``. So each bin's list is walked outward from the value where that bound peaks, largest
    bound first, until the bound falls below the best dot so far (or ``floor``); no further bin is
    taken once the rest of the query cannot reach it. A row met first has its values in the query's
    next :data:`_LOOK` bins looked up (a binary search in its row), each tightening its bound the same
    way; a row still in reach gets its dot in full — a gather over its own bins in ascending order,
    the same float64 sum as :func:`nearest_neighbour`'s (bins the query lacks add 0.0). A query whose
    dots would cost more than :data:`_BUDGET` times walking all of its lists (a patch like no row of B)
    is accumulated over them instead, as in :func:`nearest_neighbour`."""
    return nearest_by_value(a_indptr, a_indices, a_values, *index, float(floor), bool(enough), _BUDGET)


@njit(inline="always", **NJIT_FLAGS)
def _bound(a, c, y, b_max2):
    """The largest dot with the query that a row of squared length at most ``b_max2`` can reach,
    given its value ``y`` in a bin where the query has ``a``, when the rest of the query over the bins
    the row may also hold has length ``c`` (Cauchy–Schwarz)."""
    return a * y + c * np.sqrt(max(0.0, b_max2 - y * y))


@njit(inline="always", **NJIT_FLAGS)
def lower_bound(keys, lo, hi, key):
    """The first position in ``[lo, hi)`` of ascending ``keys`` whose key is not below ``key`` (``hi``: none)."""
    while lo < hi:
        mid = (lo + hi) // 2
        if keys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(inline="always", **NJIT_FLAGS)
def _first_below(vals, lo, hi, v):
    """The first position in ``[lo, hi)`` of descending ``vals`` whose value is below ``v``."""
    while lo < hi:
        mid = (lo + hi) // 2
        if vals[mid] >= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(inline="always", **NJIT_FLAGS)
def _take_query(a_indptr, a_indices, a_values, colptr, p, order, rest, dense):
    """Row ``p`` of A: its entries largest value first into ``order`` (ties: bin order), the squared
    length of the entries from each on into ``rest``, its values scattered into ``dense``; returns
    the total length of its bins' posting lists."""
    lo, nq = a_indptr[p], a_indptr[p + 1] - a_indptr[p]
    work = 0
    for t in range(nq):  # insertion sort
        j = lo + t
        work += colptr[a_indices[j] + 1] - colptr[a_indices[j]]
        dense[a_indices[j]] = np.float64(a_values[j])
        s = t
        while s > 0 and a_values[order[s - 1]] < a_values[j]:
            order[s] = order[s - 1]
            s -= 1
        order[s] = j
    rest[nq] = 0.0
    for t in range(nq - 1, -1, -1):
        v = np.float64(a_values[order[t]])
        rest[t] = rest[t + 1] + v * v
    return work


@njit(inline="always", **NJIT_FLAGS)
def _out_of_reach(a_indices, a_values, order, rest, nq, t, part, used, b_indptr, b_indices, b_values, r, b_max2, need):
    """Whether row ``r`` of B, first met in the query's ``t``-th bin (``part`` = its product there,
    ``used`` = its value squared), cannot reach ``need`` once its values in the query's next
    :data:`_LOOK` bins are known; returns that and the look-ups made."""
    for u in range(t + 1, min(nq, t + 1 + _LOOK)):
        bn = a_indices[order[u]]
        x = lower_bound(b_indices, b_indptr[r], b_indptr[r + 1], bn)
        if x < b_indptr[r + 1] and b_indices[x] == bn:
            w = np.float64(b_values[x])
            part += np.float64(a_values[order[u]]) * w
            used += w * w
        if part + np.sqrt(rest[u + 1]) * np.sqrt(max(0.0, b_max2 - used)) + _SLACK < need:
            return True, u - t
    return False, min(nq, t + 1 + _LOOK) - t - 1


@njit(inline="always", **NJIT_FLAGS)
def _walk_list(a_indices, a_values, order, rest, nq, t, colptr, v_rows, v_vals, b, dense, done, p, best, floor, enough):
    """Walk the list of the query's ``t``-th bin outward from where the bound peaks (see
    :func:`nearest_by_value`); ``b`` = ``(b_indptr, b_indices, b_values, b_max2, limit)``, ``best`` =
    ``(row, dot, cost)`` so far. Returns the new best and whether the cost passed ``limit``."""
    b_indptr, b_indices, b_values, b_max2, limit = b
    bi, bd, cost = best
    a = np.float64(a_values[order[t]])
    c = np.sqrt(rest[t + 1])
    s0, s1 = colptr[a_indices[order[t]]], colptr[a_indices[order[t]] + 1]
    up = _first_below(v_vals, s0, s1, a * np.sqrt(b_max2) / max(np.sqrt(a * a + c * c), 1e-300)) - 1
    dn = up + 1
    while up >= s0 or dn < s1:
        gu = _bound(a, c, np.float64(v_vals[up]), b_max2) if up >= s0 else -1.0
        gd = _bound(a, c, np.float64(v_vals[dn]), b_max2) if dn < s1 else -1.0
        k = up if gu >= gd else dn
        if gu >= gd:
            up -= 1
        else:
            dn += 1
        if max(gu, gd) + _SLACK < max(bd, floor):
            break
        r = v_rows[k]
        if done[r] == p:
            continue
        done[r] = p
        y = np.float64(v_vals[k])
        far, looks = _out_of_reach(
            a_indices,
            a_values,
            order,
            rest,
            nq,
            t,
            a * y,
            y * y,
            b_indptr,
            b_indices,
            b_values,
            r,
            b_max2,
            max(bd, floor),
        )
        cost += 2 * looks
        if far:
            continue
        d = 0.0
        for e in range(b_indptr[r], b_indptr[r + 1]):  # ascending bins; those the query lacks add 0.0
            d += dense[b_indices[e]] * b_values[e]
        cost += b_indptr[r + 1] - b_indptr[r]
        if d > bd or (d == bd and r < bi):
            bd, bi = d, r
        if enough and bd >= floor:
            return (bi, bd, cost), False
        if cost > limit:
            return (bi, bd, cost), True
    return (bi, bd, cost), False


@njit(**NJIT_FLAGS)
def nearest_by_value(
    a_indptr,
    a_indices,
    a_values,
    colptr,
    rows,
    vals,
    v_rows,
    v_vals,
    b_indptr,
    b_indices,
    b_values,
    b_max2,
    n_b,
    floor,
    enough,
    budget,
):
    """:func:`nearest_neighbour` of every row of A against B that computes few dots: the same
    ``(index, dot)`` (ties to the lowest index) for every row whose nearest dot is at least
    ``floor``; below it, the dot of some row of B, also below ``floor`` (row 0, dot 0 if none was
    met). With ``enough``, a row stops at the first row of B reaching ``floor``. B comes as a
    :class:`RowIndex`, unpacked; how it searches: :func:`nearest_rows`."""
    n_a = a_indptr.shape[0] - 1
    best_i = np.zeros(n_a, np.int64)
    best_d = np.zeros(n_a, np.float64)
    if n_b == 0:
        return best_i, best_d
    done = np.full(n_b, -1, np.int64)
    acc = np.zeros(n_b, np.float64)
    touched = np.empty(n_b, np.int32)
    width = 0
    for p in range(n_a):
        width = max(width, a_indptr[p + 1] - a_indptr[p])
    order = np.empty(width, np.int64)
    rest = np.empty(width + 1, np.float64)
    dense = np.zeros(colptr.shape[0] - 1, np.float64)  # the query, scattered
    for p in range(n_a):
        work = _take_query(a_indptr, a_indices, a_values, colptr, p, order, rest, dense)
        nq = a_indptr[p + 1] - a_indptr[p]
        b = (b_indptr, b_indices, b_values, b_max2, budget * work)
        best = (0, 0.0, 0)
        over = False
        for t in range(nq):
            if np.sqrt(rest[t] * b_max2) + _SLACK < max(best[1], floor) or (enough and best[1] >= floor):
                break
            best, over = _walk_list(
                a_indices, a_values, order, rest, nq, t, colptr, v_rows, v_vals, b, dense, done, p, best, floor, enough
            )
            if over:
                break
        for j in range(a_indptr[p], a_indptr[p + 1]):
            dense[a_indices[j]] = 0.0
        if over:
            m = accumulate(a_indptr, a_indices, a_values, p, colptr[:-1], colptr[1:], rows, vals, acc, touched)
            best_i[p], best_d[p] = best_touched(acc, touched, m)
        else:
            best_i[p], best_d[p] = best[0], best[1]
    return best_i, best_d


def stack_csr(pieces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR pieces ``(indptr, indices, values)`` one under another (at least one)."""
    starts = np.cumsum([0] + [int(p[0][-1]) for p in pieces[:-1]])
    ip = np.concatenate([np.zeros(1, np.int64)] + [p[0][1:] + s0 for p, s0 in zip(pieces, starts)])
    return (
        ip,
        np.concatenate([p[1] for p in pieces]).astype(np.int32),
        np.concatenate([p[2] for p in pieces]).astype(np.float32),
    )
