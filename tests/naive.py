"""Slow, obviously right numpy references of the numba kernels (after stumpy's tests/naive.py)."""

from __future__ import annotations

import cv2
import numpy as np


def bin_image(frame: np.ndarray, hue_bins=100, sat_bins=10, val_bins=10, achromatic_saturation=None) -> np.ndarray:
    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL).astype(np.float64) / 255.0
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]

    def q(x, n):
        return np.minimum(np.floor(x * n), n - 1).astype(np.int64)

    hb, sb, vb = q(h, hue_bins), q(s, sat_bins), q(v, val_bins)
    if achromatic_saturation is not None:
        hb = np.where(s < achromatic_saturation, 0, hb)
    return hb * sat_bins * val_bins + sb * val_bins + vb


def patch_features_dense(
    frame: np.ndarray, patch=15, hop=10, hue_bins=100, sat_bins=10, val_bins=10, achromatic_saturation=None
) -> np.ndarray:
    """Dense (Q, n_bins) matrix of L2-normalised patch pdfs, row-major over the grid."""
    codes = bin_image(frame, hue_bins, sat_bins, val_bins, achromatic_saturation)
    n_bins = hue_bins * sat_bins * val_bins
    rows = (frame.shape[0] - patch) // hop + 1
    cols = (frame.shape[1] - patch) // hop + 1
    out = np.zeros((rows * cols, n_bins))
    for r in range(rows):
        for c in range(cols):
            block = codes[r * hop : r * hop + patch, c * hop : c * hop + patch].ravel()
            pdf = np.bincount(block, minlength=n_bins) / block.size
            out[r * cols + c] = pdf / np.linalg.norm(pdf)
    return out


def nearest_mean(dense: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dots = dense.astype(np.float64) @ means.astype(np.float64).T
    labels = np.argmax(dots, axis=1)
    best = dots[np.arange(dots.shape[0]), labels]
    return labels, np.sqrt(np.maximum(2 - 2 * best, 0))


def image_percept_means(dense: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    out = np.zeros((k, dense.shape[1]))
    for i in range(k):
        sel = dense[labels == i]
        if len(sel):
            m = sel.mean(axis=0)
            out[i] = m / np.linalg.norm(m)
    return out


def nearest_other_dot(dense: np.ndarray) -> np.ndarray:
    g = dense.astype(np.float64) @ dense.astype(np.float64).T
    np.fill_diagonal(g, -np.inf)
    return np.maximum(g.max(axis=1), 0.0) if len(g) > 1 else np.zeros(len(g))


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric chamfer distance between two sets of unit vectors, by brute force (eq. 4.3)."""
    d = np.sqrt(np.maximum(((a[:, None, :].astype(np.float64) - b[None, :, :]) ** 2).sum(-1), 0))
    return float(d.min(axis=1).sum() + d.min(axis=0).sum())


def area_distance(dense: np.ndarray, local_means: np.ndarray) -> float:
    """Eq. 4.5 for one region, by the book: segment, average per label, normalise, sum distances."""
    labels, _ = nearest_mean(dense, local_means)
    total = 0.0
    for i in np.unique(labels):
        y = dense[labels == i].mean(axis=0)
        y = y / np.linalg.norm(y)
        total += np.linalg.norm(local_means[i].astype(np.float64) - y)
    return total


def mixture_cost(dense: np.ndarray, local: np.ndarray, counts: np.ndarray, temperature: float) -> np.ndarray:
    """Per region j (``local`` (J, K, D), ``counts`` (J, K)): mean over patches of
    min_k [(1 - x·m_jk) / tau - log((c_jk + 1) / sum_k (c_jk + 1))], tau = temperature times the
    mean over patches of (1 - the best dot product over every local mean of every region)."""
    dots = np.einsum("qd,jkd->qjk", dense.astype(np.float64), local.astype(np.float64))
    tau = temperature * max(np.mean(1.0 - dots.reshape(len(dense), -1).max(axis=1)), 1e-6)
    c = counts + 1.0
    logf = np.log(c / c.sum(axis=1, keepdims=True))
    return ((1.0 - dots) / tau - logf[None]).min(axis=2).mean(axis=0)


def kmeans_step(dense: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = ((dense[:, None, :] - means[None]) ** 2).sum(-1)
    labels = d.argmin(axis=1)
    new = means.copy()
    for i in range(len(means)):
        if (labels == i).any():
            new[i] = dense[labels == i].mean(axis=0)
    return labels, new


def dtw_paths(dist: np.ndarray) -> tuple[float, list[list[tuple[int, int]]]]:
    """Every minimum-cost monotone path (steps (1,1), (1,0), (0,1)) from (0,0) to the far corner,
    by exhaustive recursion — for tiny matrices only. Returns the cost and the paths."""
    t, n = dist.shape
    best: list = [np.inf, []]

    def walk(i, j, cost, path):
        cost += dist[i, j]
        path = path + [(i, j)]
        if cost > best[0] + 1e-12:
            return
        if (i, j) == (t - 1, n - 1):
            if cost < best[0] - 1e-12:
                best[0], best[1] = cost, [path]
            else:
                best[1].append(path)
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            if i + di < t and j + dj < n:
                walk(i + di, j + dj, cost, path)

    walk(0, 0, 0.0, [])
    return best[0], best[1]


def best_column_per_row(path: list[tuple[int, int]], dist: np.ndarray) -> np.ndarray:
    """Per row, the path's column of least distance on it (the first of equals)."""
    out = np.full(dist.shape[0], -1)
    for i, j in path:
        if out[i] < 0 or dist[i, j] < dist[i, out[i]]:
            out[i] = j
    return out


def soft_bins(x: np.ndarray, n: int, circular: bool) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per value in [0, 1]: the bins and weights of linear interpolation between bin centres
    ``(b + 0.5) / n``; hue wraps round, saturation and value clamp to the end bins."""
    u = x * n - 0.5
    lo = np.floor(u)
    w_hi = u - lo
    lo, hi = lo.astype(np.int64), lo.astype(np.int64) + 1
    if circular:
        return [(lo % n, 1 - w_hi), (hi % n, w_hi)]
    lo_c, hi_c = np.clip(lo, 0, n - 1), np.clip(hi, 0, n - 1)
    return [(lo_c, np.where(hi_c == lo_c, 0.5, 1 - w_hi)), (hi_c, np.where(hi_c == lo_c, 0.5, w_hi))]


def cell_histograms(hsv: np.ndarray, cells: tuple[int, int], bins=(100, 10, 10), soft=False):
    """Per-cell colour and value histograms of a uint8 HSV image, by plain loops over cells."""
    hb, sb, vb = bins
    H, W = hsv.shape[:2]
    x = hsv.astype(np.float64) / 255.0
    colour = np.zeros((cells[0] * cells[1], hb * sb * vb))
    grey = np.zeros((cells[0] * cells[1], vb))
    for y in range(H):
        for xx in range(W):
            c = (y * cells[0] // H) * cells[1] + xx * cells[1] // W
            h, s, v = x[y, xx]
            if soft:
                hs = soft_bins(np.array([h]), hb, True)
                ss = soft_bins(np.array([s]), sb, False)
                vs = soft_bins(np.array([v]), vb, False)
            else:

                def hard(t, n):
                    return [(np.array([min(int(np.floor(t * n)), n - 1)]), np.array([1.0]))]

                hs, ss, vs = hard(h, hb), hard(s, sb), hard(v, vb)
            for bh, wh in hs:
                for bs, ws in ss:
                    for bv, wv in vs:
                        colour[c, (bh[0] * sb + bs[0]) * vb + bv[0]] += wh[0] * ws[0] * wv[0]
            for bv, wv in vs:
                grey[c, bv[0]] += wv[0]
    return colour, grey


def sparse_cells(hist: np.ndarray, power: float) -> np.ndarray:
    """Dense version: cells to the power, each to unit length, the whole to unit length."""
    out = hist.astype(np.float64) ** power
    norms = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.divide(out, norms, out=np.zeros_like(out), where=norms > 0)
    return out.ravel() / np.linalg.norm(out.ravel())


def greyworld(frame: np.ndarray) -> np.ndarray:
    """Grey world: scale R, G, B so their means equal the mean of the three, rounded, clipped."""
    f = frame.astype(np.float64)
    m = f.reshape(-1, 3).mean(0)
    gain = m.mean() / np.maximum(m, 1.0)
    return np.clip(np.round(f * gain), 0, 255).astype(np.uint8)


def hmm_forward(sims: np.ndarray, chain_start: np.ndarray, steps, jump: float, sharp: float):
    """The forward filter by explicit transition matrix: T[i, j] = P(j | i)."""
    n = sims.shape[1]
    T = np.zeros((n, n))
    for i in range(n):
        T[i, i] += steps[0]
        for s in range(1, len(steps)):
            j = i + s
            if j < n and chain_start[j] == chain_start[i]:
                T[i, j] += steps[s]
    lost = 1 - T.sum(1, keepdims=True)
    T = (1 - jump) * T + (jump + lost) / n
    a = np.full(n, 1.0 / n)
    out = []
    for t, s in enumerate(sims):
        z = (s - s.mean()) / s.std()
        e = np.exp(sharp * (z - z.max()))
        pred = a if t == 0 else a @ T
        a = pred * e
        a /= a.sum()
        out.append(a)
    return np.array(out)


def gradient_histograms(grey: np.ndarray, cells=(6, 8), bins=8) -> np.ndarray:
    """Per-cell gradient orientation histograms of a float luminance image by explicit loops: 3x3
    Sobel sums over a mirrored border, each pixel's unsigned orientation binned and weighted by its
    magnitude, square-rooted and unit-length per cell, then over all."""
    h, w = grey.shape
    p = np.pad(grey.astype(np.float64), 1, mode="reflect")
    kx = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], float)
    hist = np.zeros((cells[0] * cells[1], bins))
    for y in range(h):
        for x in range(w):
            win = p[y : y + 3, x : x + 3]
            gx, gy = float((win * kx).sum()), float((win * kx.T).sum())
            a = np.arctan2(gy, gx) % np.pi
            c = (y * cells[0] // h) * cells[1] + x * cells[1] // w
            hist[c, min(int(a * bins / np.pi), bins - 1)] += np.hypot(gx, gy)
    hist = np.sqrt(hist)
    hist /= np.linalg.norm(hist, axis=1, keepdims=True) + 1e-6
    return (hist / np.linalg.norm(hist)).ravel()


def pose_transitions(poses, tour, reach, turn_deg, max_step) -> np.ndarray:
    """``sequence="poses"``'s transitions by explicit matrix, T[i, j] = P(j | i), one pair at a time:
    frames with a pose to those within ``reach`` metres and ``turn_deg`` degrees, the others to
    their tour's frames within ``max_step``; uniform over each row's links."""
    n = len(tour)
    T = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if np.all(np.isfinite(poses[i, :3])):
                if not np.all(np.isfinite(poses[j, :3])):
                    continue
                dx, dy = poses[i, 0] - poses[j, 0], poses[i, 1] - poses[j, 1]
                turned = abs(((poses[i, 2] - poses[j, 2]) + np.pi) % (2 * np.pi) - np.pi)
                T[i, j] = float(np.hypot(dx, dy) <= reach and np.rad2deg(turned) <= turn_deg + 1e-7)
            else:
                T[i, j] = float(tour[i] == tour[j] and abs(i - j) <= max_step)
    return T / T.sum(1, keepdims=True)


def motion_transitions(poses, tour, reach, turn_deg, max_step, forward, turn) -> np.ndarray:
    """``motion_links`` by explicit matrix: each frame with a pose moved ``forward`` metres along its
    heading and turned ``turn`` radians, linked to the frames within ``reach`` and ``turn_deg`` of that;
    a frame with no such frame (or without a pose) keeps its :func:`pose_transitions` row."""
    still = pose_transitions(poses, tour, reach, turn_deg, max_step)
    T = np.zeros_like(still)
    for i in range(len(tour)):
        if np.all(np.isfinite(poses[i, :3])):
            x = poses[i, 0] + forward * np.cos(poses[i, 2])
            y = poses[i, 1] + forward * np.sin(poses[i, 2])
            for j in range(len(tour)):
                if np.all(np.isfinite(poses[j, :3])):
                    turned = abs(((poses[i, 2] + turn - poses[j, 2]) + np.pi) % (2 * np.pi) - np.pi)
                    T[i, j] = float(
                        np.hypot(x - poses[j, 0], y - poses[j, 1]) <= reach and np.rad2deg(turned) <= turn_deg + 1e-7
                    )
        T[i] = still[i] if T[i].sum() == 0 else T[i] / T[i].sum()
    return T


def best_path(log_e: np.ndarray, log_t: np.ndarray) -> np.ndarray:
    """The most probable path by trying every one (``log_e`` (T, n), ``log_t[i, j]`` the log transition)."""
    import itertools

    n = log_e.shape[1]
    scores = {}
    for path in itertools.product(range(n), repeat=log_e.shape[0]):
        sc = np.log(1.0 / n) + log_e[0, path[0]]
        for t in range(1, len(path)):
            sc += log_t[path[t - 1], path[t]] + log_e[t, path[t]]
        scores[path] = sc
    return np.array(max(scores, key=scores.get))


def sight(free, ox, oy, cell, x, y, yaw, half, step_angle, max_dist):
    """``(box, seen)``: the bounding box of the camera and of each ray's last free sample (every
    half cell), and every cell a ray enters (the first solid one included)."""
    seen = np.zeros(free.shape, bool)
    i, j = int(np.floor((y - oy) / cell)), int(np.floor((x - ox) / cell))
    if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]) or not free[i, j]:
        return np.full(4, np.nan), seen
    seen[i, j] = True
    n = int(np.ceil(2 * half / step_angle)) + 1
    ends = [(x, y)]
    for a in yaw - half + 2 * half * np.arange(n) / (n - 1):
        px, py = x, y
        for _ in range(int(np.ceil(max_dist / (cell / 2)))):
            qx, qy = px + np.cos(a) * cell / 2, py + np.sin(a) * cell / 2
            i, j = int(np.floor((qy - oy) / cell)), int(np.floor((qx - ox) / cell))
            if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]):
                break
            seen[i, j] = True
            if not free[i, j]:
                break
            px, py = qx, qy
        ends.append((px, py))
    e = np.array(ends)
    return np.array([e[:, 0].min(), e[:, 1].min(), e[:, 0].max(), e[:, 1].max()]), seen


def camera_develop(frame: np.ndarray, gains: np.ndarray, noise: np.ndarray | None, sigma: float) -> np.ndarray:
    """The robot camera's gains, noise and rounding as numpy array expressions (float32):
    ``sim_worlds.render.camera_kernels.develop``'s reference."""
    x = frame.astype(np.float32)
    x *= gains[0]
    x *= gains[1]
    if noise is not None:
        level = np.clip(x, 0, 255) / 127.5
        s = sigma * np.sqrt(level + 1 / 9)
        x += noise.reshape(frame.shape) * s.astype(np.float32)
    return np.clip(np.round(x), 0, 255).astype(np.uint8)


def lines_of_sight(free, origin, cell, p, qs):
    """sim_worlds' line-of-sight test from ``p`` to each row of ``qs``, vectorised over every
    sample point at once (the implementation before the kernel)."""
    qs = np.asarray(qs, float).reshape(-1, 2)
    d = np.hypot(qs[:, 0] - p[0], qs[:, 1] - p[1])
    n = max(int(np.ceil(d.max() / (cell / 2))), 2)
    margin = 0.3 / np.maximum(d, 1e-6)
    u = np.linspace(0.0, 1.0, n)[None, :]
    t = margin[:, None] + (1 - 2 * margin[:, None]) * u
    xs = p[0] + (qs[:, 0:1] - p[0]) * t
    ys = p[1] + (qs[:, 1:2] - p[1]) * t
    i = np.floor((ys - origin[1]) / cell).astype(np.int64)
    j = np.floor((xs - origin[0]) / cell).astype(np.int64)
    inside = (i >= 0) & (i < free.shape[0]) & (j >= 0) & (j < free.shape[1])
    ok = np.zeros(i.shape, bool)
    ok[inside] = free[i[inside], j[inside]]
    return ok.all(axis=1) | (margin >= 0.5)
