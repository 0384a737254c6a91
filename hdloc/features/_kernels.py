"""Numba kernels of the feature stage: colour-bin codes per pixel, sparse patch histograms.

Each kernel takes only arrays and scalars; its validating wrapper is beside it in the stage. Sparse
frames are CSR: ``indptr`` (int64, Q+1), ``indices`` (int32, sorted within a row), ``values``
(float32, each row of unit L2 length). Plain numpy references live in ``tests/naive.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._core.numba_config import NJIT_FLAGS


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
