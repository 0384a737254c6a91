"""Numba kernel of recognition: the area distances A_j of a frame against every region (eq. 4.5).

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
        gather_dots(indptr, indices, values, means_t, q, dots)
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
