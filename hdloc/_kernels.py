"""Numba kernels. Each takes only arrays and scalars; the validating wrappers live in the
public modules (``_features``, ``_segment``, ...). Plain numpy references of every kernel
live in ``tests/naive.py``.

Sparse frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row),
``values`` (float32, each row of unit L2 length).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._numba_config import NJIT_FLAGS


# --------------------------------------------------------------------------- features
@njit(**NJIT_FLAGS)
def bin_codes(hsv, lut_h, lut_s, lut_v, achro_s_max):
    """Per-pixel colour-bin code from a uint8 HSV image through per-channel lookup tables.

    ``lut_h`` already holds ``h_bin * sat_bins * val_bins`` and ``lut_s`` ``s_bin * val_bins``.
    Pixels with raw saturation ``< achro_s_max`` get hue bin 0 (achromatic folding; pass 0
    to disable).
    """
    h, w = hsv.shape[0], hsv.shape[1]
    out = np.empty((h, w), np.int32)
    for y in range(h):
        for x in range(w):
            s = hsv[y, x, 1]
            c = lut_s[s] + lut_v[hsv[y, x, 2]]
            if s >= achro_s_max:
                c += lut_h[hsv[y, x, 0]]
            out[y, x] = c
    return out


@njit(**NJIT_FLAGS)
def patch_histograms(codes, patch, hop, n_rows, n_cols, n_bins, texture, out_indptr, out_indices, out_values):
    """Sparse L2-normalised colour histograms of every patch, row-major over the grid.

    ``texture`` is an array of length Q (pdf units, appended at index ``n_bins``) or of
    length 0 for none. Returns the number of non-zeros written.
    """
    counts = np.zeros(n_bins, np.int32)
    touched = np.empty(patch * patch, np.int32)
    inv_area = 1.0 / (patch * patch)
    use_tex = texture.shape[0] > 0
    nnz = 0
    q = 0
    out_indptr[0] = 0
    for r in range(n_rows):
        y0 = r * hop
        for c in range(n_cols):
            x0 = c * hop
            m = 0
            for dy in range(patch):
                for dx in range(patch):
                    b = codes[y0 + dy, x0 + dx]
                    if counts[b] == 0:
                        touched[m] = b
                        m += 1
                    counts[b] += 1
            # insertion sort of the (few) touched bins: CSR rows stay sorted
            for i in range(1, m):
                key = touched[i]
                j = i - 1
                while j >= 0 and touched[j] > key:
                    touched[j + 1] = touched[j]
                    j -= 1
                touched[j + 1] = key
            ss = 0.0
            for i in range(m):
                p = counts[touched[i]] * inv_area
                ss += p * p
            t = 0.0
            if use_tex:
                t = texture[q]
                ss += t * t
            inv = 1.0 / np.sqrt(ss)
            for i in range(m):
                b = touched[i]
                out_indices[nnz] = b
                out_values[nnz] = counts[b] * inv_area * inv
                counts[b] = 0
                nnz += 1
            if use_tex and t > 0.0:
                out_indices[nnz] = n_bins
                out_values[nnz] = t * inv
                nnz += 1
            q += 1
            out_indptr[q] = nnz
    return nnz


# --------------------------------------------------------------------------- nearest mean

@njit(**NJIT_FLAGS)
def _gather_dots(indptr, indices, values, means_t, q, dots):
    """``dots[i] = Σ_j values[j] · means_t[indices[j], i]`` over patch ``q``'s non-zeros (float64)."""
    for i in range(dots.shape[0]):
        dots[i] = 0.0
    for j in range(indptr[q], indptr[q + 1]):
        v = np.float64(values[j])
        row = means_t[indices[j]]
        for i in range(dots.shape[0]):
            dots[i] += v * row[i]

@njit(**NJIT_FLAGS)
def nearest_mean(indptr, indices, values, means_t, labels, best):
    """Label of the largest dot product ``x_i · y_p`` (eq. 4.1/4.2) and that dot, per patch.

    ``means_t`` is ``(n_features, K)`` C-contiguous float32. Ties go to the lowest label.
    """
    n = indptr.shape[0] - 1
    k = means_t.shape[1]
    dots = np.empty(k, np.float64)
    for q in range(n):
        _gather_dots(indptr, indices, values, means_t, q, dots)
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


# --------------------------------------------------------------------------- inverted index
@njit(**NJIT_FLAGS)
def postings(indptr, indices, values, n_features):
    """CSC (per-bin lists of ``(patch, value)``, patches ascending) of a CSR frame."""
    n = indptr.shape[0] - 1
    nnz = indptr[n]
    colptr = np.zeros(n_features + 1, np.int64)
    for j in range(nnz):
        colptr[indices[j] + 1] += 1
    for b in range(n_features):
        colptr[b + 1] += colptr[b]
    fill = colptr[:-1].copy()
    rows = np.empty(nnz, np.int32)
    vals = np.empty(nnz, np.float32)
    for q in range(n):
        for j in range(indptr[q], indptr[q + 1]):
            b = indices[j]
            k = fill[b]
            rows[k] = q
            vals[k] = values[j]
            fill[b] = k + 1
    return colptr, rows, vals


@njit(**NJIT_FLAGS)
def nearest_other_dot(indptr, indices, values, colptr, rows, vals):
    """Per patch, the largest dot product with any *other* patch of the same frame (thinning,
    SPEC §2.1). Each pair is visited once: ``p`` accumulates only over ``q > p``."""
    n = indptr.shape[0] - 1
    best = np.zeros(n, np.float64)
    acc = np.zeros(n, np.float64)
    touched = np.empty(n, np.int32)
    lo = colptr[:-1].copy()  # entries before lo[b] belong to patches already done
    hi = colptr[1:]
    for p in range(n):
        for j in range(indptr[p], indptr[p + 1]):
            lo[indices[j]] += 1  # skip p itself: it is the first entry left in each of its lists
        m = _accumulate(indptr, indices, values, p, lo, hi, rows, vals, acc, touched)
        bp = best[p]
        for t in range(m):
            q = touched[t]
            d = acc[q]
            if d > bp:
                bp = d
            if d > best[q]:
                best[q] = d
            acc[q] = 0.0
        best[p] = bp
    return best


@njit(**NJIT_FLAGS)
def _accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched):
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
        m = _accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched)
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


# --------------------------------------------------------------------------- k-means
@njit(**NJIT_FLAGS)
def kmeans_assign(indptr, indices, values, means_t, sqnorms, labels, start, stop):
    """Assign rows ``[start, stop)`` to the mean minimising ``‖m‖² − 2 x·m`` (Euclidean).
    Returns the number of rows whose label changed."""
    k = means_t.shape[1]
    dots = np.empty(k, np.float64)
    changed = 0
    for q in range(start, stop):
        _gather_dots(indptr, indices, values, means_t, q, dots)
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


# --------------------------------------------------------------------------- recognition
@njit(**NJIT_FLAGS)
def area_distances(indptr, indices, values, means_t, n_regions, k, labels, best, present, normalize, include):
    """Eq. 4.5 for every region at once.

    ``means_t`` is ``(n_features, n_regions * k)``: region j's local means in columns
    ``[j*k, (j+1)*k)``. For each region the frame is segmented with its means (``labels[j]``,
    ``best[j]``), the image percept mean of each label present is formed, and
    ``A_j = Σ_i ‖x_ij − ŷ_ij‖`` with ``ŷ`` the unit-length image mean:
    ``‖x − ŷ‖ = sqrt(2 − 2 (Σ_p x·y_p) / ‖Σ_p y_p‖)``. Patches with ``include[q] == 0`` are
    labelled but left out of the image percept means (e.g. reflections).
    """
    n = indptr.shape[0] - 1
    kk = n_regions * k
    n_features = means_t.shape[0]
    dots = np.empty(kk, np.float64)
    for q in range(n):
        _gather_dots(indptr, indices, values, means_t, q, dots)
        for r in range(n_regions):
            off = r * k
            bi = 0
            bv = dots[off]
            for i in range(1, k):
                if dots[off + i] > bv:
                    bv = dots[off + i]
                    bi = i
            labels[r, q] = bi
            best[r, q] = bv
    area = np.zeros(n_regions, np.float64)
    buf = np.zeros((k, n_features), np.float64)
    sq = np.zeros(k, np.float64)
    dsum = np.zeros(k, np.float64)
    cnt = np.zeros(k, np.int64)
    for r in range(n_regions):
        for i in range(k):
            sq[i] = 0.0
            dsum[i] = 0.0
            cnt[i] = 0
        for q in range(n):
            if include[q] == 0:
                continue
            lab = labels[r, q]
            cnt[lab] += 1
            dsum[lab] += best[r, q]
            for j in range(indptr[q], indptr[q + 1]):
                b = indices[j]
                v = np.float64(values[j])
                old = buf[lab, b]
                sq[lab] += 2.0 * old * v + v * v
                buf[lab, b] = old + v
        for q in range(n):  # reset only what was touched
            if include[q] == 0:
                continue
            lab = labels[r, q]
            for j in range(indptr[q], indptr[q + 1]):
                buf[lab, indices[j]] = 0.0
        a = 0.0
        npres = 0
        for i in range(k):
            if cnt[i] > 0:
                npres += 1
                norm = np.sqrt(sq[i])
                c = dsum[i] / norm if norm > 0 else 0.0
                a += np.sqrt(max(2.0 - 2.0 * c, 0.0))
        present[r] = npres
        area[r] = a / npres if (normalize and npres > 0) else a
    return area


# --------------------------------------------------------------------------- earlier methods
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
        m = _accumulate(a_indptr, a_indices, a_values, p, lo, hi, rows, vals, acc, touched)
        bi = 0
        bd = 0.0
        for t in range(m):
            q = touched[t]
            d = acc[q]
            if d > bd or (d == bd and q < bi):
                bd = d
                bi = q
            acc[q] = 0.0
        best_i[p] = bi
        best_d[p] = bd
    return best_i, best_d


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


@njit(**NJIT_FLAGS)
def sparse_dot_search(ai, av, qi, qv):
    """Dot product of a long sparse vector ``(ai, av)`` with a short one ``(qi, qv)``: each of
    the short one's bins is looked up by binary search (a tree centroid, the mean of many
    patches, has thousands of bins; a patch about ten)."""
    s = 0.0
    n = ai.shape[0]
    for j in range(qi.shape[0]):
        k = np.searchsorted(ai, qi[j])
        if k < n and ai[k] == qi[j]:
            s += av[k] * np.float64(qv[j])
    return s


@njit(**NJIT_FLAGS)
def rows_dot_row(indptr, indices, values, rows_sel, q):
    """Dots of the rows ``rows_sel`` of a CSR matrix with its row ``q``."""
    out = np.empty(rows_sel.shape[0], np.float64)
    qi = indices[indptr[q]:indptr[q + 1]]
    qv = values[indptr[q]:indptr[q + 1]]
    for t in range(rows_sel.shape[0]):
        r = rows_sel[t]
        out[t] = sparse_dot(indices[indptr[r]:indptr[r + 1]], values[indptr[r]:indptr[r + 1]], qi, qv)
    return out


@njit(**NJIT_FLAGS)
def _heap_push(hs, hn, size, score, node):
    """Push onto a max-heap of (score, node) held in two arrays; returns the new size."""
    i = size
    hs[i] = score
    hn[i] = node
    while i > 0:
        parent = (i - 1) // 2
        if hs[parent] >= hs[i]:
            break
        hs[parent], hs[i] = hs[i], hs[parent]
        hn[parent], hn[i] = hn[i], hn[parent]
        i = parent
    return size + 1


@njit(**NJIT_FLAGS)
def _heap_pop(hs, hn, size):
    """Pop the best (score, node) of the max-heap; returns (node, new size)."""
    node = hn[0]
    size -= 1
    hs[0] = hs[size]
    hn[0] = hn[size]
    i = 0
    while True:
        l = 2 * i + 1
        r = l + 1
        m = i
        if l < size and hs[l] > hs[m]:
            m = l
        if r < size and hs[r] > hs[m]:
            m = r
        if m == i:
            break
        hs[m], hs[i] = hs[i], hs[m]
        hn[m], hn[i] = hn[i], hn[m]
        i = m
    return node, size


@njit(**NJIT_FLAGS)
def tree_query(q_indptr, q_indices, q_values, t_indptr, t_indices, t_values, c_indptr, c_indices, c_values, c_norm2, node_cent, node_child, node_leaf, node_label, node_major, leaf_ptr, leaf_items, labels, mle, checks):
    """Descend the 3-way tree for every query row to the child of the nearest centroid
    (largest ``2 q·c − |c|²``; centroids are CSR rows ``c_*``). With ``checks == 0`` (the
    seed's tree) a pure leaf answers its label and an impure leaf the label of its exact
    nearest member, or its majority label when ``mle``. With ``checks > 0`` the search goes on
    best-bin-first (the unexplored branches in order of their centroid score, as FLANN's
    k-means tree) until ``checks`` training vectors have been compared, and answers the label
    of the nearest of them."""
    n = q_indptr.shape[0] - 1
    out = np.empty(n, np.int64)
    n_nodes = node_leaf.shape[0]
    hs = np.empty(3 * n_nodes + 1, np.float64)
    hn = np.empty(3 * n_nodes + 1, np.int64)
    for p in range(n):
        qi = q_indices[q_indptr[p]:q_indptr[p + 1]]
        qv = q_values[q_indptr[p]:q_indptr[p + 1]]
        size = 0
        node = 0
        first = True
        seen = 0
        best = -np.inf
        bl = -1
        while True:
            while node_leaf[node] == 0:
                top = -np.inf
                nxt = -1
                for c in range(3):
                    r = node_cent[node, c]
                    if r < 0:
                        continue
                    d = 2.0 * sparse_dot_search(c_indices[c_indptr[r]:c_indptr[r + 1]], c_values[c_indptr[r]:c_indptr[r + 1]], qi, qv) - c_norm2[r]
                    if d > top:
                        if nxt >= 0 and checks != 0:
                            size = _heap_push(hs, hn, size, top, nxt)
                        top = d
                        nxt = node_child[node, c]
                    elif checks != 0:
                        size = _heap_push(hs, hn, size, d, node_child[node, c])
                node = nxt
            if first:
                first = False
                if node_label[node] >= 0 and checks == 0:
                    bl = node_label[node]
                    break
                if mle:
                    bl = node_major[node]
                    break
            for k in range(leaf_ptr[node], leaf_ptr[node + 1]):
                r = leaf_items[k]
                d = sparse_dot(t_indices[t_indptr[r]:t_indptr[r + 1]], t_values[t_indptr[r]:t_indptr[r + 1]], qi, qv)
                if d > best:
                    best = d
                    bl = labels[r]
            seen += leaf_ptr[node + 1] - leaf_ptr[node]
            if seen >= checks or size == 0:
                break
            node, size = _heap_pop(hs, hn, size)
        out[p] = bl
    return out


@njit(**NJIT_FLAGS)
def gram_dense(indptr, indices, values, colptr, rows, vals):
    """Dense ``X Xᵀ`` of a small CSR matrix (float32), through its postings."""
    n = indptr.shape[0] - 1
    g = np.zeros((n, n), np.float32)
    for p in range(n):
        for j in range(indptr[p], indptr[p + 1]):
            b = indices[j]
            v = values[j]
            for k in range(colptr[b], colptr[b + 1]):
                g[p, rows[k]] += v * vals[k]
    return g


@njit(**NJIT_FLAGS)
def prim_mst(dist):
    """Prim's minimum spanning tree of a dense distance matrix: ``(parent, weight)`` per vertex
    (vertex 0 is the root with parent −1)."""
    n = dist.shape[0]
    in_tree = np.zeros(n, np.bool_)
    best = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    best[0] = 0.0
    for _ in range(n):
        u = -1
        bu = np.inf
        for v in range(n):
            if not in_tree[v] and best[v] < bu:
                bu = best[v]
                u = v
        in_tree[u] = True
        for v in range(n):
            if not in_tree[v] and dist[u, v] < best[v]:
                best[v] = dist[u, v]
                parent[v] = u
    w = np.zeros(n)
    for v in range(1, n):
        w[v] = dist[v, parent[v]]
    return parent, w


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
        pi = indices[indptr[p]:indptr[p + 1]]
        pv = values[indptr[p]:indptr[p + 1]]
        ok = True
        for s in range(m):
            q = kept[s]
            if sparse_dot(indices[indptr[q]:indptr[q + 1]], values[indptr[q]:indptr[q + 1]], pi, pv) >= min_dot:
                ok = False
                break
        if ok:
            keep[t] = True
            kept[m] = p
            m += 1
    return keep


# --------------------------------------------------------------------------- tour alignment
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
