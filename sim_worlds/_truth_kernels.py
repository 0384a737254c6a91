"""The numba kernel of the truth's patch grids (:func:`sim_worlds.truth.label_grid` and the grids
built on it), apart so that reading a tour does not import numba."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _patch_majority(seg, lut, bg, g, k, step, rows, cols):  # pragma: no cover - compiled
    """Majority of the labels ``lut[seg]`` (``bg`` where ``seg < 0``; labels < 0 never win) per
    patch, ties to the lowest label: each block of g×g pixels lists its labels with their counts,
    then each patch of k×k blocks every ``step`` blocks adds up the lists of its blocks. The work
    grows with the labels a patch holds, not with the labels the frame holds."""
    hb, wb = (rows - 1) * step + k, (cols - 1) * step + k
    n_lab = bg + 1
    for i in range(lut.shape[0]):
        n_lab = max(n_lab, lut[i] + 1)
    cap = g * g
    nb = hb * wb
    blab = np.empty((nb, cap), np.int64)
    bcnt = np.empty((nb, cap), np.int32)
    bn = np.zeros(nb, np.int32)
    for by in range(hb):
        for bx in range(wb):
            b = by * wb + bx
            m = 0
            for y in range(by * g, by * g + g):
                row = seg[y]
                for x in range(bx * g, bx * g + g):
                    lab = lut[row[x]] if row[x] >= 0 else bg
                    if lab < 0:
                        continue
                    t = 0
                    while t < m and blab[b, t] != lab:
                        t += 1
                    if t == m:
                        blab[b, m] = lab
                        bcnt[b, m] = 0
                        m += 1
                    bcnt[b, t] += 1
            bn[b] = m
    acc = np.zeros(max(n_lab, 1), np.int32)
    touched = np.empty(k * k * cap, np.int64)
    out = np.full((rows, cols), -1, np.int32)
    for r in range(rows):
        for c in range(cols):
            nt = 0
            for dy in range(k):
                base = (r * step + dy) * wb + c * step
                for dx in range(k):
                    b = base + dx
                    for t in range(bn[b]):
                        lab = blab[b, t]
                        if acc[lab] == 0:
                            touched[nt] = lab
                            nt += 1
                        acc[lab] += bcnt[b, t]
            best, best_lab = 0, -1
            for t in range(nt):
                lab = touched[t]
                m = acc[lab]
                if m > best or (m == best and lab < best_lab):
                    best, best_lab = m, lab
                acc[lab] = 0
            out[r, c] = best_lab
    return out
