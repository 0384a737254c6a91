"""The numba kernels behind :meth:`sim_worlds.build.world.World.cull`: what the camera can see across
the floor plan, and which geoms stand where it can."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def sight(free, ox, oy, cell, x, y, yaw, half, step_angle, max_dist, seen):  # pragma: no cover - compiled
    """March rays over ``yaw ± half`` (one every ``step_angle`` radians) from ``(x, y)`` every
    half cell, up to ``max_dist`` metres, until they leave free space. Mark in ``seen`` (the
    grid's shape) every cell a ray enters, the first solid one included; return the bounding
    box ``(x0, y0, x1, y1)`` of the camera and of each ray's last free point. All NaN, and
    nothing seen, when the camera itself is not in free space."""
    ny, nx = free.shape
    seen[:, :] = False
    i0 = int(np.floor((y - oy) / cell))
    j0 = int(np.floor((x - ox) / cell))
    out = np.full(4, np.nan)
    if not (0 <= i0 < ny and 0 <= j0 < nx) or not free[i0, j0]:
        return out
    seen[i0, j0] = True
    x0, y0, x1, y1 = x, y, x, y
    n = int(np.ceil(2.0 * half / step_angle)) + 1
    ds = cell / 2.0
    steps = int(np.ceil(max_dist / ds))
    for r in range(n):
        a = yaw - half + 2.0 * half * r / (n - 1)
        dx, dy = np.cos(a) * ds, np.sin(a) * ds
        px, py = x, y
        for _ in range(steps):
            qx, qy = px + dx, py + dy
            i = int(np.floor((qy - oy) / cell))
            j = int(np.floor((qx - ox) / cell))
            if not (0 <= i < ny and 0 <= j < nx):
                break
            seen[i, j] = True
            if not free[i, j]:
                break
            px, py = qx, qy
        x0, y0, x1, y1 = min(x0, px), min(y0, py), max(x1, px), max(y1, py)
    out[0], out[1], out[2], out[3] = x0, y0, x1, y1
    return out


@numba.njit(cache=True, nogil=True)
def any_seen(seen, rects, which, out):  # pragma: no cover - compiled
    """For each ``g`` in ``which``: ``out[g]``, whether any cell of ``seen`` in rows
    ``rects[g, 0]..rects[g, 1]`` and columns ``rects[g, 2]..rects[g, 3]`` (inclusive; empty
    when the first exceeds the second) is marked. Other entries of ``out`` are left alone."""
    for k in range(which.shape[0]):
        g = which[k]
        hit = False
        for i in range(rects[g, 0], rects[g, 1] + 1):
            for j in range(rects[g, 2], rects[g, 3] + 1):
                if seen[i, j]:
                    hit = True
                    break
            if hit:
                break
        out[g] = hit


@numba.njit(cache=True, nogil=True)
def lines_of_sight(free, ox, oy, cell, px, py, qs, out):  # pragma: no cover - compiled
    """``out[k]``: whether the segment from ``(px, py)`` to ``qs[k]`` stays in free space, its ends
    excluded by 0.3 m (a segment shorter than 0.6 m always does): sampled at ``n`` evenly spaced
    points, ``n`` set by the longest segment (one every half cell, at least 2), a point off the grid
    counting as solid."""
    nq = qs.shape[0]
    d = np.empty(nq)
    dmax = 0.0
    for k in range(nq):
        d[k] = np.hypot(qs[k, 0] - px, qs[k, 1] - py)
        dmax = max(dmax, d[k])
    n = max(int(np.ceil(dmax / (cell / 2))), 2)
    step = 1.0 / (n - 1)
    ny, nx = free.shape
    for k in range(nq):
        margin = 0.3 / max(d[k], 1e-6)
        ok = True
        if margin < 0.5:
            for s in range(n):
                u = 1.0 if s == n - 1 else s * step  # np.linspace(0, 1, n)
                t = margin + (1 - 2 * margin) * u
                i = int(np.floor((py + (qs[k, 1] - py) * t - oy) / cell))
                j = int(np.floor((px + (qs[k, 0] - px) * t - ox) / cell))
                if not (0 <= i < ny and 0 <= j < nx) or not free[i, j]:
                    ok = False
                    break
        out[k] = ok
