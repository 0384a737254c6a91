"""Finding the local regions (Costello (2011), Ch. IV §III.H): the perceptual-change curve ``r_n`` from symmetric
chamfer distances (eq. 4.3/4.4), smoothing, and border detection."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .._core.sparse import postings
from ..config import RegionConfig
from ..features.extract import PatchFeatures
from ._kernels import chamfer_from_best, cross_max_dot

__all__ = ["chamfer_distance", "perceptual_change", "find_borders", "discover_regions", "Regions"]


def chamfer_distance(a: PatchFeatures, b: PatchFeatures) -> float:
    """ρ(a, b): Σ over a's patches of the distance to the nearest patch of b, plus the reverse (eq. 4.3)."""
    colptr, rows, vals = postings(b.indptr, b.indices, b.values, b.n_features)
    ba, bb = cross_max_dot(a.indptr, a.indices, a.values, colptr, rows, vals, b.n_patches)
    return float(chamfer_from_best(ba, bb))


def perceptual_change(
    features: Sequence[PatchFeatures], lags=(10, 15, 20, 25), threads: int = 2, progress: bool = False
) -> np.ndarray:
    """``r_n = mean over lags of ρ(n, n − lag)`` (eq. 4.4); frames with fewer lags behind them use
    those they have; frames before the smallest lag are NaN."""
    from tqdm.auto import tqdm

    n = len(features)
    post = [None] * n

    def index(i):
        f = features[i]
        post[i] = postings(f.indptr, f.indices, f.values, f.n_features)

    def r_of(i):
        vals = []
        a = features[i]
        for lag in lags:
            j = i - lag
            if j < 0:
                continue
            colptr, rows, v = post[j]
            ba, bb = cross_max_dot(a.indptr, a.indices, a.values, colptr, rows, v, features[j].n_patches)
            vals.append(chamfer_from_best(ba, bb))
        return float(np.mean(vals)) if vals else np.nan

    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        list(pool.map(index, range(n)))
        r = list(tqdm(pool.map(r_of, range(n)), total=n, desc="perceptual change", unit="frame", disable=not progress))
    return np.array(r, np.float64)


def smooth_curve(r: np.ndarray, width: int) -> np.ndarray:
    """Moving average (NaNs ignored; edges use the available neighbours)."""
    x = np.where(np.isfinite(r), r, 0.0)
    w = np.isfinite(r).astype(float)
    k = np.ones(width)
    num = np.convolve(x, k, mode="same")
    den = np.convolve(w, k, mode="same")
    out = np.divide(num, den, out=np.full_like(num, np.nan), where=den > 0)
    return out


def _prominences(y: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    prom = np.zeros(peaks.size)
    for t, p in enumerate(peaks):
        left = y[: p + 1]
        higher = np.flatnonzero(left > y[p])
        lmin = left[higher[-1] + 1 :].min() if higher.size else left.min()
        right = y[p:]
        higher = np.flatnonzero(right > y[p])
        rmin = right[: higher[0]].min() if higher.size else right.min()
        prom[t] = y[p] - max(lmin, rmin)
    return prom


def find_borders(smoothed: np.ndarray, config: RegionConfig) -> np.ndarray:
    """Frame indices where new regions start (sorted), by ``config.method``."""
    y = np.where(np.isfinite(smoothed), smoothed, np.nanmin(smoothed) if np.isfinite(smoothed).any() else 0.0)
    n = y.size
    min_len = config.min_length
    if config.method == "seed":
        out = []
        for p in range(config.rise, n - config.fall):
            if np.all(np.diff(y[p - config.rise : p + 1]) > 0) and np.all(np.diff(y[p : p + config.fall + 1]) < 0):
                out.append(p)
        cand = np.array(out, np.int64)
        prom = np.ones(cand.size)
    else:
        cand = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
        prom = _prominences(y, cand)
        lo, hi = np.percentile(y, [5, 95])
        ok = prom >= config.prominence * max(hi - lo, 1e-12)
        cand, prom = cand[ok], prom[ok]
    chosen: list[int] = []
    for p in cand[np.argsort(-prom, kind="stable")]:
        b = int(p + config.border_shift)
        if b < min_len or b > n - min_len:
            continue
        if all(abs(b - c) >= min_len for c in chosen):
            chosen.append(b)
    return np.array(sorted(chosen), np.int64)


@dataclass(frozen=True)
class Regions:
    """Borders (frame indices where regions 1.. start), the region of each training frame, and the curves."""

    borders: np.ndarray
    frame_region: np.ndarray
    raw: np.ndarray
    smoothed: np.ndarray

    @property
    def n_regions(self) -> int:
        return int(self.frame_region.max()) + 1 if self.frame_region.size else 1


def discover_regions(
    features: Sequence[PatchFeatures], config: RegionConfig, threads: int = 2, progress: bool = False
) -> Regions:
    raw = perceptual_change(features, config.lags, threads, progress)
    sm = smooth_curve(raw, config.smooth)
    borders = find_borders(sm, config)
    frame_region = np.searchsorted(borders, np.arange(len(features)), side="right").astype(np.int32)
    return Regions(borders, frame_region, raw, sm)
