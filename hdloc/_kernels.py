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
def nearest_mean(indptr, indices, values, means_t, labels, best):
    """Label of the largest dot product ``x_i · y_p`` (eq. 4.1/4.2) and that dot, per patch.

    ``means_t`` is ``(n_features, K)`` C-contiguous float32. Ties go to the lowest label.
    """
    n = indptr.shape[0] - 1
    k = means_t.shape[1]
    dots = np.empty(k, np.float64)
    for q in range(n):
        for i in range(k):
            dots[i] = 0.0
        for j in range(indptr[q], indptr[q + 1]):
            v = np.float64(values[j])
            row = means_t[indices[j]]
            for i in range(k):
                dots[i] += v * row[i]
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
