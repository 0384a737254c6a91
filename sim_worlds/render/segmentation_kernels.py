"""The numba kernel of the truth's patch grids (:func:`sim_worlds.tours.masks.label_grid` and the grids
built on it), apart so that reading a tour does not import numba."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def patch_majority(seg, lut, bg, g, k, step, rows, cols):  # pragma: no cover - compiled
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


@numba.njit(cache=True, nogil=True)
def decode_ids(rgb, lut):  # pragma: no cover - compiled
    """``lut[min(r | g << 8 | b << 16, len(lut) - 1)]`` per pixel of an id-colour picture: the
    scene geom each pixel shows (:meth:`sim_worlds.render.FrameRenderer.segmentation`)."""
    h, w = rgb.shape[0], rgb.shape[1]
    top = lut.shape[0] - 1
    out = np.empty((h, w), np.int32)
    for y in range(h):
        for x in range(w):
            code = np.int64(rgb[y, x, 0]) | (np.int64(rgb[y, x, 1]) << 8) | (np.int64(rgb[y, x, 2]) << 16)
            out[y, x] = lut[min(code, top)]
    return out


@numba.njit(cache=True, nogil=True)
def object_ids(seg, geom_object):  # pragma: no cover - compiled
    """The novel-object id of each pixel (int16, −1 where none) and the ids seen, ascending."""
    h, w = seg.shape
    top = 0
    for g in range(geom_object.shape[0]):
        top = max(top, geom_object[g] + 1)
    seen = np.zeros(top + 1, np.bool_)
    out = np.empty((h, w), np.int16)
    for y in range(h):
        for x in range(w):
            s = seg[y, x]
            o = geom_object[s] if s >= 0 else -1
            out[y, x] = o
            if o >= 0:
                seen[o] = True
    return out, np.flatnonzero(seen)
