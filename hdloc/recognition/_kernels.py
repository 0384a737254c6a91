"""Numba kernels of recognition: the area distances A_j of a frame against every region (eq. 4.5), the
frequency-weighted mixture cost beyond the thesis, the place recogniser's sparse cell histograms.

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
def area_distances(indptr, indices, values, means_t, n_regions, k, labels, best, present, normalize, include, dots_out):
    """Eq. 4.5 for every region at once.

    ``means_t`` is ``(n_features, n_regions * k)``: region j's local means in columns
    ``[j*k, (j+1)*k)``. For each region the frame is segmented with its means (``labels[j]``,
    ``best[j]``), the image percept mean of each label present is formed, and
    ``A_j = Σ_i ‖x_ij − ŷ_ij‖`` with ``ŷ`` the unit-length image mean:
    ``‖x − ŷ‖ = sqrt(2 − 2 (Σ_p x·y_p) / ‖Σ_p y_p‖)``. Patches with ``include[q] == 0`` are
    labelled but left out of the image percept means (e.g. reflections). When ``dots_out`` has a
    row per patch, it receives every patch's dot products with every local mean (``(Q, n_regions * k)``,
    for :func:`mixture_costs`); pass a ``(0, 0)`` array otherwise.
    """
    n = indptr.shape[0] - 1
    _label_per_region(indptr, indices, values, means_t, n_regions, k, labels, best, dots_out)
    area = np.zeros(n_regions, np.float64)
    buf = np.zeros((k, means_t.shape[0]), np.float64)
    sq = np.zeros(k, np.float64)
    dsum = np.zeros(k, np.float64)
    cnt = np.zeros(k, np.int64)
    for r in range(n_regions):
        a, npres = _region_area(indptr, indices, values, labels[r], best[r], include, n, buf, sq, dsum, cnt)
        present[r] = npres
        area[r] = a / npres if (normalize and npres > 0) else a
    return area


@njit(**NJIT_FLAGS)
def _label_per_region(indptr, indices, values, means_t, n_regions, k, labels, best, dots_out):
    """Each patch's nearest local mean of every region (``labels[r, q]``, its dot ``best[r, q]``);
    every dot into ``dots_out`` when it has a row per patch."""
    n = indptr.shape[0] - 1
    kk = n_regions * k
    dots = np.empty(kk, np.float64)
    for q in range(n):
        gather_dots(indptr, indices, values, means_t, q, dots)
        if dots_out.shape[0] == n:
            for i in range(kk):
                dots_out[q, i] = dots[i]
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


@njit(**NJIT_FLAGS)
def _region_area(indptr, indices, values, labels, best, include, n, buf, sq, dsum, cnt):
    """Eq. 4.5 for one region from its labelling: ``Σ_i sqrt(2 − 2 (Σ_p x_i·y_p) / ‖Σ_p y_p‖)`` over the
    labels present among the included patches. ``buf`` (k, n_features) is zero on entry and left zero;
    ``sq``, ``dsum``, ``cnt`` are scratch. Returns (A, labels present)."""
    k = sq.shape[0]
    for i in range(k):
        sq[i] = 0.0
        dsum[i] = 0.0
        cnt[i] = 0
    for q in range(n):
        if include[q] == 0:
            continue
        lab = labels[q]
        cnt[lab] += 1
        dsum[lab] += best[q]
        for j in range(indptr[q], indptr[q + 1]):
            b = indices[j]
            v = np.float64(values[j])
            old = buf[lab, b]
            sq[lab] += 2.0 * old * v + v * v
            buf[lab, b] = old + v
    for q in range(n):  # reset only what was touched
        if include[q] == 0:
            continue
        lab = labels[q]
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
    return a, npres


@njit(**NJIT_FLAGS)
def mixture_costs(dots, n_regions, k, log_freq, include, temperature):
    """Per region, the mean over included patches of ``min_i [(1 − dots[q, j*k+i]) / τ − log_freq[j*k+i]]``:
    the negative log-likelihood of the frame under region j's mixture of its local means, weighted by
    how often each percept occurred there (``log_freq``). ``τ = temperature · mean_q (1 − max dots[q])``,
    the frame's own typical distance to its nearest local mean, so the balance of distance and
    frequency does not depend on the light or the resolution. Returns ``(n_regions,)`` float64."""
    n, kk = dots.shape
    spread = 0.0
    m = 0
    for q in range(n):
        if include[q] == 0:
            continue
        bv = dots[q, 0]
        for i in range(1, kk):
            if dots[q, i] > bv:
                bv = dots[q, i]
        spread += 1.0 - bv
        m += 1
    cost = np.zeros(n_regions, np.float64)
    if m == 0:
        return cost
    tau = temperature * max(spread / m, 1e-6)
    for q in range(n):
        if include[q] == 0:
            continue
        for r in range(n_regions):
            off = r * k
            bc = np.inf
            for i in range(k):
                c = (1.0 - dots[q, off + i]) / tau - log_freq[off + i]
                if c < bc:
                    bc = c
            cost[r] += bc
    for r in range(n_regions):
        cost[r] /= m
    return cost


@njit(**NJIT_FLAGS)
def sparse_cell_histograms(
    hsv, cell, n_cells, lut_h, w_h, lut_s, w_s, lut_v, w_v, sat_bins, val_bins, hue_bins, power, work, touched
):
    """Per-cell colour and value histograms of a uint8 HSV image (H, W, 3), the colour ones as one
    sparse unit vector (:func:`sparse_cells`), without forming or scanning the dense histograms.
    ``cell`` (H, W) int32 is the cell of each pixel; ``lut_c[level, k]`` / ``w_c[level, k]`` (256, 2)
    the two bins of a channel level and their weights (the second weight 0 for hard binning). A pixel
    adds ``w_h * w_s * w_v`` to bin ``(h * sat_bins + s) * val_bins + v`` of its cell's colour
    histogram and ``w_v`` to bin ``v`` of its value histogram. ``work`` is a zeroed float32 ``(n_cells * n_bins,)``
    buffer (left zeroed again), ``touched`` an int64 buffer with room for every bin a frame can
    fill. Returns (indices int32 sorted, values float32, grey (n_cells, val_bins) float32)."""
    nb = hue_bins * sat_bins * val_bins
    grey = np.zeros((n_cells, val_bins), np.float32)
    H, W = cell.shape
    soft = (w_h[:, 1] > 0).any() or (w_s[:, 1] > 0).any() or (w_v[:, 1] > 0).any()
    m = 0
    for y in range(H):
        for x in range(W):
            c = cell[y, x]
            h = hsv[y, x, 0]
            s = hsv[y, x, 1]
            v = hsv[y, x, 2]
            if not soft:
                bv = lut_v[v, 0]
                grey[c, bv] += 1.0
                f = c * nb + (lut_h[h, 0] * sat_bins + lut_s[s, 0]) * val_bins + bv
                if work[f] == 0.0:
                    touched[m] = f
                    m += 1
                work[f] += 1.0
                continue
            for d in range(2):
                wv = w_v[v, d]
                if wv == 0.0:
                    continue
                bv = lut_v[v, d]
                grey[c, bv] += wv
                for a in range(2):
                    wh = w_h[h, a]
                    if wh == 0.0:
                        continue
                    for b in range(2):
                        ws = w_s[s, b]
                        if ws == 0.0:
                            continue
                        f = c * nb + (lut_h[h, a] * sat_bins + lut_s[s, b]) * val_bins + bv
                        if work[f] == 0.0:
                            touched[m] = f
                            m += 1
                        work[f] += wh * ws * wv
    idx, val = _unit_cells(touched[:m], work, nb, power)
    return idx, val, grey


@njit(**NJIT_FLAGS)
def _unit_cells(touched, work, nb, power):
    """The filled bins ``touched`` of the cells' histograms in ``work`` (zeroed again) as one
    sparse vector: each cell's bins raised to ``power`` and scaled to unit length, then the whole
    by ``1/sqrt(cells filled)``. Returns (indices int32 sorted, values float32)."""
    order = np.sort(touched)
    m = order.shape[0]
    idx = np.empty(m, np.int32)
    val = np.empty(m, np.float32)
    filled = 0
    start = 0
    while start < m:
        c = order[start] // nb
        end = start
        ss = 0.0
        while end < m and order[end] // nb == c:
            f = order[end]
            y = work[f] ** power
            work[f] = 0.0
            idx[end] = f
            val[end] = y
            ss += np.float64(y) * y
            end += 1
        filled += 1
        inv = 1.0 / np.sqrt(ss)
        for j in range(start, end):
            val[j] *= inv
        start = end
    if filled > 0:
        scale = 1.0 / np.sqrt(filled)
        for j in range(m):
            val[j] *= scale
    return idx, val


@njit(**NJIT_FLAGS)
def row_dots(q_indices, q_values, colptr, rows, vals, n_rows):
    """Dot products of one sparse row (indices, values) with every row of a matrix given by its
    postings (``colptr``, ``rows``, ``vals``: the inverted index of ``hdloc._core.sparse.postings``)."""
    out = np.zeros(n_rows, np.float64)
    for k in range(q_indices.size):
        f = q_indices[k]
        v = q_values[k]
        for p in range(colptr[f], colptr[f + 1]):
            out[rows[p]] += v * vals[p]
    return out


@njit(**NJIT_FLAGS)
def sparse_cells(hist, power):
    """A (n_cells, n_bins) histogram as one sparse unit vector: each cell's bins raised to
    ``power`` and scaled to unit length, the whole scaled by 1/sqrt(non-empty cells), so the dot
    product of two descriptors is the mean cosine over cells. Returns (indices int32, values float32)."""
    n_cells, nb = hist.shape
    nnz = 0
    for c in range(n_cells):
        for b in range(nb):
            if hist[c, b] > 0:
                nnz += 1
    idx = np.empty(nnz, np.int32)
    val = np.empty(nnz, np.float32)
    k = 0
    filled = 0
    for c in range(n_cells):
        start = k
        ss = 0.0
        for b in range(nb):
            x = hist[c, b]
            if x > 0:
                y = x**power
                idx[k] = c * nb + b
                val[k] = y
                ss += y * y
                k += 1
        if k > start:
            filled += 1
            inv = 1.0 / np.sqrt(ss)
            for j in range(start, k):
                val[j] *= inv
    if filled > 0:
        scale = 1.0 / np.sqrt(filled)
        for j in range(nnz):
            val[j] *= scale
    return idx, val
