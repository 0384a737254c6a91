"""How alike two sets of frames are in the quantities hdloc is built on: how many of the 10,000
HSV bins a patch fills, how many distinct bins a frame uses, how many edges it has, and the
distances between their hue, saturation and value histograms. Used to compare the simulated
world with real footage (``benchmarks/bench_realism.py``), and useful on anyone's own footage.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from ..config import FeatureConfig
from ..errors import InputError
from ..features import FeatureExtractor

__all__ = [
    "FrameStatistics",
    "frame_statistics",
    "histogram_distances",
    "compare_footage",
    "frame_sheet",
    "resize_to_width",
    "CANNY_THRESHOLDS",
    "HSV_BINS",
    "STATISTICS",
]

CANNY_THRESHOLDS = (100, 200)
"""OpenCV Canny's two thresholds on the grey frame: the edge density is the fraction of pixels
it marks."""

STATISTICS = {
    "nonzero_bins_per_patch": "non-zero bins per patch",
    "distinct_bins_per_frame": "distinct bins per frame",
    "edge_density": "edge density",
}
"""The three counts :class:`FrameStatistics` compares, with their names in reports."""

HSV_BINS = 32
"""Bins of each of the hue, saturation and value histograms the distances compare."""


@dataclass(frozen=True)
class FrameStatistics:
    """Means over the frames, and the pooled per-channel histograms (each sums to 1)."""

    frames: int
    nonzero_bins_per_patch: float
    distinct_bins_per_frame: float
    edge_density: float
    hue: np.ndarray
    saturation: np.ndarray
    value: np.ndarray

    def to_dict(self) -> dict:
        return {
            "frames": self.frames,
            "nonzero_bins_per_patch": round(self.nonzero_bins_per_patch, 2),
            "distinct_bins_per_frame": round(self.distinct_bins_per_frame, 1),
            "edge_density": round(self.edge_density, 4),
        }


def frame_statistics(frames: Iterable[np.ndarray], config: FeatureConfig | None = None) -> FrameStatistics:
    """Statistics of RGB uint8 ``frames`` with hdloc's patch features (``config``, the default
    15×15 patches every 10 pixels in the thesis's 10,000-bin HSV space)."""
    ext = FeatureExtractor(config or FeatureConfig())
    nz, distinct, edges, n = 0.0, 0.0, 0.0, 0
    hists = np.zeros((3, HSV_BINS))
    for f in frames:
        pf = ext.extract(f)
        nz += float(np.diff(pf.indptr).mean())
        distinct += float(np.unique(pf.indices).size)
        grey = cv2.cvtColor(f, cv2.COLOR_RGB2GRAY)
        edges += float((cv2.Canny(grey, *CANNY_THRESHOLDS) > 0).mean())
        hsv = cv2.cvtColor(f, cv2.COLOR_RGB2HSV)  # OpenCV's 8-bit hue is 0..179
        for c, top in ((0, 180), (1, 256), (2, 256)):
            hists[c] += np.bincount((hsv[..., c].ravel().astype(np.int64) * HSV_BINS) // top, minlength=HSV_BINS)
        n += 1
    if n == 0:
        raise InputError("frame_statistics: no frames")
    hists /= hists.sum(1, keepdims=True)
    return FrameStatistics(n, nz / n, distinct / n, edges / n, hists[0], hists[1], hists[2])


def _emd(a: np.ndarray, b: np.ndarray, circular: bool = False) -> float:
    """Earth mover's distance between two histograms on [0, 1] (in units of the whole range);
    ``circular`` for hue, whose ends meet."""
    c = np.cumsum(a - b)
    if circular:
        c = c - np.median(c)
    return float(np.abs(c).sum() / len(a))


def histogram_distances(a: FrameStatistics, b: FrameStatistics) -> dict[str, float]:
    """Earth mover's distances between ``a``'s and ``b``'s hue (circular), saturation and value
    histograms, each a fraction of its channel's range."""
    return {
        "hue": round(_emd(a.hue, b.hue, circular=True), 4),
        "saturation": round(_emd(a.saturation, b.saturation), 4),
        "value": round(_emd(a.value, b.value), 4),
    }


def resize_to_width(frame: np.ndarray, width: int) -> np.ndarray:
    """``frame`` scaled to ``width`` pixels across, its aspect kept (area interpolation)."""
    h, w = frame.shape[:2]
    if w == width:
        return frame
    return cv2.resize(frame, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)


def compare_footage(frames: Iterable[np.ndarray], real: Iterable[np.ndarray]) -> dict:
    """How alike ``frames`` (e.g. a rendered tour) and ``real`` footage are: each one's
    :func:`frame_statistics`, the ratios of the three counts (frames over footage), and the
    :func:`histogram_distances`. Give both at the same width (:func:`resize_to_width`)."""
    a, b = frame_statistics(frames), frame_statistics(real)
    return {
        "frames": a.to_dict(),
        "real": b.to_dict(),
        "ratio": {k: round(getattr(a, k) / getattr(b, k), 3) if getattr(b, k) else None for k in STATISTICS},
        "emd": histogram_distances(a, b),
    }


def frame_sheet(rows: Iterable[Iterable[np.ndarray]], tile_width: int, tile_height: int) -> np.ndarray:
    """One RGB picture of rows of frames, each frame scaled to ``tile_width`` across and cut or
    padded (black) to ``tile_height``; rows of fewer frames are padded on the right."""
    strips = []
    for row in rows:
        tiles = []
        for f in row:
            img = resize_to_width(np.asarray(f, np.uint8), tile_width)[:tile_height]
            tile = np.zeros((tile_height, tile_width, 3), np.uint8)
            tile[: img.shape[0]] = img
            tiles.append(tile)
        strips.append(tiles)
    n = max((len(t) for t in strips), default=0)
    if n == 0:
        raise InputError("frame_sheet: no frames")
    blank = np.zeros((tile_height, tile_width, 3), np.uint8)
    return np.vstack([np.hstack(t + [blank] * (n - len(t))) for t in strips])
