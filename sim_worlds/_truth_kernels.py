"""The numba kernel of the truth's patch grids (:func:`sim_worlds.truth.label_grid` and the grids
built on it), apart so that reading a tour does not import numba."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _patch_majority(seg, lut, bg, g, k, step, rows, cols):  # pragma: no cover - compiled
    """Majority of the labels ``lut[seg]`` (``bg`` where ``seg < 0``; labels < 0 never win) per
    patch: counts per block of g×g pixels (of the labels present, numbered compactly), then per
    patch of k×k blocks every ``step`` blocks."""
    hb, wb = (rows - 1) * step + k, (cols - 1) * step + k
    n_lab = 0
    for i in range(lut.shape[0]):
        n_lab = max(n_lab, lut[i] + 1)
    n_lab = max(n_lab, bg + 1)
    slot = np.full(max(n_lab, 1), -1, np.int64)
    for y in range(hb * g):
        row = seg[y]
        for x in range(wb * g):
            lab = lut[row[x]] if row[x] >= 0 else bg
            if lab >= 0:
                slot[lab] = 0
    labs = np.flatnonzero(slot == 0)
    for i in range(labs.size):
        slot[labs[i]] = i
    n = labs.size
    counts = np.zeros((hb, wb, max(n, 1)), np.int32)
    bx_of = np.empty(wb * g, np.int64)  # no division in the pixel loop
    for x in range(wb * g):
        bx_of[x] = x // g
    for y in range(hb * g):
        by = y // g
        row = seg[y]
        for x in range(wb * g):
            lab = lut[row[x]] if row[x] >= 0 else bg
            if lab >= 0:
                counts[by, bx_of[x], slot[lab]] += 1
    out = np.full((rows, cols), -1, np.int32)
    for r in range(rows):
        for c in range(cols):
            best = 0
            for i in range(n):  # in increasing label order: a later label must beat, not tie
                m = 0
                for dy in range(k):
                    for dx in range(k):
                        m += counts[r * step + dy, c * step + dx, i]
                if m > best:
                    best = m
                    out[r, c] = labs[i]
    return out
