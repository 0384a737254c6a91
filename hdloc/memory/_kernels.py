"""Numba kernels of the memories: greedy leader selection of remembered patches, the inverted-file
search (lists filed by :func:`list_postings`, chosen by :func:`probe_lists`, searched list by list by
:func:`probe_chosen`), the frame memory's L1 distances and DTW alignment.

Each kernel takes only arrays, tuples of arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS
from .._core.sparse import gather_dots


@njit(**NJIT_FLAGS)
def greedy_leaders(indptr, indices, values, cand, min_dot):
    """Leader selection inside one frame: walk the candidate rows in order and keep a row
    unless its dot with a row already kept is at least ``min_dot``; returns a bool per candidate.

    The kept rows' non-zeros are filed by bin as they are kept (each bin has room for every
    candidate's entries in it, so a bin's kept entries are one run of memory), so a candidate's
    dots with all of them accumulate over its own bins only (ascending, as a merge of two rows adds
    them: the same float64 sums) instead of a merge with every kept row."""
    n = cand.shape[0]
    keep = np.zeros(n, np.bool_)
    if n == 0:
        return keep
    n_bins = 0
    for t in range(n):
        p = cand[t]
        if indptr[p + 1] > indptr[p]:
            n_bins = max(n_bins, indices[indptr[p + 1] - 1] + 1)
    start = np.zeros(n_bins + 1, np.int64)  # per bin: room for every candidate's entry in it
    for t in range(n):
        p = cand[t]
        for k in range(indptr[p], indptr[p + 1]):
            start[indices[k] + 1] += 1
    for b in range(n_bins):
        start[b + 1] += start[b]
    fill = start[:-1].copy()  # per bin: where the next kept entry goes
    slot = np.empty(start[n_bins], np.int64)  # the kept row's number
    val = np.empty(start[n_bins], np.float32)
    acc = np.zeros(n, np.float64)
    seen = np.full(n, -1, np.int64)
    touched = np.empty(n, np.int64)
    m = 0  # rows kept
    for t in range(n):
        p = cand[t]
        lo, hi = indptr[p], indptr[p + 1]
        n_t = 0
        for k in range(lo, hi):
            v = np.float64(values[k])
            b = indices[k]
            for e in range(start[b], fill[b]):
                s = slot[e]
                if seen[s] != t:
                    seen[s] = t
                    acc[s] = 0.0
                    touched[n_t] = s
                    n_t += 1
                acc[s] += v * val[e]
        ok = not (m > 0 and min_dot <= 0.0)  # a kept row with no common bin has dot 0
        for i in range(n_t):
            if acc[touched[i]] >= min_dot:
                ok = False
                break
        if ok:
            keep[t] = True
            for k in range(lo, hi):
                b = indices[k]
                slot[fill[b]] = m
                val[fill[b]] = values[k]
                fill[b] += 1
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


@njit(inline="always", **NJIT_FLAGS)
def _buckets(keys, n_keys):
    """A stable counting sort of ``keys`` (ints in ``[0, n_keys)``): ``start`` (n_keys + 1) and
    ``order``, key k's items (ascending) being ``order[start[k]:start[k+1]]``."""
    start = np.zeros(n_keys + 1, np.int64)
    for i in range(keys.shape[0]):
        start[keys[i] + 1] += 1
    for k in range(n_keys):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    order = np.empty(keys.shape[0], np.int64)
    for i in range(keys.shape[0]):
        order[fill[keys[i]]] = i
        fill[keys[i]] += 1
    return start, order


DENSE_SHARE = 0.25
"""A list's bin is kept as a dense column (one value per row of the list, zero where a row lacks
it) when at least this share of the list's rows have it: the walk then adds a contiguous column
(vectorised) instead of scattering its entries. The answers do not depend on it (adding a zero
changes no sum); ``benchmarks/bench_monitor.py`` measures the search it serves."""


@njit(**NJIT_FLAGS)
def list_postings(indptr, indices, values, lists, n_lists, n_features, dense_share=DENSE_SHARE):
    """The postings of a CSR memory list by list, for :func:`probe_nearest`: the rows numbered list
    by list (rows ascending within a list: their *position*), and each list's entries by bin (bins
    ascending) — so a list's postings are one block of memory, which the patches probing it walk
    one after another. A bin that at least ``dense_share`` of the list's rows have is a dense
    column of the list's rows; the others keep their entries by position.

    Returns ``lptr`` (n_lists + 1: list l's bins are directory entries ``[lptr[l], lptr[l+1])``),
    the directory's bins ``dir_bin`` (int32) and ``run`` (one more: directory entry x's entries are
    ``[run[x], run[x+1])``, none for a dense bin), the entries ``ent_pos`` (int32 positions) and
    ``ent_vals`` (float32), the row at each position ``row_at`` (int64), the positions of each list
    ``[list_start[l], list_start[l+1])``, per directory entry the start of its dense column in
    ``dense_vals`` (float32), ``dense_at`` (int64; -1: entries), and each list's bins as a bitmap,
    ``bits`` (n_lists, words of 64 bins; uint64), with the list's bins below each word, ``rank``
    (int32): bin b of list l is directory entry ``lptr[l] + rank[l, b // 64]`` plus the bits of its
    word below b — found in a few steps, not a binary search."""
    list_start, order = _buckets(lists, n_lists)  # rows by list, rows ascending within a list
    cnt = np.zeros(n_features, np.int64)  # per bin: the list's entries in it, then where the next goes
    used = np.empty(n_features, np.int32)
    n_dir, n_ent, n_dense = _sizes(indptr, indices, order, list_start, dense_share, cnt, used)
    ent_pos = np.empty(n_ent, np.int32)
    ent_vals = np.empty(n_ent, np.float32)
    dense_vals = np.zeros(n_dense, np.float32)
    dir_bin = np.empty(n_dir, np.int32)
    dense_at = np.empty(n_dir, np.int64)
    run = np.empty(n_dir + 1, np.int64)
    lptr = np.zeros(n_lists + 1, np.int64)
    n_words = (n_features + 63) // 64
    bits = np.zeros((n_lists, n_words), np.uint64)
    m = e = o = 0  # directory entries, entries and dense values so far
    for c in range(n_lists):
        s0, s1 = list_start[c], list_start[c + 1]
        n_used, n_rows_c = _count_bins(indptr, indices, order, s0, s1, cnt, used)
        bins = np.sort(used[:n_used])
        for u in range(n_used):
            b = bins[u]
            dir_bin[m + u] = b
            run[m + u] = e
            bits[c, b >> 6] |= np.uint64(1) << np.uint64(b & 63)
            k = cnt[b]
            if k >= dense_share * n_rows_c:
                dense_at[m + u] = o
                cnt[b] = -1 - o  # from here on: < 0, the dense column's start (-1 - cnt)
                o += n_rows_c
            else:
                dense_at[m + u] = -1
                cnt[b] = e  # from here on: where bin b's next entry goes
                e += k
        _fill_list(indptr, indices, values, order, s0, s1, cnt, ent_pos, ent_vals, dense_vals)
        for u in range(n_used):
            cnt[bins[u]] = 0
        m += n_used
        lptr[c + 1] = m
    run[m] = e
    rank = np.zeros((n_lists, n_words), np.int32)
    for c in range(n_lists):
        for w in range(1, n_words):
            rank[c, w] = rank[c, w - 1] + _popcount(bits[c, w - 1])
    return lptr, dir_bin, run, ent_pos, ent_vals, order.astype(np.int64), list_start, dense_at, dense_vals, bits, rank


@njit(inline="always", **NJIT_FLAGS)
def _popcount(x):
    """The set bits of the uint64 ``x`` (the bitwise sums of Hacker's Delight, 5-2)."""
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return np.int64((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(inline="always", **NJIT_FLAGS)
def _sizes(indptr, indices, order, list_start, dense_share, cnt, used):
    """:func:`list_postings`' directory entries, entries and dense values, from a first pass over
    the lists (``cnt``: zero on entry and on return)."""
    n_dir = n_ent = n_dense = 0
    for c in range(list_start.shape[0] - 1):
        n_used, n_rows_c = _count_bins(indptr, indices, order, list_start[c], list_start[c + 1], cnt, used)
        for u in range(n_used):
            k = cnt[used[u]]
            if k >= dense_share * n_rows_c:
                n_dense += n_rows_c
            else:
                n_ent += k
            cnt[used[u]] = 0
        n_dir += n_used
    return n_dir, n_ent, n_dense


@njit(inline="always", **NJIT_FLAGS)
def _fill_list(indptr, indices, values, order, s0, s1, cnt, ent_pos, ent_vals, dense_vals):
    """File the entries of the rows at positions ``[s0, s1)`` (rows ``order[s0:s1]``): per bin,
    ``cnt`` holds where its next entry goes, or ``-1 - start`` of its dense column."""
    for t in range(s0, s1):
        q = order[t]
        for j in range(indptr[q], indptr[q + 1]):
            k = cnt[indices[j]]
            if k < 0:
                dense_vals[-1 - k + t - s0] = values[j]
            else:
                ent_pos[k] = t
                ent_vals[k] = values[j]
                cnt[indices[j]] = k + 1


@njit(inline="always", **NJIT_FLAGS)
def _count_bins(indptr, indices, order, s0, s1, cnt, used):
    """Entries per bin (``cnt``, zero on entry) of the rows ``order[s0:s1]``; the bins met go into
    ``used``. Returns (bins met, rows)."""
    n_used = 0
    for t in range(s0, s1):
        q = order[t]
        for j in range(indptr[q], indptr[q + 1]):
            b = indices[j]
            if cnt[b] == 0:
                used[n_used] = b
                n_used += 1
            cnt[b] += 1
    return n_used, s1 - s0


@njit(inline="always", **NJIT_FLAGS)
def _choose_lists(a_indptr, a_indices, a_values, cent_t, p, cdots, probe, pdot, n_probe):
    """The ``n_probe`` lists whose centroids have the largest dots with patch ``p``, largest first
    (ties: the lower list first), into ``probe``; returns how many (fewer when there are fewer lists)."""
    n_lists = cent_t.shape[1]
    gather_dots(a_indptr, a_indices, a_values, cent_t, p, cdots)
    m_probe = 0  # the n_probe largest, kept sorted
    for c in range(n_lists):
        d = cdots[c]
        if m_probe == n_probe and d <= pdot[m_probe - 1]:
            continue
        pos = m_probe if m_probe < n_probe else n_probe - 1
        while pos > 0 and pdot[pos - 1] < d:
            if pos < n_probe:
                pdot[pos] = pdot[pos - 1]
                probe[pos] = probe[pos - 1]
            pos -= 1
        pdot[pos] = d
        probe[pos] = c
        if m_probe < n_probe:
            m_probe += 1
    return m_probe


@njit(inline="always", **NJIT_FLAGS)
def _search_list(a_indptr, a_indices, a_values, p, lst, layout, acc, bi, bd):
    """Patch ``p``'s nearest row (largest dot; ties: the lowest row) among the rows of list ``lst``
    and the best so far, row ``bi`` at dot ``bd`` (row 0, dot 0: none yet). The dots accumulate over
    the patch's bins (ascending, as a merge of two rows adds them) into ``acc`` by position (the
    list's rows are one run of positions: no record of the rows touched), which the scan for the
    largest leaves zeroed. ``layout``: the memory's :func:`list_postings`."""
    lptr, dir_bin, run, ent_pos, ent_vals, row_at, list_start, dense_at, dense_vals, bits, rank = layout
    s0, n_rows = list_start[lst], list_start[lst + 1] - list_start[lst]
    row_acc = acc[s0 : s0 + n_rows]
    for j in range(a_indptr[p], a_indptr[p + 1]):
        b = a_indices[j]
        word = bits[lst, b >> 6]
        shift = np.uint64(b & 63)
        if (word >> shift) & np.uint64(1):  # the list has bin b: directory entry x
            x = lptr[lst] + rank[lst, b >> 6] + _popcount(word & ((np.uint64(1) << shift) - np.uint64(1)))
            v = np.float64(a_values[j])
            o = dense_at[x]
            if o >= 0:  # a dense column: every row of the list, zero where it lacks the bin
                col = dense_vals[o : o + n_rows]
                for r in range(n_rows):
                    row_acc[r] += v * col[r]
            else:
                for k in range(run[x], run[x + 1]):
                    acc[ent_pos[k]] += v * ent_vals[k]
    for q in range(list_start[lst], list_start[lst + 1]):
        d = acc[q]
        if d > bd or (d == bd and d > 0.0 and row_at[q] < bi):
            bd = d
            bi = row_at[q]
        acc[q] = 0.0
    return bi, bd


@njit(**NJIT_FLAGS)
def probe_nearest(a_indptr, a_indices, a_values, cent_t, n_probe, layout, n_b, lo, hi):
    """Nearest memory row (largest dot) of patches ``[lo, hi)`` of A among the rows of the
    ``n_probe`` lists whose centroids (columns of ``cent_t``, ``(n_features, n_lists)``) lie nearest
    each patch — an inverted-file search: exact within the lists it probes. The memory comes as its
    :func:`list_postings` tuple, ``layout`` (``n_b`` rows). Ties go to the lowest row; a patch sharing no bin with any
    probed row gets row 0, dot 0. Returns (rows int64, dots)."""
    chosen, count = probe_lists(a_indptr, a_indices, a_values, cent_t, n_probe, lo, hi)
    return probe_chosen(a_indptr, a_indices, a_values, chosen, count, layout, n_b, lo, hi, np.inf)


@njit(**NJIT_FLAGS)
def probe_lists(a_indptr, a_indices, a_values, cent_t, n_probe, lo, hi):
    """:func:`probe_nearest`'s choice of lists for patches ``[lo, hi)`` of A: ``(hi - lo, n_probe)``
    int32, largest centroid dot first, and how many each patch has — so that several parts of a
    memory filed under the same centroids are searched with one choice (:func:`probe_chosen`)."""
    out = np.zeros((hi - lo, n_probe), np.int32)
    count = np.zeros(hi - lo, np.int32)
    cdots = np.empty(cent_t.shape[1], np.float64)
    pdot = np.empty(n_probe, np.float64)
    for p in range(lo, hi):
        count[p - lo] = _choose_lists(a_indptr, a_indices, a_values, cent_t, p, cdots, out[p - lo], pdot, n_probe)
    return out, count


@njit(**NJIT_FLAGS)
def probe_chosen(a_indptr, a_indices, a_values, chosen, count, layout, n_b, lo, hi, enough):
    """:func:`probe_nearest` of patches ``[lo, hi)`` with their lists already chosen (``chosen``,
    ``count``: :func:`probe_lists` of the same ``[lo, hi)``). The (patch, list) pairs are searched
    list by list, so each list's postings are fetched once for all the patches probing it; a patch's
    answer does not depend on the order (each list's dots are whole, and ties go to the lowest row).
    A patch whose best dot so far reaches ``enough`` searches no more lists (it gets some row at a
    dot of at least ``enough``, what leader selection asks; ``np.inf``: the nearest row)."""
    n_pairs = 0
    for p in range(hi - lo):
        n_pairs += count[p]
    pair_list = np.empty(n_pairs, np.int32)
    pair_patch = np.empty(n_pairs, np.int64)
    k = 0
    for p in range(hi - lo):
        for t in range(count[p]):
            pair_list[k] = chosen[p, t]
            pair_patch[k] = p
            k += 1
    start, order = _buckets(pair_list, layout[0].shape[0] - 1)  # the pairs by list
    best_i = np.zeros(hi - lo, np.int64)
    best_d = np.zeros(hi - lo, np.float64)
    acc = np.zeros(n_b, np.float64)
    for c in range(start.shape[0] - 1):
        for s in range(start[c], start[c + 1]):
            p = pair_patch[order[s]]
            if best_d[p] >= enough:
                continue
            best_i[p], best_d[p] = _search_list(
                a_indptr, a_indices, a_values, lo + p, c, layout, acc, best_i[p], best_d[p]
            )
    return best_i, best_d


@njit(**NJIT_FLAGS)
def kept_postings(colptr, rows, vals, new_id):
    """Postings (per bin: entries ``[colptr[b], colptr[b+1])`` of ``rows``, ``vals``) of the rows with
    ``new_id[r] >= 0`` only, renumbered to ``new_id`` (ascending in ``r``), each bin's entries in
    their order: the postings of those rows (in row order, or by value) made anew, without a sort."""
    n_bins = colptr.shape[0] - 1
    out_ptr = np.zeros(n_bins + 1, np.int64)
    n = 0
    for k in range(rows.shape[0]):
        n += new_id[rows[k]] >= 0
    out_rows = np.empty(n, np.int32)
    out_vals = np.empty(n, np.float32)
    m = 0
    for b in range(n_bins):
        for k in range(colptr[b], colptr[b + 1]):
            r = new_id[rows[k]]
            if r >= 0:
                out_rows[m] = r
                out_vals[m] = vals[k]
                m += 1
        out_ptr[b + 1] = m
    return out_ptr, out_rows, out_vals


@njit(**NJIT_FLAGS)
def l1_to_rows(indptr, indices, values, lo, hi, x):
    """L1 distance from the dense histogram ``x`` to rows ``[lo, hi)`` of a CSR matrix, both
    summing to 1: ``max(2 − 2 Σ min(row, x), 0)`` over each row's non-zeros (float64 sums; a
    row's columns must lie below ``x.size``)."""
    out = np.empty(hi - lo, np.float64)
    for r in range(lo, hi):
        s = 0.0
        for j in range(indptr[r], indptr[r + 1]):
            a = values[j]
            b = x[indices[j]]
            s += np.float64(a if a < b else b)
        out[r - lo] = max(2.0 - 2.0 * s, 0.0)
    return out
